/* Helpers of the blocks: parameters.py whole_multiple, fmus/block.py samples_per_step and
 * controllers/parameters.py delay_samples (their messages word for word). */
#include "wc_block.h"

#include <math.h>

long wc_whole_multiple(double value, double unit, double *ratio)
{
    *ratio = value / unit;
    double n = nearbyint(*ratio);   /* round(): half to even, as the default rounding mode */
    double scale = fabs(n) > 1.0 ? fabs(n) : 1.0;
    return fabs(*ratio - n) <= 1e-9 * scale ? (long)n : -1;
}

long wc_samples_per_step(double h, double dt, const char *who, wc_error *err)
{
    double ratio;
    long n = wc_whole_multiple(h, dt, &ratio);
    if (n < 1)
        return wc_fail(err, "%s is sampled every dt = %g s: a communication step of %g s is not "
                       "a whole number of samples (%.6g)", who, dt, h, ratio), 0;
    return n;
}

long wc_delay_samples(double T_d, double dt, wc_error *err)
{
    double ratio;
    long n = wc_whole_multiple(T_d, dt, &ratio);
    if (n < 0)
        return wc_fail(err, "controller parameter 'T_d' = %g s is not a whole number of sample "
                       "periods dt = %g s (T_d/dt = %.6g)", T_d, dt, ratio);
    return n;
}
