/* C port of plant/tip_wrench.py: the robot under an external wrench at its tip (SPEC sections
 * 8, 11), M(q) qddot + h + g = tau + J(q)^T F_ext, F_ext = (F_x, F_y, M_z) in the world frame
 * (a spatial robot: force and moment, 6 values). */
#ifndef WC_TIP_WRENCH_H
#define WC_TIP_WRENCH_H

#include "arm.h"
#include "environment.h"

/* tip_twist: rdot = J(q) qd for the m Jacobian rows J (row-major, n each) */
void wc_tip_twist(int m, int n, const double *J, const double *qd, double *twist);
/* pose_and_twist of the planar arm: (f(q), J(q) qd) in one pass (a spatial robot answers
 * itself: robot.h wc_robot_pose_and_twist) */
void wc_pose_and_twist(const wc_arm *arm, const double *q, const double *qd, double *pose,
                       double *twist);
/* joint_torques: tau + J^T F (J: m rows of n) */
void wc_joint_torques(int m, int n, const double *J, const double *tau, const double *F,
                      double *out);

#endif
