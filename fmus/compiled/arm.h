/* C port of plant/arm.py (PlanarArm, rk4): the planar serial arm in a vertical plane.
 *
 * Same formulas, same order of operations as the Python (built with -ffp-contract=off and no
 * fast-math), so every result equals the Python's bit for bit. Vectors are plain arrays of n
 * doubles (task-space ones of 3: x, y, phi); matrices are n x n, row-major. Outputs may not
 * alias inputs unless said otherwise.
 */
#ifndef WC_ARM_H
#define WC_ARM_H

#include "wc_block.h"

/* the most links a model may have (the fixed-size arrays below) */
#define WC_MAX_LINKS 32

typedef struct {
    int n;
    double l[WC_MAX_LINKS], m[WC_MAX_LINKS], g0;
    double lc[WC_MAX_LINKS], inertia[WC_MAX_LINKS];
    double C[WC_MAX_LINKS][WC_MAX_LINKS];   /* C_jk (not exactly symmetric in floating point) */
    double P[WC_MAX_LINKS], gP[WC_MAX_LINKS];
} wc_arm;

/* PlanarArm(l, m, g0) with n links; 0, or -1 with a message (n out of 1..WC_MAX_LINKS). The
 * ranges of l, m, g0 are the shell's business (the declarations). */
int wc_arm_init(wc_arm *arm, int n, const double *l, const double *m, double g0, wc_error *err);

/* cos and sin of the absolute angles a_i = q_1 + ... + q_i (PlanarArm._trig) */
void wc_arm_trig(const wc_arm *arm, const double *q, double *c, double *s);

/* ---- kinematics ----------------------------------------------------------------------- */
void wc_arm_forward_kinematics(const wc_arm *arm, const double *q, double pose[3]);
/* n + 1 points (x, y), base first: xy[2 i], xy[2 i + 1] */
void wc_arm_joint_positions(const wc_arm *arm, const double *q, double *xy);
/* (f(q), J(q)): the three rows of the Jacobian in Jx, Jy, Jp (n each) */
void wc_arm_kinematics(const wc_arm *arm, const double *q, double pose[3], double *Jx,
                       double *Jy, double *Jp);

/* ---- dynamics ------------------------------------------------------------------------- */
void wc_arm_mass_matrix(const wc_arm *arm, const double *q, double *M);
void wc_arm_coriolis(const wc_arm *arm, const double *q, const double *qd, double *h);
void wc_arm_gravity(const wc_arm *arm, const double *q, double *g);
/* (g(q), f(q)) together: the unrolled 3-link form when n = 3, as the Python binds it */
void wc_arm_gravity_and_pose(const wc_arm *arm, const double *q, double *g, double pose[3]);
void wc_arm_gravity_and_pose_3(const wc_arm *arm, const double *q, double *g, double pose[3]);
void wc_arm_gravity_and_pose_n(const wc_arm *arm, const double *q, double *g, double pose[3]);
void wc_arm_gravity_hessian(const wc_arm *arm, const double *q, double *H);
/* joints: 0-based indices, nj of them */
double wc_arm_gravity_hessian_bound(const wc_arm *arm, const int *joints, int nj);
double wc_arm_kinetic_energy(const wc_arm *arm, const double *q, const double *qd);
double wc_arm_potential_energy(const wc_arm *arm, const double *q);
double wc_arm_energy(const wc_arm *arm, const double *q, const double *qd);

/* joint accelerations from M qdd + h + g = tau: the unrolled 3-link form when n = 3 */
void wc_arm_forward_dynamics(const wc_arm *arm, const double *q, const double *qd,
                             const double *tau, double *qdd);
void wc_arm_forward_dynamics_3(const wc_arm *arm, const double *q, const double *qd,
                               const double *tau, double *qdd);
void wc_arm_forward_dynamics_n(const wc_arm *arm, const double *q, const double *qd,
                               const double *tau, double *qdd);

/* ---- integration ---------------------------------------------------------------------- */
/* qdd = accel(ctx, q, qd) */
typedef void (*wc_accel_fn)(void *ctx, const double *q, const double *qd, double *qdd);

/* arm.rk4: one classic RK4 step of length dt; qn, vn may be q, qd (in place) */
void wc_rk4(wc_accel_fn accel, void *ctx, int n, const double *q, const double *qd, double dt,
            double *qn, double *vn);

/* PlanarArm.rk4_step: RK4 with tau held (both of the Python's paths: its unrolled 3-link step
 * has the same stages in the same order as rk4, so one C function serves both); in place
 * allowed */
void wc_arm_rk4_step(const wc_arm *arm, const double *q, const double *qd, const double *tau,
                     double dt, double *qn, double *vn);

#endif
