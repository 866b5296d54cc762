/* C port of controllers/compliance.py: C#1's Cartesian compliance controller through the
 * virtual coordinates q_v (Section V with virtual inertia M_v, Section VI without), in the
 * model's task space (m = 3 rows planar, 6 spatial). */
#ifndef WC_COMPLIANCE_H
#define WC_COMPLIANCE_H

#include "qbar.h"
#include "robot.h"

enum { WC_DESIGN_V, WC_DESIGN_VI };

typedef struct {
    const wc_robot_model *model;
    int c1[WC_MAX_LINKS], c2[WC_MAX_LINKS], n1, n2, m;
    int design;
    double Kd[WC_MAX_TASK], Dd[WC_MAX_TASK], r_d[WC_MAX_POSE], T_d, dt;
    /* one per C#2 joint */
    double b[WC_MAX_LINKS], K[WC_MAX_LINKS], M_v[WC_MAX_LINKS], Kc[WC_MAX_LINKS];
    double r[WC_MAX_LINKS];
    int has_Dq1;                  /* local joint damping of C#1's joints (Python: not None) */
    double Dq1[WC_MAX_LINKS];
    wc_qbar qbar;
    double q[WC_MAX_LINKS], qd[WC_MAX_LINKS];    /* work vectors (no state) */
    /* the state (ComplianceBlock.LAYOUT names its groups; c1_block.c says where each lives) */
    double qv[WC_MAX_LINKS], qv_dot[WC_MAX_LINKS], q2bar[WC_MAX_LINKS];
    double tau[WC_MAX_LINKS], u[WC_MAX_LINKS], qv_used[WC_MAX_LINKS];
    double qv_dot_used[WC_MAX_LINKS], tau_v2[WC_MAX_LINKS];
    double e_fig[WC_MAX_TASK], e_ctrl[WC_MAX_TASK], power;
} wc_compliance;

/* "V" or "VI" to WC_DESIGN_*; -1 with the declaration's message otherwise */
int wc_design(const char *design, int *out, wc_error *err);

/* ComplianceController(model, c1, c2, design=, Kd=, Dd=, r_d=, b=, T_d=, K=, M_v=, dt=,
 * qv0=, qv_dot0=, tau0=, u0=, q2bar0=, qbar_tol=, qbar_max_iter=, Dq1=, q_check=): Kd, Dd of
 * the model's task size, r_d a pose, b, K, M_v one per C#2 joint; qv_dot0, tau0, u0, q2bar0,
 * Dq1 may be NULL (zeros; q2bar0: qv0; Dq1: none); q_check (a spatial robot's q2bar check at
 * its start) NULL for the planar arm. The model must outlive the controller. */
int wc_compliance_init(wc_compliance *c, const wc_robot_model *model, const int *c1, int n1,
                       const int *c2, int n2, int design, const double *Kd, const double *Dd,
                       const double *r_d, const double *b, double T_d, const double *K,
                       const double *M_v, double dt, const double *qv0, const double *qv_dot0,
                       const double *tau0, const double *u0, const double *q2bar0,
                       double qbar_tol, int qbar_max_iter, const double *Dq1,
                       const double *q_check, wc_error *err);

/* one sample: inputs q1, q1dot (n1), v_v (n2); outputs in c->tau, c->u and the diagnostics.
 * On failure (q2bar does not converge) the state is unchanged. */
int wc_compliance_step(wc_compliance *c, const double *q1, const double *q1dot,
                       const double *v_v, wc_error *err);


/* solve_small: A x = y for an n x n row-major A (Gaussian elimination, partial pivoting) */
void wc_solve_small(int n, const double *A, const double *y, double *x);

#endif
