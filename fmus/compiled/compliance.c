/* C port of controllers/compliance.py (ComplianceController, solve_small). */
#include "compliance.h"

#include <math.h>
#include <string.h>

#include "task.h"
#include "wave.h"

#define COPY(dst, src, n) memcpy((dst), (src), sizeof(double) * (size_t)(n))

void wc_solve_small(int n, const double *A, const double *y, double *x)
{
    if (n < 1) return;
    if (n == 1) {
        x[0] = y[0] / A[0];
        return;
    }
    double M[WC_MAX_LINKS][WC_MAX_LINKS + 1], tmp[WC_MAX_LINKS + 1];
    for (int i = 0; i < n; i++) {
        COPY(M[i], &A[i * n], n);
        M[i][n] = y[i];
    }
    for (int c = 0; c < n; c++) {
        int p = c;               /* max(range(c, n), key=abs): the first largest */
        for (int r = c + 1; r < n; r++)
            if (fabs(M[r][c]) > fabs(M[p][c])) p = r;
        if (p != c) {
            COPY(tmp, M[c], n + 1);
            COPY(M[c], M[p], n + 1);
            COPY(M[p], tmp, n + 1);
        }
        double piv = M[c][c];
        for (int r = c + 1; r < n; r++) {
            double f = M[r][c] / piv;
            if (f != 0.0)        /* Python's `if f:` (NaN is true) */
                for (int k = c; k <= n; k++) M[r][k] -= f * M[c][k];
        }
    }
    for (int r = n - 1; r >= 0; r--) {
        double acc = M[r][n];
        for (int k = r + 1; k < n; k++) acc -= M[r][k] * x[k];
        x[r] = acc / M[r][r];
    }
}

int wc_design(const char *design, int *out, wc_error *err)
{
    if (design && strcmp(design, "V") == 0) {
        *out = WC_DESIGN_V;
        return 0;
    }
    if (design && strcmp(design, "VI") == 0) {
        *out = WC_DESIGN_VI;
        return 0;
    }
    return wc_fail(err, "C#1 parameter 'design' (C#1 design: 'V' (virtual inertia, Sec. V) or "
                   "'VI' (none, Sec. VI)) = '%s': expected one of 'V', 'VI'",
                   design ? design : "");
}

int wc_compliance_init(wc_compliance *c, const wc_robot_model *model, const int *c1, int n1,
                       const int *c2, int n2, int design, const double *Kd, const double *Dd,
                       const double *r_d, const double *b, double T_d, const double *K,
                       const double *M_v, double dt, const double *qv0, const double *qv_dot0,
                       const double *tau0, const double *u0, const double *q2bar0,
                       double qbar_tol, int qbar_max_iter, const double *Dq1,
                       const double *q_check, wc_error *err)
{
    memset(c, 0, sizeof *c);
    c->model = model;
    c->n1 = n1;
    c->n2 = n2;
    c->m = model->m;
    memcpy(c->c1, c1, sizeof(int) * (size_t)n1);
    memcpy(c->c2, c2, sizeof(int) * (size_t)n2);
    c->design = design;
    COPY(c->Kd, Kd, c->m);
    COPY(c->Dd, Dd, c->m);
    COPY(c->r_d, r_d, model->p);
    COPY(c->b, b, n2);
    COPY(c->K, K, n2);
    COPY(c->M_v, M_v, n2);
    c->T_d = T_d;
    c->dt = dt;
    for (int i = 0; i < n2; i++) c->Kc[i] = wc_effective_stiffness(T_d, b[i], K[i]);
    if (wc_qbar_init(&c->qbar, model, c1, n1, c2, n2, c->Kc, qbar_tol, qbar_max_iter, q_check,
                     err))
        return -1;
    COPY(c->qv, qv0, n2);
    if (qv_dot0) COPY(c->qv_dot, qv_dot0, n2);
    COPY(c->q2bar, q2bar0 ? q2bar0 : qv0, n2);
    if (Dq1)                             /* `Dq1 is not None and any(Dq1)` */
        for (int i = 0; i < n1; i++)
            if (Dq1[i] != 0.0) c->has_Dq1 = 1;
    if (c->has_Dq1) COPY(c->Dq1, Dq1, n1);
    for (int i = 0; i < n2; i++) c->r[i] = sqrt(2.0 * b[i]);
    if (tau0) COPY(c->tau, tau0, n1);
    if (u0) COPY(c->u, u0, n2);
    COPY(c->qv_used, c->qv, n2);
    COPY(c->qv_dot_used, c->qv_dot, n2);
    return 0;
}

