/* C port of controllers/start.py (consistent_start, series_spring_offset). */
#include "start.h"

#include <math.h>
#include <string.h>

#include "wave.h"

void wc_consistent_start(const wc_robot_model *model, const double *q0, const int *c1, int n1,
                         const int *c2, int n2, const double *b, const double *K, double T_d,
                         double dt, wc_start *out)
{
    memset(out, 0, sizeof *out);
    wc_robot_gravity(model, q0, out->g);
    for (int i = 0; i < n1; i++) out->tau1[i] = out->g[c1[i]];
    for (int i = 0; i < n2; i++) {
        double x = out->g[c2[i]];
        double Kc = wc_effective_stiffness(T_d, b[i], K[i]);
        double r = sqrt(2.0 * b[i]);
        out->Kc[i] = Kc;
        out->tau2[i] = x;
        out->u_v[i] = x / r;
        out->v_2[i] = -x / r;
        out->q2d[i] = q0[c2[i]] + x / K[i];
        out->qv[i] = q0[c2[i]] + x / Kc;
        out->qv_dot[i] = 0.0;
    }
    long long N = (long long)nearbyint(T_d / dt);      /* Python's round: half to even */
    out->E0 = wc_channel_energy_initial(dt, N, n2, out->u_v, out->v_2);
}

void wc_series_spring_offset(const wc_robot_model *model, const double *q, const int *c2,
                             int n2, const double *Kc, double *out)
{
    double g[WC_MAX_LINKS];
    wc_robot_gravity(model, q, g);
    for (int i = 0; i < n2; i++) out[i] = g[c2[i]] / Kc[i];
}
