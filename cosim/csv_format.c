/* Rows of float64 as CSV text, each value as C's and Python's "%.17g" write it (17 significant
 * digits, correctly rounded), byte for byte; NaN of either sign as "nan" (as Python writes it).
 *
 * A value is scaled to its 17 digits in x87 extended precision (64-bit significand: at most two
 * roundings, an error below 0.01 in the last place); when the scaled value is within 0.02 of a
 * rounding boundary, or its exponent is out of the fast path's range, snprintf writes it (glibc
 * rounds exactly). Without a 64-bit long double every value goes to snprintf.
 */
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

static long double pow10l_table[28];
static int table_ready = 0;
static const char digit_pairs[] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

static void init_table(void) {
    long double p = 1.0L;
    for (int i = 0; i < 28; i++) { pow10l_table[i] = p; p *= 10.0L; }
    table_ready = 1;
}

/* |x| * 10^s in extended precision; 0 when s is out of the fast path's range. */
static long double scaled(long double a, int s) {
    if (s >= 0) {
        if (s <= 27) return a * pow10l_table[s];
        if (s <= 54) return (a * pow10l_table[27]) * pow10l_table[s - 27];
    } else {
        if (s >= -27) return a / pow10l_table[-s];
        if (s >= -54) return (a / pow10l_table[27]) / pow10l_table[-s - 27];
    }
    return 0.0L;
}

static int slow(double x, char *out) {
    char buf[40];
    int n = snprintf(buf, sizeof buf, "%.17g", x);
    memcpy(out, buf, (size_t)n);
    return n;
}

/* Write x as "%.17g" into out (at most 24 bytes); return the length. */
static int format_g17(double x, char *out) {
    if (isnan(x)) { memcpy(out, "nan", 3); return 3; }
    if (isinf(x)) {
        if (x < 0) { memcpy(out, "-inf", 4); return 4; }
        memcpy(out, "inf", 3); return 3;
    }
    int neg = signbit(x) != 0;
    if (x == 0.0) {
        if (neg) { memcpy(out, "-0", 2); return 2; }
        out[0] = '0'; return 1;
    }
#if LDBL_MANT_DIG >= 64
    long double a = fabsl((long double)x);
    uint64_t bits;
    memcpy(&bits, &x, sizeof bits);
    int be = (int)((bits >> 52) & 0x7ff);    /* |x| in [2^(be-1023), 2^(be-1022)) when normal */
    if (be == 0) return slow(x, out);        /* subnormal */
    int e = be - 1023;                       /* floor(log10|x|) is k or k + 1: */
    int k = (e * 78913) >> 18;
    long double y = scaled(a, 16 - k);
    if (y == 0.0L) return slow(x, out);
    if (y >= 1e17L - 1.0L) {                  /* k was one short */
        k += 1;
        y = scaled(a, 16 - k);
        if (y == 0.0L) return slow(x, out);
    }
    if (y < 1e16L + 1.0L || y >= 1e17L - 1.0L) return slow(x, out);
    long long nearest = llrintl(y);           /* rounded to nearest in the default mode */
    long double off = y - (long double)nearest;   /* exact, in [-0.5, 0.5] */
    if (off > 0.48L || off < -0.48L) return slow(x, out);
    uint64_t n = (uint64_t)nearest;
    if (n >= 100000000000000000ULL) return slow(x, out);
    char d[18];
    for (int i = 16; i > 0; i -= 2) {
        unsigned r = (unsigned)(n % 100u);
        n /= 100u;
        d[i] = digit_pairs[2 * r + 1];
        d[i - 1] = digit_pairs[2 * r];
    }
    d[0] = (char)('0' + n);
    int last = 16;                            /* the last significant digit kept */
    while (last > 0 && d[last] == '0') last--;
    char *p = out;
    if (neg) *p++ = '-';
    if (k >= -4 && k < 17) {
        if (k >= 0) {
            memcpy(p, d, (size_t)k + 1);
            p += k + 1;
            if (last > k) {
                *p++ = '.';
                memcpy(p, d + k + 1, (size_t)(last - k));
                p += last - k;
            }
        } else {
            *p++ = '0'; *p++ = '.';
            for (int i = 0; i < -k - 1; i++) *p++ = '0';
            memcpy(p, d, (size_t)last + 1);
            p += last + 1;
        }
    } else {
        *p++ = d[0];
        if (last > 0) {
            *p++ = '.';
            memcpy(p, d + 1, (size_t)last);
            p += last;
        }
        *p++ = 'e';
        *p++ = k < 0 ? '-' : '+';
        int ek = k < 0 ? -k : k;
        if (ek >= 100) { *p++ = (char)('0' + ek / 100); ek %= 100; }
        *p++ = digit_pairs[2 * ek];
        *p++ = digit_pairs[2 * ek + 1];
    }
    return (int)(p - out);
#else
    (void)neg;
    return slow(x, out);
#endif
}

/* Rows r0 .. r1-1 of a float64 table (element [r][c] at data[r * row_stride + c * col_stride])
 * as CSV lines into out (cap bytes: at least 25 a value); return the bytes written, or -1 when
 * out is too small. */
long wc_format_rows(const double *data, long row_stride, long col_stride, long r0, long r1,
                    long cols, char *out, long cap) {
    if (!table_ready) init_table();
    if (cap < (r1 - r0) * cols * 25) return -1;
    char *p = out;
    for (long r = r0; r < r1; r++) {
        const double *row = data + r * row_stride;
        for (long c = 0; c < cols; c++) {
            p += format_g17(row[c * col_stride], p);
            *p++ = c + 1 < cols ? ',' : '\n';
        }
    }
    return (long)(p - out);
}

/* One value, for the tests. */
int wc_format_value(double x, char *out) {
    if (!table_ready) init_table();
    return format_g17(x, out);
}
