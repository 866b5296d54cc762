/* C port of parameters.py (whole_multiple) and controllers/parameters.py (joint_indices,
 * delay_samples). */
#include "parameters.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

int wc_whole_multiple(double value, double unit, double *n, double *ratio)
{
    double r = value / unit;
    *ratio = r;
    /* the nearest whole number, a tie to the even one: the rule's definition (parameters.py
     * rounds with Python's round, which is this); NaN and infinities are no whole number
     * (nearbyint keeps them, and |r - k| is then NaN: the test below fails) */
    double k = nearbyint(r);
    *n = k;
    double a = fabs(k);
    return isfinite(r) && fabs(r - k) <= WC_WHOLE_TOLERANCE * (a > 1.0 ? a : 1.0);
}

/* the joint numbers between brackets: open "[", close "]" or "(", ")" ("[1, 2]", "(0, 2)") */
static void int_list(const int *x, int n, char open, char close, char *buf, size_t size)
{
    size_t k = (size_t)snprintf(buf, size, "%c", open);
    for (int i = 0; i < n && k < size; i++)
        k += (size_t)snprintf(buf + k, size - k, "%s%d", i ? ", " : "", x[i]);
    if (k < size) snprintf(buf + k, size - k, "%c", close);
}

int wc_joint_indices(const int *c2_joints, int count, int n, int *c1, int *n1, int *c2,
                     int *n2, wc_error *err)
{
    char list[512];
    if (count < 1)
        return wc_fail(err, "controller parameter 'c2_joints' (joints driven by C#2 (1 = base); "
                       "the rest belong to C#1) = (): expected at least one value");
    for (int i = 0; i < count; i++)
        if (c2_joints[i] < 1) {
            /* the declaration's own check (low = 1), which joint_indices runs first */
            int_list(c2_joints, count, '(', ')', list, sizeof list);
            return wc_fail(err, "controller parameter 'c2_joints' (joints driven by C#2 "
                           "(1 = base); the rest belong to C#1) = %s: out of range, expected "
                           "c2_joints[i] >= 1", list);
        }
    int bad = count >= n;
    for (int i = 0; i < count && !bad; i++) {
        if (c2_joints[i] > n) bad = 1;
        for (int k = 0; k < i; k++)
            if (c2_joints[k] == c2_joints[i]) bad = 1;
    }
    if (bad) {
        int_list(c2_joints, count, '[', ']', list, sizeof list);
        return wc_fail(err, "controller parameter 'c2_joints' = %s: expected distinct joint "
                       "numbers from 1 to %d, at most %d of them (C#1 keeps at least one joint)",
                       list, n, n - 1);
    }
    *n1 = *n2 = 0;
    for (int j = 0; j < n; j++) {       /* sorted: by joint */
        int mine = 0;
        for (int i = 0; i < count; i++)
            if (c2_joints[i] - 1 == j) mine = 1;
        if (mine)
            c2[(*n2)++] = j;
        else
            c1[(*n1)++] = j;
    }
    return 0;
}

int wc_delay_samples(double T_d, double dt, long long *N, wc_error *err)
{
    double n, ratio;
    if (!wc_whole_multiple(T_d, dt, &n, &ratio))
        return wc_fail(err, "controller parameter 'T_d' = %g s is not a whole number of sample "
                       "periods dt = %g s (T_d/dt = %.6g)", T_d, dt, ratio);
    *N = (long long)n;
    return 0;
}
