/* C port of controllers/qbar.py: the quasi-static estimate q2bar(q1, q_v) of C#2's joints
 * (Sec. V-A, eq. 17, Remark 1), by fixed-point iteration of x = q_v - K_c^-1 g_2(q1, x). */
#ifndef WC_QBAR_H
#define WC_QBAR_H

#include "arm.h"

typedef struct {
    const wc_arm *model;
    int c1[WC_MAX_LINKS], c2[WC_MAX_LINKS], n1, n2;
    double Kc, tol, contraction;
    int max_iter;
    double q[WC_MAX_LINKS];       /* work vector (no state) */
    int iterations;               /* of the latest solve */
} wc_qbar;

/* QuasiStaticEstimate(model, c1, c2, Kc, tol, max_iter): -1 with the message (the Python's
 * refusal, in C's formats) when the iteration is not a contraction (the gravity Hessian bound
 * reaches K_c). The model must outlive the estimate. */
int wc_qbar_init(wc_qbar *qb, const wc_arm *model, const int *c1, int n1, const int *c2,
                 int n2, double Kc, double tol, int max_iter, wc_error *err);

/* solve_with_gravity(q1, qv, x0): q2bar (n2), g(q1, q2bar) (n) and f(q1, q2bar); -1 with the
 * message (the Python's refusal, in C's formats) when it does not converge in max_iter
 * iterations */
int wc_qbar_solve_with_gravity(wc_qbar *qb, const double *q1, const double *qv,
                               const double *x0, double *q2bar, double *g, double pose[3],
                               wc_error *err);

#endif
