/* C port of plant/tip_wrench.py: the arm under an external wrench at its tip (SPEC section 8),
 * M(q) qddot + h + g = tau + J(q)^T F_ext, F_ext = (F_x, F_y, M_z) in the world frame. */
#ifndef WC_TIP_WRENCH_H
#define WC_TIP_WRENCH_H

#include "arm.h"
#include "environment.h"

/* tip_twist: rdot = J(q) qd for the Jacobian rows Jx, Jy, Jp */
void wc_tip_twist(int n, const double *Jx, const double *Jy, const double *Jp, const double *qd,
                  double *twist);
/* pose_and_twist: (f(q), J(q) qd) in one pass */
void wc_pose_and_twist(const wc_arm *arm, const double *q, const double *qd, double *pose,
                       double *twist);
/* joint_torques: tau + J^T F */
void wc_joint_torques(int n, const double *Jx, const double *Jy, const double *Jp,
                      const double *tau, const double *F, double *out);
/* rk4_step_with_wrench: one RK4 step with tau and the wrench `held` held, the environment
 * `env` (NULL: none) evaluated at every stage; in place allowed */
void wc_rk4_step_with_wrench(const wc_arm *arm, const double *q, const double *qd,
                             const double *tau, const double *held, const wc_environment *env,
                             double dt, double *qn, double *vn);

#endif
