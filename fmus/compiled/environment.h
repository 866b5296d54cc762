/* C port of plant/environment.py: the passive environments at the tip (SPEC sections 8, 11). */
#ifndef WC_ENVIRONMENT_H
#define WC_ENVIRONMENT_H

#include "wc_block.h"

/* Wall: a line (dim 2: the planar arm) or a plane (dim 3: a spatial robot) through p with unit
 * normal n into free space; its wrench has 3 entries (F_x, F_y, 0) or 6 (F, 0, 0, 0) */
typedef struct {
    int dim;
    double p[3], n[3], k, c, ct;
} wc_wall;

/* Hand: a spring-damper to an anchor pose, per axis (the planar arm only) */
typedef struct {
    double k[3], c[3], r[3];
} wc_hand;

/* Environment: the sum of its elements, the wall first (as environment_from builds it); its
 * wrench has `size` entries (3 planar, 6 spatial) */
typedef struct {
    int has_wall, has_hand, size;
    wc_wall wall;
    wc_hand hand;
} wc_environment;

/* math.hypot(*x) of CPython 3.11 (its vector_norm: not libm's hypot), n values */
double wc_py_hypot(int n, const double *x);
/* unit_length: |normal| (n = 2 or 3 values), or -1 with the message naming wall_normal when it
 * is (nearly) zero */
double wc_unit_length(int n, const double *normal, wc_error *err);
int wc_wall_init(wc_wall *w, int dim, const double *point, const double *normal, double k_w,
                 double c_w, double c_t, wc_error *err);
double wc_wall_penetration(const wc_wall *w, const double *pose);
void wc_wall_wrench(const wc_wall *w, const double *pose, const double *twist, double *out);
void wc_hand_wrench(const wc_hand *h, const double *pose, const double *twist, double *out);
void wc_environment_wrench(const wc_environment *e, const double *pose, const double *twist,
                           double *out);
/* environment_from: the environment of the parameters k_w, c_w, c_t, wall_point[1..d],
 * wall_normal[1..d], k_h[1..3], c_h[1..3], r_h[1..3] (d = 2 for the planar arm, 3 for a
 * spatial robot: `spatial`); *exists = 0 when it exerts nothing (Python's None). 0, or -1 with
 * the message */
int wc_environment_from(const wc_params *p, int spatial, wc_environment *env, int *exists,
                        wc_error *err);

#endif
