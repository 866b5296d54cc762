/* C port of controllers/joint.py (WaveJointController). */
#include "joint.h"

#include <math.h>
#include <string.h>

#define COPY(dst, src, n) memcpy((dst), (src), sizeof(double) * (size_t)(n))

void wc_joint_init(wc_joint *c, double b, double K, double B, double dt, int n,
                   const double *q2d0, const double *tau0, const double *v0)
{
    memset(c, 0, sizeof *c);
    c->b = b;
    c->K = K;
    c->B = B;
    c->dt = dt;
    c->n = n;
    COPY(c->q2d, q2d0, n);
    c->r = sqrt(2.0 * b);
    c->inv = 1.0 / (b + B);
    COPY(c->q2d_used, c->q2d, n);
    if (tau0) COPY(c->tau, tau0, n);
    if (v0) COPY(c->v, v0, n);
}

void wc_joint_step(wc_joint *c, const double *q2, const double *q2dot, const double *u2)
{
    double b = c->b, K = c->K, B = c->B, r = c->r, inv = c->inv, dt = c->dt;
    double *q2d = c->q2d, power = 0.0;
    for (int i = 0; i < c->n; i++) {
        double e = q2[i] - q2d[i];
        double xd = inv * (r * u2[i] + B * q2dot[i] + K * e);     /* (10) */
        double t = -K * e - B * (q2dot[i] - xd);                  /* (9) */
        c->tau[i] = t;
        c->v[i] = (b * xd - t) / r;                               /* (13), corrected */
        c->q2d_dot[i] = xd;
        power += t * xd;
    }
    COPY(c->q2d_used, q2d, c->n);
    for (int i = 0; i < c->n; i++) q2d[i] += dt * c->q2d_dot[i];
    c->power = power;
}

