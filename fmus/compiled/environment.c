/* C port of plant/environment.py (Wall, Hand, Environment, environment_from, unit_length), the
 * same operations in the same order. The parameters arrive checked (wc_check.c). */
#include "environment.h"

#include <math.h>

double wc_unit_length(const double normal[2], wc_error *err)
{
    double norm = hypot(normal[0], normal[1]);
    if (!(norm > 1e-12))
        return wc_fail(err, "environment parameter 'wall_normal' = (%g, %g): expected a nonzero "
                       "vector (the direction into free space)", normal[0], normal[1]);
    return norm;
}

int wc_wall_init(wc_wall *w, const double point[2], const double normal[2], double k_w,
                 double c_w, double c_t, wc_error *err)
{
    double norm = wc_unit_length(normal, err);
    if (norm < 0) return -1;
    w->px = point[0];
    w->py = point[1];
    w->nx = normal[0] / norm;
    w->ny = normal[1] / norm;
    w->k = k_w;
    w->c = c_w;
    w->ct = c_t;
    return 0;
}

/* d = -n.(p - p_w): positive inside the wall [m] */
double wc_wall_penetration(const wc_wall *w, const double *pose)
{
    return -(w->nx * (pose[0] - w->px) + w->ny * (pose[1] - w->py));
}

/* F_n n + F_t, F_n = max(0, k_w d + c_w d_dot) (never pulls), F_t = -c_t v_t; no moment */
void wc_wall_wrench(const wc_wall *w, const double *pose, const double *twist, double *out)
{
    double d = wc_wall_penetration(w, pose);
    if (!(d > 0.0)) {
        out[0] = out[1] = out[2] = 0.0;
        return;
    }
    double nx = w->nx, ny = w->ny;
    double vn = nx * twist[0] + ny * twist[1];
    double fn = w->k * d - w->c * vn;          /* d_dot = -n.v */
    if (fn < 0.0) fn = 0.0;
    double ct = w->ct;
    out[0] = fn * nx - ct * (twist[0] - vn * nx);
    out[1] = fn * ny - ct * (twist[1] - vn * ny);
    out[2] = 0.0;
}

/* -k_h (r - r_h) - c_h rdot, per axis */
void wc_hand_wrench(const wc_hand *h, const double *pose, const double *twist, double *out)
{
    for (int i = 0; i < 3; i++) out[i] = -h->k[i] * (pose[i] - h->r[i]) - h->c[i] * twist[i];
}

void wc_environment_wrench(const wc_environment *e, const double *pose, const double *twist,
                           double *out)
{
    double fx = 0.0, fy = 0.0, mz = 0.0, w[3];
    if (e->has_wall) {
        wc_wall_wrench(&e->wall, pose, twist, w);
        fx += w[0];
        fy += w[1];
        mz += w[2];
    }
    if (e->has_hand) {
        wc_hand_wrench(&e->hand, pose, twist, w);
        fx += w[0];
        fy += w[1];
        mz += w[2];
    }
    out[0] = fx;
    out[1] = fy;
    out[2] = mz;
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

int wc_environment_from(const wc_params *p, wc_environment *env, int *exists, wc_error *err)
{
    double k_w, c_w, c_t, point[2], normal[2];
    wc_hand *h = &env->hand;
    if (real(p, "k_w", &k_w, err) || real(p, "c_w", &c_w, err) || real(p, "c_t", &c_t, err)
        || vector(p, "wall_point", point, 2, err) || vector(p, "wall_normal", normal, 2, err)
        || vector(p, "k_h", h->k, 3, err) || vector(p, "c_h", h->c, 3, err)
        || vector(p, "r_h", h->r, 3, err))
        return -1;
    if (wc_unit_length(normal, err) < 0) return -1;   /* refused even while no wall acts */
    env->has_wall = k_w != 0.0 || c_w != 0.0 || c_t != 0.0;
    if (env->has_wall && wc_wall_init(&env->wall, point, normal, k_w, c_w, c_t, err)) return -1;
    env->has_hand = 0;
    for (int i = 0; i < 3; i++)
        if (h->k[i] != 0.0 || h->c[i] != 0.0) env->has_hand = 1;
    *exists = env->has_wall || env->has_hand;
    return 0;
}
