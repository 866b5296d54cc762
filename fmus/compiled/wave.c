/* C port of controllers/wave.py (stored_energy, which reads whole delay lines, is left to
 * the Python: no block uses it). */
#include "wave.h"

#include <math.h>

void wc_to_waves(double b, int n, const double *xd, const double *F, double *u, double *v)
{
    double r = sqrt(2.0 * b);
    for (int i = 0; i < n; i++) {
        u[i] = (b * xd[i] + F[i]) / r;
        v[i] = (b * xd[i] - F[i]) / r;
    }
}

void wc_from_waves(double b, int n, const double *u, const double *v, double *xd, double *F)
{
    double r = sqrt(2.0 * b);
    double h = sqrt(b / 2.0);
    for (int i = 0; i < n; i++) {
        xd[i] = (u[i] + v[i]) / r;
        F[i] = h * (u[i] - v[i]);
    }
}

double wc_wave_power(int n, const double *u, const double *v)
{
    double su = 0.0, sv = 0.0;
    for (int i = 0; i < n; i++) su += u[i] * u[i];
    for (int i = 0; i < n; i++) sv += v[i] * v[i];
    return 0.5 * (su - sv);
}

double wc_effective_stiffness(double T_d, double b, double K)
{
    return 1.0 / (T_d / b + 1.0 / K);
}

void wc_channel_energy_init(wc_channel_energy *c, double dt, double E0)
{
    c->dt = dt;
    c->E0 = E0;
    c->E = E0;
}

double wc_channel_energy_update(wc_channel_energy *c, double power_in, double power_out)
{
    c->E += c->dt * (power_in - power_out);
    return c->E;
}

double wc_channel_energy_initial(double dt, long long n_delay, int n, const double *u0,
                                 const double *v0)
{
    double su = 0.0, sv = 0.0;
    for (int i = 0; i < n; i++) su += u0[i] * u0[i];
    for (int i = 0; i < n; i++) sv += v0[i] * v0[i];
    return 0.5 * dt * (double)n_delay * (su + sv);
}
