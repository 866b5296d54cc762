/* C port of controllers/wave.py: wave variables (eqs. 5-8), their power, the effective
 * stiffness of the wave teleoperator and the channel's energy bookkeeping (SPEC section 7). */
#ifndef WC_WAVE_H
#define WC_WAVE_H

/* (5), (6): u = (b xd + F)/sqrt(2b), v = (b xd - F)/sqrt(2b), n entries */
void wc_to_waves(double b, int n, const double *xd, const double *F, double *u, double *v);
/* (7), (8): xd = (u + v)/sqrt(2b), F = sqrt(b/2) (u - v) */
void wc_from_waves(double b, int n, const double *u, const double *v, double *xd, double *F);
/* |u|^2/2 - |v|^2/2 */
double wc_wave_power(int n, const double *u, const double *v);
/* K_c = (T_d/b + 1/K)^-1 */
double wc_effective_stiffness(double T_d, double b, double K);

/* ChannelEnergy: E[k] = E0 + sum dt (power_in - power_out) */
typedef struct {
    double dt, E0, E;
} wc_channel_energy;

void wc_channel_energy_init(wc_channel_energy *c, double dt, double E0);
double wc_channel_energy_update(wc_channel_energy *c, double power_in, double power_out);
/* ChannelEnergy.initial: lines filled with n_delay copies of u0 (n entries) and v0 */
double wc_channel_energy_initial(double dt, long long n_delay, int n, const double *u0,
                                 const double *v0);

#endif
