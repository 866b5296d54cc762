/* C port of controllers/wave_port.py (WavePort). */
#include "wave_port.h"

#include <math.h>
#include <string.h>

#define COPY(dst, src, n) memcpy((dst), (src), sizeof(double) * (size_t)(n))

void wc_wave_port_init(wc_wave_port *c, const double *b, const double *B, double dt, int n,
                       const double *q2d0, const double *v0)
{
    memset(c, 0, sizeof *c);
    c->dt = dt;
    c->n = n;
    COPY(c->b, b, n);
    COPY(c->B, B, n);
    COPY(c->q2d, q2d0, n);
    for (int i = 0; i < n; i++) {
        c->r[i] = sqrt(2.0 * b[i]);
        c->inv[i] = 1.0 / (b[i] + B[i]);
    }
    COPY(c->q2d_used, c->q2d, n);
    if (v0) COPY(c->v, v0, n);
}

void wc_wave_port_step(wc_wave_port *c, const double *u2, const double *tau)
{
    const double *b = c->b, *B = c->B, *r = c->r, *inv = c->inv;
    double dt = c->dt, power = 0.0, xd[WC_MAX_LINKS];
    for (int i = 0; i < c->n; i++) {
        xd[i] = inv[i] * (r[i] * u2[i] + B[i] * c->q2d_dot[i] - tau[i]);
        double t = tau[i] + B[i] * (xd[i] - c->q2d_dot[i]);   /* with this sample's velocity */
        c->v[i] = (b[i] * xd[i] - t) / r[i];                  /* (13) */
        power += t * xd[i];
    }
    COPY(c->q2d_used, c->q2d, c->n);
    COPY(c->q2d_dot, xd, c->n);
    for (int i = 0; i < c->n; i++) c->q2d[i] += dt * c->q2d_dot[i];
    c->power = power;
}
