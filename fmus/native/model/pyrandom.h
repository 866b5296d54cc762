/* CPython's random.Random, the part NetworkChannel draws from (no Python source of the
 * project: this follows CPython's Modules/_randommodule.c and Lib/random.py): MT19937 seeded
 * from an int as random.Random(seed) does (init_by_array over the 32-bit words of |seed|),
 * random() from two 32-bit draws (53 bits), getrandbits(k) and randint(a, b) by
 * _randbelow_with_getrandbits. The same seed gives the same numbers as Python's. */
#ifndef WC_PYRANDOM_H
#define WC_PYRANDOM_H

#include <stdint.h>

#define WC_MT_N 624

typedef struct {
    uint32_t mt[WC_MT_N];
    int index;                  /* mti: the next word to use; WC_MT_N = regenerate first */
} wc_pyrandom;

/* random.Random(seed) for a seed 0 <= seed < 2^64 */
void wc_pyrandom_seed(wc_pyrandom *r, uint64_t seed);
uint32_t wc_pyrandom_uint32(wc_pyrandom *r);
/* random(): [0, 1) with 53 random bits */
double wc_pyrandom_random(wc_pyrandom *r);
/* getrandbits(k), 0 <= k <= 64 */
uint64_t wc_pyrandom_getrandbits(wc_pyrandom *r, int k);
/* randint(a, b), a <= b, b - a < 2^63 */
int64_t wc_pyrandom_randint(wc_pyrandom *r, int64_t a, int64_t b);

#endif