/* steps 1-2 of SPEC section 4: q2bar (17) with g and f at (q1, q2bar); Jbar, fbar at
 * (q1, q_v). Nothing of the state changes before q2bar has converged. */
static int common(wc_compliance *c, const double *q1, const double *q1dot, double *gbar,
                  double *J, double *e, wc_error *err)
{
    const wc_robot_model *model = c->model;
    int n1 = c->n1, n2 = c->n2, p = model->p;
    double *q = c->q, *qd = c->qd, *qv = c->qv;
    for (int i = 0; i < n1; i++) {
        q[c->c1[i]] = q1[i];
        qd[c->c1[i]] = q1dot[i];
    }
    for (int i = 0; i < n2; i++) q[c->c2[i]] = qv[i];
    /* warm start: the previous q2bar moved with q_v (dq2bar/dq_v is about 1) */
    double x0[WC_MAX_LINKS], q2bar[WC_MAX_LINKS], ft[WC_MAX_POSE], fb[WC_MAX_POSE];
    for (int i = 0; i < n2; i++) x0[i] = c->q2bar[i] + qv[i] - c->qv_used[i];
    if (wc_qbar_solve_with_gravity(&c->qbar, q1, qv, x0, q2bar, gbar, ft, err)) return -1;
    COPY(c->q2bar, q2bar, n2);
    wc_robot_kinematics(model, q, fb, J);
    wc_task_error(p, c->r_d, fb, e);
    COPY(c->e_ctrl, e, c->m);
    wc_task_error(p, c->r_d, ft, c->e_fig);
    COPY(c->qv_used, qv, n2);
    return 0;
}

/* _damped: C#1's torques with its local joint damping (none: as they are) */
static void damped(wc_compliance *c, const double *q1dot)
{
    if (!c->has_Dq1) return;
    for (int i = 0; i < c->n1; i++) c->tau[i] = c->tau[i] - c->Dq1[i] * q1dot[i];
}

static int step_v(wc_compliance *c, const double *q1, const double *q1dot, const double *v_v,
                  wc_error *err)
{
    const int *c1 = c->c1, *c2 = c->c2;
    const double *Kd = c->Kd, *Dd = c->Dd, *b = c->b, *r = c->r, *M_v = c->M_v;
    int n = c->model->n, n1 = c->n1, n2 = c->n2, m = c->m;
    double gbar[WC_MAX_LINKS], J[WC_MAX_TASK * WC_MAX_LINKS], e[WC_MAX_TASK];
    if (common(c, q1, q1dot, gbar, J, e, err)) return -1;
    double *qd = c->qd, *qvd = c->qv_dot;
    for (int i = 0; i < n2; i++) qd[c2[i]] = qvd[i];
    double w[WC_MAX_TASK];
    for (int k = 0; k < m; k++) {
        const double *Jk = J + k * n;
        double v = 0.0;
        for (int j = 0; j < n; j++) v += Jk[j] * qd[j];
        w[k] = Kd[k] * e[k] - Dd[k] * v;
    }
    /* (20): [tau_1; tau_v1] = gbar - Jbar^T D_d Jbar [q1dot; qv_dot] + Jbar^T K_d (r_d - fbar) */
    double tau_full[WC_MAX_LINKS];
    for (int j = 0; j < n; j++) {
        double acc = gbar[j];
        for (int k = 0; k < m; k++) acc += J[k * n + j] * w[k];
        tau_full[j] = acc;
    }
    for (int i = 0; i < n1; i++) c->tau[i] = tau_full[c1[i]];
    damped(c, q1dot);
    double power = 0.0, dt = c->dt, new_qvd[WC_MAX_LINKS];
    COPY(c->qv_dot_used, qvd, n2);
    for (int i = 0; i < n2; i++) {
        double t2 = b[i] * qvd[i] - r[i] * v_v[i];                             /* (11) */
        c->tau_v2[i] = t2;
        c->u[i] = (b[i] * qvd[i] + t2) / r[i];                                 /* (12) */
        power += t2 * qvd[i];
        new_qvd[i] = qvd[i] + dt * (1.0 / M_v[i]) * (tau_full[c2[i]] - t2);    /* (4) */
    }
    for (int i = 0; i < n2; i++) c->qv[i] += dt * new_qvd[i];
    COPY(c->qv_dot, new_qvd, n2);
    c->power = power;
    return 0;
}

