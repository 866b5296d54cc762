/* Python's formatting of floats (see pyfmt.h): repr as CPython's float_repr_style "short". */
#include "pyfmt.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void wc_py_repr(double x, char *buf, size_t size)
{
    if (isnan(x)) {
        snprintf(buf, size, "nan");
        return;
    }
    if (isinf(x)) {
        snprintf(buf, size, x > 0 ? "inf" : "-inf");
        return;
    }
    if (x == 0.0) {
        snprintf(buf, size, signbit(x) ? "-0.0" : "0.0");
        return;
    }
    /* shortest round-trip digits: the correctly rounded p digits, smallest p that reads back */
    char e[40];
    int p;
    for (p = 1; p <= 17; p++) {
        snprintf(e, sizeof e, "%.*e", p - 1, x);
        if (strtod(e, NULL) == x) break;
    }
    /* e = [-]d[.ddd]e(+|-)XX: split into sign, digits and the decimal exponent */
    const char *s = e;
    int neg = *s == '-';
    if (neg) s++;
    char digits[24];
    int nd = 0;
    for (; *s && *s != 'e'; s++)
        if (*s != '.') digits[nd++] = *s;
    while (nd > 1 && digits[nd - 1] == '0') nd--;
    digits[nd] = '\0';
    int exp10 = atoi(s + 1);
    int decpt = exp10 + 1;      /* digits = 0.d1d2... x 10^decpt */
    char out[64];
    int k = 0;
    if (neg) out[k++] = '-';
    if (decpt > -4 && decpt <= 16) {
        if (decpt <= 0) {
            out[k++] = '0';
            out[k++] = '.';
            for (int i = 0; i < -decpt; i++) out[k++] = '0';
            for (int i = 0; i < nd; i++) out[k++] = digits[i];
        } else if (decpt >= nd) {
            for (int i = 0; i < nd; i++) out[k++] = digits[i];
            for (int i = nd; i < decpt; i++) out[k++] = '0';
            out[k++] = '.';
            out[k++] = '0';
        } else {
            for (int i = 0; i < nd; i++) {
                if (i == decpt) out[k++] = '.';
                out[k++] = digits[i];
            }
        }
        out[k] = '\0';
    } else {
        out[k++] = digits[0];
        if (nd > 1) {
            out[k++] = '.';
            for (int i = 1; i < nd; i++) out[k++] = digits[i];
        }
        snprintf(out + k, sizeof out - (size_t)k, "e%c%02d", exp10 < 0 ? '-' : '+', abs(exp10));
    }
    snprintf(buf, size, "%s", out);
}

void wc_py_list(const double *x, int n, char *buf, size_t size)
{
    size_t k = 0;
    k += (size_t)snprintf(buf, size, "[");
    for (int i = 0; i < n && k < size; i++) {
        char r[40];
        wc_py_repr(x[i], r, sizeof r);
        k += (size_t)snprintf(buf + k, size - k, "%s%s", i ? ", " : "", r);
    }
    if (k < size) snprintf(buf + k, size - k, "]");
}

void wc_py_int_list(const int *x, int n, char *buf, size_t size)
{
    size_t k = 0;
    k += (size_t)snprintf(buf, size, "[");
    for (int i = 0; i < n && k < size; i++)
        k += (size_t)snprintf(buf + k, size - k, "%s%d", i ? ", " : "", x[i]);
    if (k < size) snprintf(buf + k, size - k, "]");
}

void wc_py_str_repr(const char *s, char *buf, size_t size)
{
    char quote = strchr(s, '\'') && !strchr(s, '"') ? '"' : '\'';
    size_t k = 0;
#define PUT(...) \
    k += (size_t)snprintf(k < size ? buf + k : NULL, k < size ? size - k : 0, __VA_ARGS__)
    PUT("%c", quote);
    for (const unsigned char *c = (const unsigned char *)s; *c && k < size; c++) {
        if (*c == quote || *c == '\\')
            PUT("\\%c", *c);
        else if (*c == '\n')
            PUT("\\n");
        else if (*c == '\r')
            PUT("\\r");
        else if (*c == '\t')
            PUT("\\t");
        else if (*c < 0x20 || *c == 0x7f)
            PUT("\\x%02x", *c);
        else
            PUT("%c", *c);
    }
    PUT("%c", quote);
#undef PUT
}
