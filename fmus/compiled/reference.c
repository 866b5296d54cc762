/* C port of controllers/reference.py (reference_law, ReferenceController). */
#include "reference.h"

#include <string.h>

#include "task.h"

void wc_reference_law(const wc_robot_model *model, const double *q, const double *qd,
                      const double *r_d, const double *Kd, const double *Dd, const double *Dq,
                      double *tau)
{
    int n = model->n, m = model->m;
    double g[WC_MAX_LINKS], f[WC_MAX_POSE], J[WC_MAX_TASK * WC_MAX_LINKS], e[WC_MAX_TASK];
    double w[WC_MAX_TASK];
    wc_robot_gravity(model, q, g);
    wc_robot_kinematics(model, q, f, J);
    wc_task_error(model->p, r_d, f, e);
    for (int k = 0; k < m; k++) {
        const double *Jk = J + k * n;
        double v = 0.0;
        for (int j = 0; j < n; j++) v += Jk[j] * qd[j];
        w[k] = Kd[k] * e[k] - Dd[k] * v;
    }
    for (int j = 0; j < n; j++) {
        double acc = g[j];
        for (int k = 0; k < m; k++) acc += J[k * n + j] * w[k];
        tau[j] = acc;
    }
    if (Dq)
        for (int j = 0; j < n; j++) tau[j] = tau[j] - Dq[j] * qd[j];
}

void wc_reference_init(wc_reference *c, const wc_robot_model *model, const double *Kd,
                       const double *Dd, const double *r_d, const double *tau0,
                       const double *Dq)
{
    memset(c, 0, sizeof *c);
    c->model = model;
    memcpy(c->Kd, Kd, sizeof(double) * (size_t)model->m);
    memcpy(c->Dd, Dd, sizeof(double) * (size_t)model->m);
    memcpy(c->r_d, r_d, sizeof(double) * (size_t)model->p);
    if (Dq)                                  /* `Dq is not None and any(Dq)` */
        for (int j = 0; j < model->n; j++)
            if (Dq[j] != 0.0) c->has_Dq = 1;
    if (c->has_Dq) memcpy(c->Dq, Dq, sizeof(double) * (size_t)model->n);
    if (tau0) memcpy(c->tau, tau0, sizeof(double) * (size_t)model->n);
}

void wc_reference_step(wc_reference *c, const double *q, const double *qd)
{
    wc_reference_law(c->model, q, qd, c->r_d, c->Kd, c->Dd, c->has_Dq ? c->Dq : NULL, c->tau);
}
