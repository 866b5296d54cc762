/* C port of controllers/reference.py (reference_law, ReferenceController). */
#include "reference.h"

#include <string.h>

void wc_reference_law(const wc_arm *model, const double *q, const double *qd,
                      const double r_d[3], const double Kd[3], const double Dd[3], double *tau)
{
    int n = model->n;
    double g[WC_MAX_LINKS], f[3], Jx[WC_MAX_LINKS], Jy[WC_MAX_LINKS], Jp[WC_MAX_LINKS];
    wc_arm_gravity(model, q, g);
    wc_arm_kinematics(model, q, f, Jx, Jy, Jp);
    double vx = 0.0, vy = 0.0, vp = 0.0;
    for (int j = 0; j < n; j++) {
        vx += Jx[j] * qd[j];
        vy += Jy[j] * qd[j];
        vp += Jp[j] * qd[j];
    }
    double wx = Kd[0] * (r_d[0] - f[0]) - Dd[0] * vx;
    double wy = Kd[1] * (r_d[1] - f[1]) - Dd[1] * vy;
    double wp = Kd[2] * (r_d[2] - f[2]) - Dd[2] * vp;
    for (int j = 0; j < n; j++) tau[j] = g[j] + Jx[j] * wx + Jy[j] * wy + Jp[j] * wp;
}

void wc_reference_init(wc_reference *c, const wc_arm *model, const double Kd[3],
                       const double Dd[3], const double r_d[3], const double *tau0)
{
    memset(c, 0, sizeof *c);
    c->model = model;
    memcpy(c->Kd, Kd, sizeof c->Kd);
    memcpy(c->Dd, Dd, sizeof c->Dd);
    memcpy(c->r_d, r_d, sizeof c->r_d);
    if (tau0) memcpy(c->tau, tau0, sizeof(double) * (size_t)model->n);
}

void wc_reference_step(wc_reference *c, const double *q, const double *qd)
{
    wc_reference_law(c->model, q, qd, c->r_d, c->Kd, c->Dd, c->tau);
}
