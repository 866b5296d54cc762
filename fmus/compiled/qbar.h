/* C port of controllers/qbar.py: the quasi-static estimate q2bar(q1, q_v) of C#2's joints
 * (Sec. V-A, eq. 17, Remark 1), by fixed-point iteration of x = q_v - K_c^-1 g_2(q1, x). */
#ifndef WC_QBAR_H
#define WC_QBAR_H

#include "robot.h"

typedef struct {
    const wc_robot_model *model;
    int c1[WC_MAX_LINKS], c2[WC_MAX_LINKS], n1, n2;
    double Kc[WC_MAX_LINKS], inv[WC_MAX_LINKS], tol, contraction;
    int max_iter;
    double q[WC_MAX_LINKS];       /* work vector (no state) */
    int iterations;               /* of the latest solve */
} wc_qbar;

/* ||S||_2 of an n x n row-major S (qbar.py _spectral_norm: power iteration on S^T S) */
double wc_spectral_norm(int n, const double *S);

/* QuasiStaticEstimate(model, c1, c2, Kc, tol, max_iter, q_check): Kc one per C#2 joint. -1
 * with the message (the Python's refusal, in C's formats) when the iteration is not a
 * contraction: the planar arm's gravity Hessian bound reaches min K_c; a spatial robot's
 * ||K_c^-1 dg2/dq2|| at q_check (its start) is not below 1. The model must outlive the
 * estimate. */
int wc_qbar_init(wc_qbar *qb, const wc_robot_model *model, const int *c1, int n1,
                 const int *c2, int n2, const double *Kc, double tol, int max_iter,
                 const double *q_check, wc_error *err);

/* solve_with_gravity(q1, qv, x0): q2bar (n2), g(q1, q2bar) (n) and f(q1, q2bar) (a pose); -1
 * with the message (the Python's refusal, in C's formats) when it does not converge in
 * max_iter iterations */
int wc_qbar_solve_with_gravity(wc_qbar *qb, const double *q1, const double *qv,
                               const double *x0, double *q2bar, double *g, double *pose,
                               wc_error *err);

#endif
