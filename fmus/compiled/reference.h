/* C port of controllers/reference.py: the reference compliance law (3) and ReferenceController,
 * in the model's task space, with the local joint damping of SPEC section 11.
 * DelayedReference (the single-object version of the delay placements) is not ported: in a
 * co-simulation the placements are made by wiring ReferenceController blocks, and no block
 * uses it. */
#ifndef WC_REFERENCE_H
#define WC_REFERENCE_H

#include "robot.h"

/* (3): tau = g(q) - J^T D_d J qd + J^T K_d (r_d - f(q)) (the task error of task.c), then
 * - D_q qd when Dq is not NULL */
void wc_reference_law(const wc_robot_model *model, const double *q, const double *qd,
                      const double *r_d, const double *Kd, const double *Dd, const double *Dq,
                      double *tau);

typedef struct {
    const wc_robot_model *model;
    double Kd[WC_MAX_TASK], Dd[WC_MAX_TASK], r_d[WC_MAX_POSE];
    int has_Dq;
    double Dq[WC_MAX_LINKS];
    double tau[WC_MAX_LINKS];     /* the state */
} wc_reference;

/* ReferenceController(model, Kd, Dd, r_d, tau0, Dq); tau0 may be NULL (zeros), Dq NULL (none;
 * all zero is none too). The model must outlive the controller. */
void wc_reference_init(wc_reference *c, const wc_robot_model *model, const double *Kd,
                       const double *Dd, const double *r_d, const double *tau0,
                       const double *Dq);
void wc_reference_step(wc_reference *c, const double *q, const double *qd);

#endif
