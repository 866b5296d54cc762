/* C port of controllers/task.py (target_pose, task_error, _rotation): the same operations in
 * the same order (Python's sum() of three products: a plain sum from 0). */
#include "task.h"

#include <math.h>

/* _rotation(rv): Rodrigues' formula, exactly I for zero */
static void rotation(const double rv[3], double R[3][3])
{
    double theta = sqrt(rv[0] * rv[0] + rv[1] * rv[1] + rv[2] * rv[2]);
    if (theta == 0.0) {
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) R[i][j] = i == j ? 1.0 : 0.0;
        return;
    }
    double x = rv[0] / theta, y = rv[1] / theta, z = rv[2] / theta;
    double s = sin(theta), c = 1.0 - cos(theta);
    double K[3][3] = {{0.0, -z, y}, {z, 0.0, -x}, {-y, x, 0.0}}, K2[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double acc = 0.0;
            for (int k = 0; k < 3; k++) acc += K[i][k] * K[k][j];
            K2[i][j] = acc;
        }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) R[i][j] = (i == j ? 1.0 : 0.0) + s * K[i][j] + c * K2[i][j];
}

void wc_target_pose(int p, const double *pose0, const double *r_step, double *r_d)
{
    if (p == 3) {
        for (int i = 0; i < 3; i++) r_d[i] = pose0[i] + r_step[i];
        return;
    }
    for (int i = 0; i < 3; i++) r_d[i] = pose0[i] + r_step[i];
    const double *rv = r_step + 3;
    if (!(rv[0] != 0.0 || rv[1] != 0.0 || rv[2] != 0.0)) {    /* not any(rv) */
        for (int i = 3; i < 12; i++) r_d[i] = pose0[i];
        return;
    }
    double E[3][3];
    rotation(rv, E);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double acc = 0.0;
            for (int k = 0; k < 3; k++) acc += E[i][k] * pose0[3 + 3 * k + j];
            r_d[3 + 3 * i + j] = acc;
        }
}

/* (R_d R^T)_ij */
static double A(const double *r_d, const double *pose, int i, int j)
{
    return r_d[3 + 3 * i] * pose[3 + 3 * j] + r_d[4 + 3 * i] * pose[4 + 3 * j]
           + r_d[5 + 3 * i] * pose[5 + 3 * j];
}

void wc_task_error(int p, const double *r_d, const double *pose, double *e)
{
    for (int i = 0; i < 3; i++) e[i] = r_d[i] - pose[i];
    if (p == 3) return;
    e[3] = 0.5 * (A(r_d, pose, 2, 1) - A(r_d, pose, 1, 2));
    e[4] = 0.5 * (A(r_d, pose, 0, 2) - A(r_d, pose, 2, 0));
    e[5] = 0.5 * (A(r_d, pose, 1, 0) - A(r_d, pose, 0, 1));
}
