/* C port of plant/tip_wrench.py, the same sums in the same order (rk4_step_with_wrench is in
 * robot.c, over the robot model). */
#include "tip_wrench.h"

#include <math.h>

void wc_tip_twist(int m, int n, const double *J, const double *qd, double *twist)
{
    for (int r = 0; r < m; r++) {
        double acc = 0.0;   /* Python's sum() from 0 (plain left-to-right sum on 3.11) */
        for (int k = 0; k < n; k++) acc += J[r * n + k] * qd[k];
        twist[r] = acc;
    }
}

void wc_pose_and_twist(const wc_arm *arm, const double *q, const double *qd, double *pose,
                       double *twist)
{
    double x = 0.0, y = 0.0, a = 0.0, ad = 0.0, xd = 0.0, yd = 0.0;
    const double *l = arm->l;
    for (int i = 0; i < arm->n; i++) {
        a += q[i];
        ad += qd[i];
        double c = cos(a), s = sin(a);
        x += l[i] * c;
        y += l[i] * s;
        xd -= l[i] * s * ad;
        yd += l[i] * c * ad;
    }
    pose[0] = x;
    pose[1] = y;
    pose[2] = a;
    twist[0] = xd;
    twist[1] = yd;
    twist[2] = ad;
}

void wc_joint_torques(int m, int n, const double *J, const double *tau, const double *F,
                      double *out)
{
    for (int k = 0; k < n; k++) {
        double acc = tau[k];
        for (int r = 0; r < m; r++) acc += J[r * n + k] * F[r];
        out[k] = acc;
    }
}
