/* C port of controllers/compliance.py: C#1's Cartesian compliance controller through the
 * virtual coordinates q_v (Section V with virtual inertia M_v, Section VI without). */
#ifndef WC_COMPLIANCE_H
#define WC_COMPLIANCE_H

#include "arm.h"
#include "qbar.h"

enum { WC_DESIGN_V, WC_DESIGN_VI };

typedef struct {
    const wc_arm *model;
    int c1[WC_MAX_LINKS], c2[WC_MAX_LINKS], n1, n2;
    int design;
    double Kd[3], Dd[3], r_d[3], b, T_d, K, M_v, dt, Kc, r;
    wc_qbar qbar;
    double q[WC_MAX_LINKS], qd[WC_MAX_LINKS];    /* work vectors (no state) */
    /* the state (ComplianceBlock.LAYOUT names its groups; c1_block.c says where each lives) */
    double qv[WC_MAX_LINKS], qv_dot[WC_MAX_LINKS], q2bar[WC_MAX_LINKS];
    double tau[WC_MAX_LINKS], u[WC_MAX_LINKS], qv_used[WC_MAX_LINKS];
    double qv_dot_used[WC_MAX_LINKS], tau_v2[WC_MAX_LINKS];
    double e_fig[3], e_ctrl[3], power;
} wc_compliance;

/* "V" or "VI" to WC_DESIGN_*; -1 with the declaration's message otherwise */
int wc_design(const char *design, int *out, wc_error *err);

/* ComplianceController(model, c1, c2, design=, Kd=, Dd=, r_d=, b=, T_d=, K=, M_v=, dt=,
 * qv0=, qv_dot0=, tau0=, u0=, q2bar0=, qbar_tol=, qbar_max_iter=): qv_dot0, tau0, u0, q2bar0
 * may be NULL (zeros; q2bar0: qv0). The model must outlive the controller. */
int wc_compliance_init(wc_compliance *c, const wc_arm *model, const int *c1, int n1,
                       const int *c2, int n2, int design, const double Kd[3],
                       const double Dd[3], const double r_d[3], double b, double T_d, double K,
                       double M_v, double dt, const double *qv0, const double *qv_dot0,
                       const double *tau0, const double *u0, const double *q2bar0,
                       double qbar_tol, int qbar_max_iter, wc_error *err);

/* one sample: inputs q1, q1dot (n1), v_v (n2); outputs in c->tau, c->u and the diagnostics.
 * On failure (q2bar does not converge) the state is unchanged. */
int wc_compliance_step(wc_compliance *c, const double *q1, const double *q1dot,
                       const double *v_v, wc_error *err);


/* solve_small: A x = y for an n x n row-major A (Gaussian elimination, partial pivoting) */
void wc_solve_small(int n, const double *A, const double *y, double *x);

#endif
