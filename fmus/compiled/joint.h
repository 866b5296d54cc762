/* C port of controllers/joint.py: C#2, the joint-side half of the basic wave teleoperator
 * (eqs. 9, 10 and corrected 13), with the local joint damping of SPEC section 11. */
#ifndef WC_JOINT_H
#define WC_JOINT_H

#include "arm.h"

typedef struct {
    double dt;
    int n;
    double b[WC_MAX_LINKS], K[WC_MAX_LINKS], B[WC_MAX_LINKS], r[WC_MAX_LINKS];
    double inv[WC_MAX_LINKS];
    int has_Dq;                   /* local joint damping (Python: Dq not None) */
    double Dq[WC_MAX_LINKS];
    /* the state (WaveJointBlock.LAYOUT names its groups; c2_block.c says where each lives) */
    double q2d[WC_MAX_LINKS], q2d_used[WC_MAX_LINKS], q2d_dot[WC_MAX_LINKS];
    double tau[WC_MAX_LINKS], v[WC_MAX_LINKS], power;
} wc_joint;

/* WaveJointController(b, K, B, dt, q2d0, tau0, v0, Dq) with n joints (b, K, B one per joint);
 * tau0, v0, Dq may be NULL (Dq: none; all zero is none too) */
void wc_joint_init(wc_joint *c, const double *b, const double *K, const double *B, double dt,
                   int n, const double *q2d0, const double *tau0, const double *v0,
                   const double *Dq);
/* one sample: inputs q2, q2dot, u2 (n each); outputs in c->tau, c->v and the diagnostics */
void wc_joint_step(wc_joint *c, const double *q2, const double *q2dot, const double *u2);

#endif
