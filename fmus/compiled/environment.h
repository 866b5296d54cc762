/* C port of plant/environment.py: the passive environments at the tip (SPEC section 8). */
#ifndef WC_ENVIRONMENT_H
#define WC_ENVIRONMENT_H

#include "wc_block.h"

/* Wall: a line through (px, py) with unit normal (nx, ny) into free space */
typedef struct {
    double px, py, nx, ny, k, c, ct;
} wc_wall;

/* Hand: a spring-damper to an anchor pose, per axis */
typedef struct {
    double k[3], c[3], r[3];
} wc_hand;

/* Environment: the sum of its elements, the wall first (as environment_from builds it) */
typedef struct {
    int has_wall, has_hand;
    wc_wall wall;
    wc_hand hand;
} wc_environment;

/* unit_length: |normal|, or -1 with the message naming wall_normal when it is (nearly) zero */
double wc_unit_length(const double normal[2], wc_error *err);
int wc_wall_init(wc_wall *w, const double point[2], const double normal[2], double k_w,
                 double c_w, double c_t, wc_error *err);
double wc_wall_penetration(const wc_wall *w, const double *pose);
void wc_wall_wrench(const wc_wall *w, const double *pose, const double *twist, double *out);
void wc_hand_wrench(const wc_hand *h, const double *pose, const double *twist, double *out);
void wc_environment_wrench(const wc_environment *e, const double *pose, const double *twist,
                           double *out);
/* environment_from: the environment of the parameters k_w, c_w, c_t, wall_point[1..2],
 * wall_normal[1..2], k_h[1..3], c_h[1..3], r_h[1..3]; *exists = 0 when it exerts nothing
 * (Python's None). 0, or -1 with the message */
int wc_environment_from(const wc_params *p, wc_environment *env, int *exists, wc_error *err);

#endif
