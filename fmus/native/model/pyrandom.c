/* CPython's random.Random (see pyrandom.h): Modules/_randommodule.c (MT19937 by Matsumoto and
 * Nishimura, init_by_array, random_random, getrandbits) and Lib/random.py (randrange's
 * _randbelow_with_getrandbits). */
#include "pyrandom.h"

#define MATRIX_A 0x9908b0dfU
#define UPPER_MASK 0x80000000U
#define LOWER_MASK 0x7fffffffU

static void init_genrand(wc_pyrandom *r, uint32_t s)
{
    uint32_t *mt = r->mt;
    mt[0] = s;
    for (int i = 1; i < WC_MT_N; i++)
        mt[i] = 1812433253U * (mt[i - 1] ^ (mt[i - 1] >> 30)) + (uint32_t)i;
    r->index = WC_MT_N;
}

static void init_by_array(wc_pyrandom *r, const uint32_t *key, int length)
{
    uint32_t *mt = r->mt;
    init_genrand(r, 19650218U);
    int i = 1, j = 0;
    for (int k = WC_MT_N > length ? WC_MT_N : length; k; k--) {
        mt[i] = (mt[i] ^ ((mt[i - 1] ^ (mt[i - 1] >> 30)) * 1664525U)) + key[j] + (uint32_t)j;
        i++;
        j++;
        if (i >= WC_MT_N) {
            mt[0] = mt[WC_MT_N - 1];
            i = 1;
        }
        if (j >= length) j = 0;
    }
    for (int k = WC_MT_N - 1; k; k--) {
        mt[i] = (mt[i] ^ ((mt[i - 1] ^ (mt[i - 1] >> 30)) * 1566083941U)) - (uint32_t)i;
        i++;
        if (i >= WC_MT_N) {
            mt[0] = mt[WC_MT_N - 1];
            i = 1;
        }
    }
    mt[0] = 0x80000000U;   /* MSB is 1, assuring a non-zero initial array */
}

void wc_pyrandom_seed(wc_pyrandom *r, uint64_t seed)
{
    /* random_seed: the 32-bit words of |seed|, least significant first, at least one */
    uint32_t key[2] = {(uint32_t)seed, (uint32_t)(seed >> 32)};
    init_by_array(r, key, key[1] ? 2 : 1);
}

uint32_t wc_pyrandom_uint32(wc_pyrandom *r)
{
    static const uint32_t mag01[2] = {0x0U, MATRIX_A};
    uint32_t *mt = r->mt, y;
    if (r->index >= WC_MT_N) {      /* generate N words at one time */
        int kk;
        for (kk = 0; kk < WC_MT_N - 397; kk++) {
            y = (mt[kk] & UPPER_MASK) | (mt[kk + 1] & LOWER_MASK);
            mt[kk] = mt[kk + 397] ^ (y >> 1) ^ mag01[y & 0x1U];
        }
        for (; kk < WC_MT_N - 1; kk++) {
            y = (mt[kk] & UPPER_MASK) | (mt[kk + 1] & LOWER_MASK);
            mt[kk] = mt[kk + (397 - WC_MT_N)] ^ (y >> 1) ^ mag01[y & 0x1U];
        }
        y = (mt[WC_MT_N - 1] & UPPER_MASK) | (mt[0] & LOWER_MASK);
        mt[WC_MT_N - 1] = mt[396] ^ (y >> 1) ^ mag01[y & 0x1U];
        r->index = 0;
    }
    y = mt[r->index++];
    y ^= (y >> 11);
    y ^= (y << 7) & 0x9d2c5680U;
    y ^= (y << 15) & 0xefc60000U;
    y ^= (y >> 18);
    return y;
}

double wc_pyrandom_random(wc_pyrandom *r)
{
    uint32_t a = wc_pyrandom_uint32(r) >> 5, b = wc_pyrandom_uint32(r) >> 6;
    return (a * 67108864.0 + b) * (1.0 / 9007199254740992.0);
}

uint64_t wc_pyrandom_getrandbits(wc_pyrandom *r, int k)
{
    if (k <= 0) return 0;
    if (k <= 32) return wc_pyrandom_uint32(r) >> (32 - k);
    /* 32-bit words from the least significant up; the last one keeps its top bits */
    uint64_t low = wc_pyrandom_uint32(r), high = wc_pyrandom_uint32(r);
    if (k < 64) high >>= (64 - k);
    return low | (high << 32);
}

int64_t wc_pyrandom_randint(wc_pyrandom *r, int64_t a, int64_t b)
{
    uint64_t n = (uint64_t)(b - a) + 1;     /* randrange(a, b + 1): width */
    int k = 0;
    for (uint64_t m = n; m; m >>= 1) k++;   /* n.bit_length() */
    uint64_t x = wc_pyrandom_getrandbits(r, k);
    while (x >= n) x = wc_pyrandom_getrandbits(r, k);
    return a + (int64_t)x;
}
