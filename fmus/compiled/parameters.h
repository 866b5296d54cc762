/* C port of the checks of parameters.py (whole_multiple) and controllers/parameters.py
 * (joint_indices, delay_samples): the rules a block's construction applies to its parameters.
 * A refusal names the parameter, its value and what was expected, in C's own formats (the
 * numbers the Python prints with :g as %g). Ranges of single values are the shell's (the
 * declarations). */
#ifndef WC_PARAMETERS_H
#define WC_PARAMETERS_H

#include "wc_block.h"

/* parameters.WHOLE_TOLERANCE */
#define WC_WHOLE_TOLERANCE 1e-9

/* whole_multiple(value, unit): 1 with *n the whole number of unit in value, 0 when value/unit
 * is farther than WHOLE_TOLERANCE max(1, |n|) from the nearest whole number n, or is NaN or
 * infinite (no whole number at all); *ratio = value/unit either way. The nearest whole number
 * is the rule's: value/unit rounded half to even (a tie is two whole numbers equally near; the
 * even one is chosen, as parameters.py's round does). */
int wc_whole_multiple(double value, double unit, double *n, double *ratio);

/* joint_indices(c2_joints, n): 0-based, sorted index sets of C#1's and C#2's joints from the
 * 1-based joint numbers c2_joints[0..count-1]; 0, or -1 with a message naming c2_joints */
int wc_joint_indices(const int *c2_joints, int count, int n, int *c1, int *n1, int *c2,
                     int *n2, wc_error *err);

/* delay_samples(T_d, dt): N = T_d/dt; 0, or -1 with a message naming T_d */
int wc_delay_samples(double T_d, double dt, long long *N, wc_error *err);

#endif
