/* C port of controllers/reference.py: the reference compliance law (3) and ReferenceController.
 * DelayedReference (the single-object version of the delay placements) is not ported: in a
 * co-simulation the placements are made by wiring ReferenceController blocks, and no block
 * uses it. */
#ifndef WC_REFERENCE_H
#define WC_REFERENCE_H

#include "arm.h"

/* (3): tau = g(q) - J^T D_d J qd + J^T K_d (r_d - f(q)) */
void wc_reference_law(const wc_arm *model, const double *q, const double *qd,
                      const double r_d[3], const double Kd[3], const double Dd[3], double *tau);

typedef struct {
    const wc_arm *model;
    double Kd[3], Dd[3], r_d[3];
    double tau[WC_MAX_LINKS];     /* the state */
} wc_reference;

/* ReferenceController(model, Kd, Dd, r_d, tau0); tau0 may be NULL (zeros). The model must
 * outlive the controller. */
void wc_reference_init(wc_reference *c, const wc_arm *model, const double Kd[3],
                       const double Dd[3], const double r_d[3], const double *tau0);
void wc_reference_step(wc_reference *c, const double *q, const double *qd);

#endif
