/* The network channel's random generator, SplitMix64, fixed by its definition (the same
 * definition as controllers/rng.py, which gives the same numbers; no language's own generator is
 * imitated). All arithmetic on uint64_t, i.e. modulo 2^64:
 *
 *   state    seeding: state = seed
 *   next():  state += 0x9E3779B97F4A7C15; z = state;
 *            z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9;
 *            z = (z ^ (z >> 27)) * 0x94D049BB133111EB;
 *            return z ^ (z >> 31)
 *
 *   random():       (next() >> 11) * 2^-53, a double in [0, 1) (exact)
 *   randint(lo, hi): Lemire's unbiased method, n = hi - lo + 1 (lo <= hi, hi - lo < 2^63):
 *            m = next() * n (128 bits); if (m mod 2^64) < n: t = (2^64 - n) mod n, and while
 *            (m mod 2^64) < t: m = next() * n; return lo + (m >> 64)
 *
 * SplitMix64 is Steele, Lea and Flood's (OOPSLA 2014), as in Vigna's splitmix64.c; Lemire's
 * method is from "Fast random integer generation in an interval" (ACM TOMACS, 2019). */
#ifndef WC_RNG_H
#define WC_RNG_H

#include <stdint.h>

typedef struct {
    uint64_t state;
} wc_rng;

void wc_rng_seed(wc_rng *r, uint64_t seed);
uint64_t wc_rng_next(wc_rng *r);
/* [0, 1) from the top 53 bits of one output */
double wc_rng_random(wc_rng *r);
/* an integer in [lo, hi], lo <= hi and hi - lo < 2^63 */
int64_t wc_rng_randint(wc_rng *r, int64_t lo, int64_t hi);

#endif
