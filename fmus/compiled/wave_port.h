/* C port of controllers/wave_port.py: the wave port, C#2's side of the wave channel for a joint
 * controller of the user's own. */
#ifndef WC_WAVE_PORT_H
#define WC_WAVE_PORT_H

#include "arm.h"

typedef struct {
    double dt;
    int n;
    double b[WC_MAX_LINKS], B[WC_MAX_LINKS], r[WC_MAX_LINKS], inv[WC_MAX_LINKS];
    /* the state (WavePortBlock.LAYOUT names its groups; wave_port_block.c says where each
     * lives) */
    double q2d[WC_MAX_LINKS], q2d_used[WC_MAX_LINKS], q2d_dot[WC_MAX_LINKS], v[WC_MAX_LINKS];
    double power;
} wc_wave_port;

/* WavePort(b, B, dt, q2d0, v0) with n joints (b, B one per joint); v0 may be NULL */
void wc_wave_port_init(wc_wave_port *c, const double *b, const double *B, double dt, int n,
                       const double *q2d0, const double *v0);
/* one sample: inputs u2 and tau (the controller's torque of the previous sample, n each);
 * outputs in c->v, c->q2d_used, c->q2d_dot and c->power */
void wc_wave_port_step(wc_wave_port *c, const double *u2, const double *tau);

#endif
