/* C port of controllers/wave_port.py (WavePort). */
#include "wave_port.h"

#include <math.h>
#include <string.h>

#define COPY(dst, src, n) memcpy((dst), (src), sizeof(double) * (size_t)(n))

void wc_wave_port_init(wc_wave_port *c, double b, double B, double dt, int n,
                       const double *q2d0, const double *v0)
{
    memset(c, 0, sizeof *c);
    c->b = b;
    c->B = B;
    c->dt = dt;
    c->n = n;
    COPY(c->q2d, q2d0, n);
    c->r = sqrt(2.0 * b);
    c->inv = 1.0 / (b + B);
    COPY(c->q2d_used, c->q2d, n);
    if (v0) COPY(c->v, v0, n);
}

void wc_wave_port_step(wc_wave_port *c, const double *u2, const double *tau)
{
    double b = c->b, B = c->B, r = c->r, inv = c->inv, dt = c->dt, power = 0.0;
    double xd[WC_MAX_LINKS];
    for (int i = 0; i < c->n; i++) {
        xd[i] = inv * (r * u2[i] + B * c->q2d_dot[i] - tau[i]);
        double t = tau[i] + B * (xd[i] - c->q2d_dot[i]);   /* with this sample's velocity */
        c->v[i] = (b * xd[i] - t) / r;                     /* (13) */
        power += t * xd[i];
    }
    COPY(c->q2d_used, c->q2d, c->n);
    COPY(c->q2d_dot, xd, c->n);
    for (int i = 0; i < c->n; i++) c->q2d[i] += dt * c->q2d_dot[i];
    c->power = power;
}
