/* SplitMix64 and its draws (see rng.h for the definition). */
#include "rng.h"

void wc_rng_seed(wc_rng *r, uint64_t seed) { r->state = seed; }

uint64_t wc_rng_next(wc_rng *r)
{
    uint64_t z = (r->state += UINT64_C(0x9E3779B97F4A7C15));
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

double wc_rng_random(wc_rng *r)
{
    return (double)(wc_rng_next(r) >> 11) * 0x1.0p-53;
}

/* the exact product a b = *hi 2^64 + *lo, from 32-bit halves (no 128-bit type needed) */
static void multiply(uint64_t a, uint64_t b, uint64_t *hi, uint64_t *lo)
{
    const uint64_t half = UINT64_C(0xFFFFFFFF);
    uint64_t a0 = a & half, a1 = a >> 32, b0 = b & half, b1 = b >> 32;
    uint64_t p00 = a0 * b0, p01 = a0 * b1, p10 = a1 * b0, p11 = a1 * b1;
    uint64_t mid = (p00 >> 32) + (p01 & half) + (p10 & half);
    *lo = (mid << 32) | (p00 & half);
    *hi = p11 + (p01 >> 32) + (p10 >> 32) + (mid >> 32);
}

int64_t wc_rng_randint(wc_rng *r, int64_t lo, int64_t hi)
{
    uint64_t n = (uint64_t)hi - (uint64_t)lo + 1, m_hi, m_lo;
    multiply(wc_rng_next(r), n, &m_hi, &m_lo);
    if (m_lo < n) {
        uint64_t t = (0 - n) % n;           /* (2^64 - n) mod n */
        while (m_lo < t) multiply(wc_rng_next(r), n, &m_hi, &m_lo);
    }
    return (int64_t)((uint64_t)lo + m_hi);    /* lo + floor(m / 2^64), in [lo, hi] */
}
