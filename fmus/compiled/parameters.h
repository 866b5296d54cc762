/* C port of the checks of parameters.py (whole_multiple) and controllers/parameters.py
 * (joint_indices, delay_samples): the rules a block's construction applies to its parameters,
 * with the Python's messages. Ranges of single values are the shell's (the declarations). */
#ifndef WC_PARAMETERS_H
#define WC_PARAMETERS_H

#include "wc_block.h"

/* parameters.WHOLE_TOLERANCE */
#define WC_WHOLE_TOLERANCE 1e-9

/* whole_multiple(value, unit): 1 with *n the whole number of unit in value (round half to
 * even, as Python's round), 0 when value/unit is farther than WHOLE_TOLERANCE max(1, |n|) from
 * it; *ratio = value/unit either way. -1 when value/unit is NaN or infinite (Python's round
 * raises: the message is in err) */
int wc_whole_multiple(double value, double unit, double *n, double *ratio, wc_error *err);

/* joint_indices(c2_joints, n): 0-based, sorted index sets of C#1's and C#2's joints from the
 * 1-based joint numbers c2_joints[0..count-1]; 0, or -1 with the Python's message */
int wc_joint_indices(const int *c2_joints, int count, int n, int *c1, int *n1, int *c2,
                     int *n2, wc_error *err);

/* delay_samples(T_d, dt): N = T_d/dt; 0, or -1 with the Python's message */
int wc_delay_samples(double T_d, double dt, long long *N, wc_error *err);

#endif
