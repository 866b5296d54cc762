/* C port of controllers/qbar.py (QuasiStaticEstimate, QbarConvergenceError's messages). */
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

int wc_qbar_init(wc_qbar *qb, const wc_arm *model, const int *c1, int n1, const int *c2,
                 int n2, double Kc, double tol, int max_iter, wc_error *err)
{
    memset(qb, 0, sizeof *qb);
    qb->model = model;
    qb->n1 = n1;
    qb->n2 = n2;
    memcpy(qb->c1, c1, sizeof(int) * (size_t)n1);
    memcpy(qb->c2, c2, sizeof(int) * (size_t)n2);
    qb->Kc = Kc;
    qb->tol = tol;
    qb->max_iter = max_iter;
    double bound = wc_arm_gravity_hessian_bound(model, c2, n2);
    qb->contraction = bound / Kc;
    if (!(qb->contraction < 1.0))
        return wc_fail(err, "q2bar cannot be computed: the effective stiffness K_c = "
                       "(T_d/b + 1/K)^-1 = %.6g Nm/rad does not exceed the largest norm of the "
                       "gravity Hessian dg2/dq2 over all configurations, %.6g Nm/rad (Remark 1); "
                       "raise K or b, or lower T_d", Kc, bound);
    return 0;
}

int wc_qbar_solve_with_gravity(wc_qbar *qb, const double *q1, const double *qv,
                               const double *x0, double *q2bar, double *g, double pose[3],
                               wc_error *err)
{
    const wc_arm *model = qb->model;
    int n2 = qb->n2;
    double *q = qb->q;
    double inv = 1.0 / qb->Kc, tol = qb->tol;
    double x[WC_MAX_LINKS], xn[WC_MAX_LINKS];
    for (int i = 0; i < qb->n1; i++) q[qb->c1[i]] = q1[i];
    memcpy(x, x0, sizeof(double) * (size_t)n2);
    double delta = INFINITY;
    for (int it = 1; it <= qb->max_iter; it++) {
        for (int i = 0; i < n2; i++) q[qb->c2[i]] = x[i];
        wc_arm_gravity_and_pose(model, q, g, pose);
        delta = 0.0;
        for (int i = 0; i < n2; i++) xn[i] = qv[i] - inv * g[qb->c2[i]];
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
    char l1[400], lv[400];
    list(q1, qb->n1, l1, sizeof l1);
    list(qv, n2, lv, sizeof lv);
    return wc_fail(err, "q2bar iteration did not converge in %d iterations (last update %.3g rad "
                   "> tol %g rad) at q1 = %s, q_v = %s", qb->max_iter, delta, tol, l1, lv);
}
