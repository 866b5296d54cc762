/* C port of controllers/start.py: the consistent start at static equilibrium (SPEC section 5). */
#ifndef WC_START_H
#define WC_START_H

#include "robot.h"

/* ConsistentStart: *_1 over C#1's joints, *_2 and qv* over C#2's (n1, n2 entries) */
typedef struct {
    double g[WC_MAX_LINKS];       /* g(q0) */
    double tau1[WC_MAX_LINKS];    /* g_1(q0) */
    double tau2[WC_MAX_LINKS];    /* g_2(q0) */
    double q2d[WC_MAX_LINKS];     /* q2 + K^-1 g_2 */
    double qv[WC_MAX_LINKS];      /* q2 + K_c^-1 g_2 */
    double qv_dot[WC_MAX_LINKS];  /* zero */
    double u_v[WC_MAX_LINKS];     /* g_2 / sqrt(2b) */
    double v_2[WC_MAX_LINKS];     /* -g_2 / sqrt(2b) */
    double Kc[WC_MAX_LINKS];      /* (T_d/b + 1/K)^-1 per C#2 joint */
    double E0;
} wc_start;

/* consistent_start(model, q0, c1, c2, b=, K=, T_d=, dt=): b and K one per C#2 joint */
void wc_consistent_start(const wc_robot_model *model, const double *q0, const int *c1, int n1,
                         const int *c2, int n2, const double *b, const double *K, double T_d,
                         double dt, wc_start *out);

/* series_spring_offset: K_c^-1 g_2(q) (n2 entries, Kc one per C#2 joint) */
void wc_series_spring_offset(const wc_robot_model *model, const double *q, const int *c2,
                             int n2, const double *Kc, double *out);

#endif
