/* C port of plant/tip_wrench.py, the same sums in the same order. The wrench is the sum of one
 * held over the step and an environment evaluated at the state of every RK4 stage; J^T F is
 * taken at each stage's configuration. */
#include "tip_wrench.h"

#include <math.h>

void wc_tip_twist(int n, const double *Jx, const double *Jy, const double *Jp, const double *qd,
                  double *twist)
{
    const double *rows[3] = {Jx, Jy, Jp};
    for (int r = 0; r < 3; r++) {
        double acc = 0.0;   /* Python's sum() from 0 (plain left-to-right sum on 3.11) */
        for (int k = 0; k < n; k++) acc += rows[r][k] * qd[k];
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

void wc_joint_torques(int n, const double *Jx, const double *Jy, const double *Jp,
                      const double *tau, const double *F, double *out)
{
    for (int k = 0; k < n; k++) out[k] = tau[k] + Jx[k] * F[0] + Jy[k] * F[1] + Jp[k] * F[2];
}

typedef struct {
    const wc_arm *arm;
    const double *tau, *held;
    const wc_environment *env;
} stage;

/* _wrench_at, then forward_dynamics(qs, vs, joint_torques(J, tau, F)) */
static void accel(void *ctx, const double *qs, const double *vs, double *qdd)
{
    const stage *st = ctx;
    int n = st->arm->n;
    double pose[3], Jx[WC_MAX_LINKS], Jy[WC_MAX_LINKS], Jp[WC_MAX_LINKS], F[3];
    double torques[WC_MAX_LINKS];
    wc_arm_kinematics(st->arm, qs, pose, Jx, Jy, Jp);
    const double *total = st->held;
    if (st->env) {
        double twist[3], w[3];
        wc_tip_twist(n, Jx, Jy, Jp, vs, twist);
        wc_environment_wrench(st->env, pose, twist, w);
        F[0] = st->held[0] + w[0];
        F[1] = st->held[1] + w[1];
        F[2] = st->held[2] + w[2];
        total = F;
    }
    wc_joint_torques(n, Jx, Jy, Jp, st->tau, total, torques);
    wc_arm_forward_dynamics(st->arm, qs, vs, torques, qdd);
}

void wc_rk4_step_with_wrench(const wc_arm *arm, const double *q, const double *qd,
                             const double *tau, const double *held, const wc_environment *env,
                             double dt, double *qn, double *vn)
{
    stage st = {arm, tau, held, env};
    wc_rk4(accel, &st, arm->n, q, qd, dt, qn, vn);
}
