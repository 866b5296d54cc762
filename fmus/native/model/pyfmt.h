/* Python's formatting of floats, for error messages that must read as the Python's (repr of a
 * float, of a list of floats). No Python source: this is what CPython's float.__repr__ prints. */
#ifndef WC_PYFMT_H
#define WC_PYFMT_H

#include <stddef.h>

/* repr(x): the shortest digits that read back as x; fixed notation for 1e-4 <= |x| < 1e16
 * ("0.1", "100.0"), else exponent ("1e-05", "1.5e+16"); "nan", "inf", "-inf" */
void wc_py_repr(double x, char *buf, size_t size);

/* repr(list(x)): "[0.1, 2.0]" (truncated to size) */
void wc_py_list(const double *x, int n, char *buf, size_t size);

/* repr(list(x)) of ints: "[1, 2]" */
void wc_py_int_list(const int *x, int n, char *buf, size_t size);

/* repr(s) of a str given as UTF-8: single quotes unless s holds ' and no ", backslash escapes
 * for the quote, \\, \n, \r, \t and other control characters (non-ASCII kept as is) */
void wc_py_str_repr(const char *s, char *buf, size_t size);

#endif