static int step_vi(wc_compliance *c, const double *q1, const double *q1dot, const double *v_v,
                   wc_error *err)
{
    const int *c1 = c->c1, *c2 = c->c2;
    const double *Kd = c->Kd, *Dd = c->Dd, *b = c->b, *r = c->r;
    int n = c->model->n, n1 = c->n1, n2 = c->n2, m = c->m;
    double gbar[WC_MAX_LINKS], J[WC_MAX_TASK * WC_MAX_LINKS], e[WC_MAX_TASK];
    if (common(c, q1, q1dot, gbar, J, e, err)) return -1;
    /* task velocity produced by C#1's joints, and s = Jbar^T K_d (r_d - fbar):
     * kd = K_d e - D_d J_1 q1dot, per task row */
    double kd[WC_MAX_TASK];
    for (int k = 0; k < m; k++) {
        const double *Jk = J + k * n;
        double v = 0.0;
        for (int i = 0; i < n1; i++) v += Jk[c1[i]] * q1dot[i];
        kd[k] = Kd[k] * e[k] - Dd[k] * v;
    }
    /* (25): qv_dot = (b I + Dbar_22)^-1 (sqrt(2b) v_v + gbar_2 + s_2 - Dbar_21 q1dot) */
    double base[WC_MAX_LINKS], rhs[WC_MAX_LINKS], A[WC_MAX_LINKS * WC_MAX_LINKS];
    double qvd[WC_MAX_LINKS];
    for (int i = 0; i < n2; i++) {
        int j = c2[i];
        double acc = gbar[j];
        for (int k = 0; k < m; k++) acc += J[k * n + j] * kd[k];
        base[i] = acc;
    }
    for (int i = 0; i < n2; i++) rhs[i] = r[i] * v_v[i] + base[i];
    for (int a = 0; a < n2; a++)
        for (int cc = 0; cc < n2; cc++) {
            int ja = c2[a], jc = c2[cc];
            double acc = a == cc ? b[a] : 0.0;
            for (int k = 0; k < m; k++) acc += Dd[k] * J[k * n + ja] * J[k * n + jc];
            A[a * n2 + cc] = acc;
        }
    wc_solve_small(n2, A, rhs, qvd);
    /* (24): tau_v2 = gbar_2 + s_2 - Dbar_21 q1dot - Dbar_22 qv_dot; ex = D_d J_2 qv_dot */
    double ex[WC_MAX_TASK];
    for (int k = 0; k < m; k++) {
        const double *Jk = J + k * n;
        double v = 0.0;
        for (int i = 0; i < n2; i++) v += Jk[c2[i]] * qvd[i];
        ex[k] = Dd[k] * v;
    }
    for (int i = 0; i < n2; i++) {
        int j = c2[i];
        double acc = J[j] * ex[0];
        for (int k = 1; k < m; k++) acc += J[k * n + j] * ex[k];
        c->tau_v2[i] = base[i] - acc;
    }
    /* (23): tau_1 = gbar_1 + s_1 - Dbar_11 q1dot - Dbar_12 qv_dot */
    for (int i = 0; i < n1; i++) {
        int j = c1[i];
        double acc = gbar[j];
        for (int k = 0; k < m; k++) acc += J[k * n + j] * (kd[k] - ex[k]);
        c->tau[i] = acc;
    }
    damped(c, q1dot);
    for (int i = 0; i < n2; i++) c->u[i] = (b[i] * qvd[i] + c->tau_v2[i]) / r[i];   /* (12) */
    double power = 0.0, dt = c->dt;
    for (int i = 0; i < n2; i++) {
        power += c->tau_v2[i] * qvd[i];
        c->qv[i] += dt * qvd[i];
    }
    COPY(c->qv_dot, qvd, n2);
    COPY(c->qv_dot_used, qvd, n2);
    c->power = power;
    return 0;
}

int wc_compliance_step(wc_compliance *c, const double *q1, const double *q1dot,
                       const double *v_v, wc_error *err)
{
    return c->design == WC_DESIGN_V ? step_v(c, q1, q1dot, v_v, err)
                                    : step_vi(c, q1, q1dot, v_v, err);
}
