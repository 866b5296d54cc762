/* C port of controllers/joint.py (WaveJointController). */
#include "joint.h"

#include <math.h>
#include <string.h>

#define COPY(dst, src, n) memcpy((dst), (src), sizeof(double) * (size_t)(n))

void wc_joint_init(wc_joint *c, const double *b, const double *K, const double *B, double dt,
                   int n, const double *q2d0, const double *tau0, const double *v0,
                   const double *Dq)
{
    memset(c, 0, sizeof *c);
    c->dt = dt;
    c->n = n;
    COPY(c->b, b, n);
    COPY(c->K, K, n);
    COPY(c->B, B, n);
    if (Dq)                                  /* `Dq is not None and any(Dq)` */
        for (int i = 0; i < n; i++)
            if (Dq[i] != 0.0) c->has_Dq = 1;
    if (c->has_Dq) COPY(c->Dq, Dq, n);
    COPY(c->q2d, q2d0, n);
    for (int i = 0; i < n; i++) {
        c->r[i] = sqrt(2.0 * b[i]);
        c->inv[i] = 1.0 / (b[i] + B[i]);
    }
    COPY(c->q2d_used, c->q2d, n);
    if (tau0) COPY(c->tau, tau0, n);
    if (v0) COPY(c->v, v0, n);
}

void wc_joint_step(wc_joint *c, const double *q2, const double *q2dot, const double *u2)
{
    const double *b = c->b, *K = c->K, *B = c->B, *r = c->r, *inv = c->inv;
    double dt = c->dt, *q2d = c->q2d, power = 0.0;
    for (int i = 0; i < c->n; i++) {
        double e = q2[i] - q2d[i];
        double xd = inv[i] * (r[i] * u2[i] + B[i] * q2dot[i] + K[i] * e);   /* (10) */
        double t = -K[i] * e - B[i] * (q2dot[i] - xd);                      /* (9) */
        c->tau[i] = t;
        c->v[i] = (b[i] * xd - t) / r[i];                                   /* (13), corrected */
        c->q2d_dot[i] = xd;
        power += t * xd;
    }
    if (c->has_Dq)      /* the applied torque; (10) and (13) keep the PD coupling torque (9) */
        for (int i = 0; i < c->n; i++) c->tau[i] = c->tau[i] - c->Dq[i] * q2dot[i];
    COPY(c->q2d_used, q2d, c->n);
    for (int i = 0; i < c->n; i++) q2d[i] += dt * c->q2d_dot[i];
    c->power = power;
}
