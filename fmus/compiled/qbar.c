/* C port of controllers/qbar.py (QuasiStaticEstimate, _spectral_norm, QbarConvergenceError's
 * messages). */
#include "qbar.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* "[x1, x2, ...]" with every x as %.17g (it reads back as the same double) */
static void list(const double *x, int n, char *buf, size_t size)
{
    size_t k = (size_t)snprintf(buf, size, "[");
    for (int i = 0; i < n && k < size; i++)
        k += (size_t)snprintf(buf + k, size - k, "%s%.17g", i ? ", " : "", x[i]);
    if (k < size) snprintf(buf + k, size - k, "]");
}

/* C#2's joint names, ", "-separated */
static void names(const wc_qbar *qb, char *buf, size_t size)
{
    size_t k = 0;
    buf[0] = '\0';
    for (int i = 0; i < qb->n2 && k < size; i++) {
        char own[32];
        k += (size_t)snprintf(buf + k, size - k, "%s%s", i ? ", " : "",
                              wc_robot_joint_name(qb->model, qb->c2[i], own, sizeof own));
    }
}

double wc_spectral_norm(int n, const double *S)
{
    if (n == 0) return 0.0;
    double StS[WC_MAX_LINKS * WC_MAX_LINKS], x[WC_MAX_LINKS], y[WC_MAX_LINKS];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double acc = 0.0;
            for (int k = 0; k < n; k++) acc += S[k * n + i] * S[k * n + j];
            StS[i * n + j] = acc;
        }
    double acc = 0.0;
    for (int i = 0; i < n * n; i++) acc += S[i] * S[i];
    double frob = sqrt(acc);
    if (frob == 0.0) return 0.0;
    for (int i = 0; i < n; i++) x[i] = 1.0;
    double lam = 0.0;
    for (int it = 0; it < 200; it++) {
        for (int i = 0; i < n; i++) {
            double a = 0.0;
            for (int j = 0; j < n; j++) a += StS[i * n + j] * x[j];
            y[i] = a;
        }
        double sy = 0.0, sx = 0.0;
        for (int i = 0; i < n; i++) sy += y[i] * y[i];
        double norm = sqrt(sy);
        if (norm == 0.0) return 0.0;
        for (int i = 0; i < n; i++) sx += x[i] * x[i];
        double next = norm / sqrt(sx);
        for (int i = 0; i < n; i++) x[i] = y[i] / norm;
        if (fabs(next - lam) <= 1e-12 * next) return sqrt(next);
        lam = next;
    }
    return frob;
}

int wc_qbar_init(wc_qbar *qb, const wc_robot_model *model, const int *c1, int n1,
                 const int *c2, int n2, const double *Kc, double tol, int max_iter,
                 const double *q_check, wc_error *err)
{
    memset(qb, 0, sizeof *qb);
    qb->model = model;
    qb->n1 = n1;
    qb->n2 = n2;
    memcpy(qb->c1, c1, sizeof(int) * (size_t)n1);
    memcpy(qb->c2, c2, sizeof(int) * (size_t)n2);
    memcpy(qb->Kc, Kc, sizeof(double) * (size_t)n2);
    for (int i = 0; i < n2; i++) qb->inv[i] = 1.0 / Kc[i];
    qb->tol = tol;
    qb->max_iter = max_iter;
    if (model->kind == WC_ROBOT_PLANAR) {    /* the planar arm: over every configuration */
        double bound = wc_arm_gravity_hessian_bound(&model->arm, c2, n2);
        double kc = Kc[0];                   /* min(Kc): the first smallest */
        for (int i = 1; i < n2; i++)
            if (Kc[i] < kc) kc = Kc[i];
        qb->contraction = bound / kc;
        if (!(qb->contraction < 1.0))
            return wc_fail(err, "q2bar cannot be computed: the effective stiffness K_c = "
                           "(T_d/b + 1/K)^-1 = %.6g Nm/rad does not exceed the largest norm of "
                           "the gravity Hessian dg2/dq2 over all configurations, %.6g Nm/rad "
                           "(Remark 1); raise K or b, or lower T_d", kc, bound);
        return 0;
    }
    /* a spatial robot: the contraction factor at the start configuration */
    double H[WC_MAX_LINKS * WC_MAX_LINKS] = {0}, S[WC_MAX_LINKS * WC_MAX_LINKS] = {0};
    wc_robot_gravity_jacobian(model, q_check, c2, n2, H);
    for (int i = 0; i < n2; i++)
        for (int j = 0; j < n2; j++) S[i * n2 + j] = qb->inv[i] * H[i * n2 + j];
    qb->contraction = wc_spectral_norm(n2, S);
    if (!(qb->contraction < 1.0)) {
        char joints[1024], kcs[1024];
        size_t k = 0;
        names(qb, joints, sizeof joints);
        kcs[0] = '\0';
        for (int i = 0; i < n2 && k < sizeof kcs; i++)
            k += (size_t)snprintf(kcs + k, sizeof kcs - k, "%s%.6g", i ? ", " : "", Kc[i]);
        return wc_fail(err, "q2bar cannot be computed for C#2's joints (%s): at the start "
                       "configuration the map x -> q_v - K_c^-1 g_2(q1, x) has the contraction "
                       "factor ||K_c^-1 dg2/dq2|| = %.6g >= 1 (K_c = %s; Remark 1); raise K or "
                       "b, or lower T_d", joints, qb->contraction, kcs);
    }
    return 0;
}

int wc_qbar_solve_with_gravity(wc_qbar *qb, const double *q1, const double *qv,
                               const double *x0, double *q2bar, double *g, double *pose,
                               wc_error *err)
{
    const wc_robot_model *model = qb->model;
    int n2 = qb->n2;
    double *q = qb->q;
    const double *inv = qb->inv;
    double tol = qb->tol;
    double x[WC_MAX_LINKS], xn[WC_MAX_LINKS];
    for (int i = 0; i < qb->n1; i++) q[qb->c1[i]] = q1[i];
    memcpy(x, x0, sizeof(double) * (size_t)n2);
    double delta = INFINITY;
    for (int it = 1; it <= qb->max_iter; it++) {
        for (int i = 0; i < n2; i++) q[qb->c2[i]] = x[i];
        wc_robot_gravity_and_pose(model, q, g, pose);
        delta = 0.0;
        for (int i = 0; i < n2; i++) xn[i] = qv[i] - inv[i] * g[qb->c2[i]];
        for (int i = 0; i < n2; i++) {
            double d = fabs(xn[i] - x[i]);
            if (d > delta) delta = d;
        }
        if (delta <= tol) {
            qb->iterations = it;
            memcpy(q2bar, x, sizeof(double) * (size_t)n2);
            return 0;
        }
        memcpy(x, xn, sizeof(double) * (size_t)n2);
    }
    char l1[1200], lv[1200], which[1100] = "", bound[64] = "";
    list(q1, qb->n1, l1, sizeof l1);
    list(qv, n2, lv, sizeof lv);
    if (model->kind == WC_ROBOT_SPATIAL) {    /* a spatial robot: name them */
        char joints[1024];
        names(qb, joints, sizeof joints);
        snprintf(which, sizeof which, " for C#2's joints (%s)", joints);
        snprintf(bound, sizeof bound, "; contraction factor at the start %.3g", qb->contraction);
    }
    return wc_fail(err, "q2bar iteration%s did not converge in %d iterations (last update %.3g "
                   "rad > tol %g rad%s) at q1 = %s, q_v = %s", which, qb->max_iter, delta, tol,
                   bound, l1, lv);
}
