/* C port of controllers/task.py (target_pose, task_error). */
#include "task.h"

void wc_target_pose(const double pose0[3], const double r_step[3], double r_d[3])
{
    for (int i = 0; i < 3; i++) r_d[i] = pose0[i] + r_step[i];
}

void wc_task_error(const double r_d[3], const double pose[3], double e[3])
{
    for (int i = 0; i < 3; i++) e[i] = r_d[i] - pose[i];
}
