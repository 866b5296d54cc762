/* C port of controllers/task.py: the stepped target and the task error (SPEC section 6).
 * inverse_kinematics is not ported (no block uses it). */
#ifndef WC_TASK_H
#define WC_TASK_H

/* target_pose: r_d = f(q0) + r_step */
void wc_target_pose(const double pose0[3], const double r_step[3], double r_d[3]);
/* task_error: r_d - pose */
void wc_task_error(const double r_d[3], const double pose[3], double e[3]);

#endif
