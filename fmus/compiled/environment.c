/* C port of plant/environment.py (Wall, Hand, Environment, environment_from, unit_length), the
 * same operations in the same order. The parameters arrive checked (wc_check.c). */
#include "environment.h"

#include <math.h>
#include <stdio.h>

/* CPython 3.11 Modules/mathmodule.c vector_norm (what math.hypot computes): lossless scaling
 * by a power of two, Veltkamp-Dekker squaring, compensated summation and a differential
 * correction of the square root. vec: n finite, non-negative values, max the largest. */
static double vector_norm(int n, const double *vec, double max)
{
    const double T27 = 134217729.0;     /* ldexp(1.0, 27) + 1.0 */
    double x, scale, oldcsum, csum = 1.0, frac1 = 0.0, frac2 = 0.0, frac3 = 0.0;
    double t, hi, lo, h;
    int max_e;
    if (max == 0.0 || n <= 1) return max;
    frexp(max, &max_e);
    if (max_e >= -1023) {
        scale = ldexp(1.0, -max_e);
        for (int i = 0; i < n; i++) {
            x = vec[i];
            x *= scale;
            t = x * T27;
            hi = t - (t - x);
            lo = x - hi;
            x = hi * hi;
            oldcsum = csum;
            csum += x;
            frac1 += (oldcsum - csum) + x;
            x = 2.0 * hi * lo;
            oldcsum = csum;
            csum += x;
            frac2 += (oldcsum - csum) + x;
            frac3 += lo * lo;
        }
        h = sqrt(csum - 1.0 + (frac1 + frac2 + frac3));
        x = h;
        t = x * T27;
        hi = t - (t - x);
        lo = x - hi;
        x = -hi * hi;
        oldcsum = csum;
        csum += x;
        frac1 += (oldcsum - csum) + x;
        x = -2.0 * hi * lo;
        oldcsum = csum;
        csum += x;
        frac2 += (oldcsum - csum) + x;
        x = -lo * lo;
        oldcsum = csum;
        csum += x;
        frac3 += (oldcsum - csum) + x;
        x = csum - 1.0 + (frac1 + frac2 + frac3);
        return (h + x / (2.0 * h)) / scale;
    }
    /* max_e < -1023 (subnormals): ldexp(1.0, -max_e) would overflow; divide by max */
    for (int i = 0; i < n; i++) {
        x = vec[i];
        x /= max;
        x = x * x;
        oldcsum = csum;
        csum += x;
        frac1 += (oldcsum - csum) + x;
    }
    return max * sqrt(csum - 1.0 + frac1);
}

double wc_py_hypot(int n, const double *x)
{
    double a[8], max = 0.0;
    int found_nan = 0;
    if (n > 8) return NAN;
    for (int i = 0; i < n; i++) {
        a[i] = fabs(x[i]);
        found_nan |= isnan(a[i]);
        if (a[i] > max) max = a[i];
    }
    if (isinf(max)) return max;
    if (found_nan) return NAN;
    return vector_norm(n, a, max);
}

double wc_unit_length(int n, const double *normal, wc_error *err)
{
    double norm = wc_py_hypot(n, normal);
    if (!(norm > 1e-12)) {
        char list[200];
        size_t k = 0;
        list[0] = '\0';
        for (int i = 0; i < n && k < sizeof list; i++)
            k += (size_t)snprintf(list + k, sizeof list - k, "%s%g", i ? ", " : "", normal[i]);
        return wc_fail(err, "environment parameter 'wall_normal' = (%s): expected a nonzero "
                       "vector (the direction into free space)", list);
    }
    return norm;
}

int wc_wall_init(wc_wall *w, int dim, const double *point, const double *normal, double k_w,
                 double c_w, double c_t, wc_error *err)
{
    double norm = wc_unit_length(dim, normal, err);
    if (norm < 0) return -1;
    w->dim = dim;
    for (int i = 0; i < dim; i++) {
        w->p[i] = point[i];
        w->n[i] = normal[i] / norm;
    }
    w->k = k_w;
    w->c = c_w;
    w->ct = c_t;
    return 0;
}

/* d = -n.(p - p_w): positive inside the wall [m] */
double wc_wall_penetration(const wc_wall *w, const double *pose)
{
    double s = w->n[0] * (pose[0] - w->p[0]);
    for (int i = 1; i < w->dim; i++) s += w->n[i] * (pose[i] - w->p[i]);
    return -s;
}

/* F_n n + F_t, F_n = max(0, k_w d + c_w d_dot) (never pulls), F_t = -c_t v_t; no moment */
void wc_wall_wrench(const wc_wall *w, const double *pose, const double *twist, double *out)
{
    int dim = w->dim, size = dim == 2 ? 3 : 6;
    double d = wc_wall_penetration(w, pose);
    for (int i = 0; i < size; i++) out[i] = 0.0;
    if (!(d > 0.0)) return;
    const double *n = w->n;
    double vn = n[0] * twist[0];
    for (int i = 1; i < dim; i++) vn += n[i] * twist[i];
    double fn = w->k * d - w->c * vn;          /* d_dot = -n.v */
    if (fn < 0.0) fn = 0.0;                    /* a wall never pulls */
    double ct = w->ct;
    for (int i = 0; i < dim; i++) out[i] = fn * n[i] - ct * (twist[i] - vn * n[i]);
}

/* -k_h (r - r_h) - c_h rdot, per axis */
void wc_hand_wrench(const wc_hand *h, const double *pose, const double *twist, double *out)
{
    for (int i = 0; i < 3; i++) out[i] = -h->k[i] * (pose[i] - h->r[i]) - h->c[i] * twist[i];
}

void wc_environment_wrench(const wc_environment *e, const double *pose, const double *twist,
                           double *out)
{
    double w[6];
    int size = e->size;
    for (int i = 0; i < size; i++) out[i] = 0.0;
    if (e->has_wall) {
        wc_wall_wrench(&e->wall, pose, twist, w);
        for (int i = 0; i < size; i++) out[i] += w[i];
    }
    if (e->has_hand) {
        wc_hand_wrench(&e->hand, pose, twist, w);
        for (int i = 0; i < size; i++) out[i] += w[i];
    }
}

static int real(const wc_params *p, const char *name, double *out, wc_error *err)
{
    return wc_param_real(p, name, out) ? wc_fail(err, "environment: parameter '%s' missing", name)
                                       : 0;
}

static int vector(const wc_params *p, const char *name, double *out, int n, wc_error *err)
{
    int got = wc_param_vector(p, name, out, n);
    return got != n ? wc_fail(err, "environment: parameter '%s' has %d values, expected %d", name,
                              got, n) : 0;
}

int wc_environment_from(const wc_params *p, int spatial, wc_environment *env, int *exists,
                        wc_error *err)
{
    double k_w, c_w, c_t, point[3], normal[3];
    int dim = spatial ? 3 : 2;
    wc_hand *h = &env->hand;
    if (real(p, "k_w", &k_w, err) || real(p, "c_w", &c_w, err) || real(p, "c_t", &c_t, err)
        || vector(p, "wall_point", point, dim, err) || vector(p, "wall_normal", normal, dim, err)
        || vector(p, "k_h", h->k, 3, err) || vector(p, "c_h", h->c, 3, err)
        || vector(p, "r_h", h->r, 3, err))
        return -1;
    if (wc_unit_length(dim, normal, err) < 0) return -1;   /* refused even while no wall acts */
    env->size = spatial ? 6 : 3;
    env->has_wall = k_w != 0.0 || c_w != 0.0 || c_t != 0.0;
    if (env->has_wall && wc_wall_init(&env->wall, dim, point, normal, k_w, c_w, c_t, err))
        return -1;
    env->has_hand = 0;
    for (int i = 0; i < 3; i++)
        if (h->k[i] != 0.0 || h->c[i] != 0.0) env->has_hand = 1;
    if (env->has_hand && spatial) {
        char k[200], c[200];
        snprintf(k, sizeof k, "(%.17g, %.17g, %.17g)", h->k[0], h->k[1], h->k[2]);
        snprintf(c, sizeof c, "(%.17g, %.17g, %.17g)", h->c[0], h->c[1], h->c[2]);
        return wc_fail(err, "environment parameters 'k_h' = %s, 'c_h' = %s: the hand holds the "
                       "planar arm's tip only; a spatial robot's environment is a wall", k, c);
    }
    *exists = env->has_wall || env->has_hand;
    return 0;
}
