/* C port of plant/robot.py's interface (see robot.h): the planar arm or a spatial robot. */
#include "robot.h"

#include <stdio.h>
#include <string.h>

#include "tip_wrench.h"

int wc_robot_model_planar(wc_robot_model *r, int n, const double *l, const double *m,
                          double g0, wc_error *err)
{
    memset(r, 0, sizeof *r);
    if (wc_arm_init(&r->arm, n, l, m, g0, err)) return -1;
    r->kind = WC_ROBOT_PLANAR;
    r->n = n;
    r->m = 3;
    r->p = 3;
    return 0;
}

int wc_robot_model_spatial(wc_robot_model *r, const char *path, const char *tip, double g0,
                           const double *armature, int n_armature, wc_error *err)
{
    memset(r, 0, sizeof *r);
    r->spatial = wc_spatial_load(path, tip, g0, armature, n_armature, WC_MAX_LINKS, err);
    if (!r->spatial) return -1;
    r->kind = WC_ROBOT_SPATIAL;
    r->n = wc_spatial_n(r->spatial);
    r->m = 6;
    r->p = 12;
    return 0;
}

void wc_robot_model_free(wc_robot_model *r)
{
    if (r->spatial) wc_spatial_free(r->spatial);
    r->spatial = NULL;
}

const char *wc_robot_joint_name(const wc_robot_model *r, int j, char *buf, int size)
{
    if (r->kind == WC_ROBOT_SPATIAL) return wc_spatial_joint_name(r->spatial, j);
    snprintf(buf, (size_t)size, "joint %d", j + 1);
    return buf;
}

const char *wc_robot_problem(const wc_robot_model *r)
{
    return r->kind == WC_ROBOT_SPATIAL ? wc_spatial_problem(r->spatial) : NULL;
}

void wc_robot_clear(const wc_robot_model *r)
{
    if (r->kind == WC_ROBOT_SPATIAL) wc_spatial_clear(r->spatial);
}

int wc_robot_check(const wc_robot_model *r, const char *kind, wc_error *err)
{
    const char *problem = wc_robot_problem(r);
    return problem ? wc_fail(err, "%s: %s", kind, problem) : 0;
}

void wc_robot_forward_kinematics(const wc_robot_model *r, const double *q, double *pose)
{
    if (r->kind == WC_ROBOT_SPATIAL)
        wc_spatial_forward_kinematics(r->spatial, q, pose);
    else
        wc_arm_forward_kinematics(&r->arm, q, pose);
}

void wc_robot_kinematics(const wc_robot_model *r, const double *q, double *pose, double *J)
{
    if (r->kind == WC_ROBOT_SPATIAL)
        wc_spatial_kinematics(r->spatial, q, pose, J);
    else
        wc_arm_kinematics(&r->arm, q, pose, J, J + r->n, J + 2 * r->n);
}

void wc_robot_pose_and_twist(const wc_robot_model *r, const double *q, const double *qd,
                             double *pose, double *twist)
{
    if (r->kind == WC_ROBOT_SPATIAL)
        wc_spatial_pose_and_twist(r->spatial, q, qd, pose, twist);
    else
        wc_pose_and_twist(&r->arm, q, qd, pose, twist);
}

void wc_robot_gravity(const wc_robot_model *r, const double *q, double *g)
{
    if (r->kind == WC_ROBOT_SPATIAL)
        wc_spatial_gravity(r->spatial, q, g);
    else
        wc_arm_gravity(&r->arm, q, g);
}

void wc_robot_gravity_and_pose(const wc_robot_model *r, const double *q, double *g,
                               double *pose)
{
    if (r->kind == WC_ROBOT_SPATIAL)
        wc_spatial_gravity_and_pose(r->spatial, q, g, pose);
    else
        wc_arm_gravity_and_pose(&r->arm, q, g, pose);
}

void wc_robot_gravity_jacobian(const wc_robot_model *r, const double *q, const int *joints,
                               int nj, double *H)
{
    if (r->kind == WC_ROBOT_SPATIAL) {
        wc_spatial_gravity_jacobian(r->spatial, q, joints, nj, H);
        return;
    }
    /* PlanarArm.gravity_jacobian: the rows and columns `joints` of gravity_hessian */
    int n = r->n;
    double full[WC_MAX_LINKS * WC_MAX_LINKS];
    wc_arm_gravity_hessian(&r->arm, q, full);
    for (int a = 0; a < nj; a++)
        for (int c = 0; c < nj; c++) H[a * nj + c] = full[joints[a] * n + joints[c]];
}

void wc_robot_forward_dynamics(const wc_robot_model *r, const double *q, const double *qd,
                               const double *tau, double *qdd)
{
    if (r->kind == WC_ROBOT_SPATIAL)
        wc_spatial_forward_dynamics(r->spatial, q, qd, tau, qdd);
    else
        wc_arm_forward_dynamics(&r->arm, q, qd, tau, qdd);
}

typedef struct {
    const wc_robot_model *r;
    const double *tau;
} held_torque;

static void accel_held(void *ctx, const double *q, const double *qd, double *qdd)
{
    const held_torque *h = ctx;
    wc_robot_forward_dynamics(h->r, q, qd, h->tau, qdd);
}

void wc_robot_rk4_step(const wc_robot_model *r, const double *q, const double *qd,
                       const double *tau, double dt, double *qn, double *vn)
{
    if (r->kind == WC_ROBOT_PLANAR) {
        wc_arm_rk4_step(&r->arm, q, qd, tau, dt, qn, vn);
        return;
    }
    held_torque h = {r, tau};
    wc_rk4(accel_held, &h, r->n, q, qd, dt, qn, vn);
}

typedef struct {
    const wc_robot_model *r;
    const double *tau, *held;
    const wc_environment *env;
} stage;

/* _wrench_at, then forward_dynamics(qs, vs, joint_torques(J, tau, F)) */
static void accel_wrench(void *ctx, const double *qs, const double *vs, double *qdd)
{
    const stage *st = ctx;
    const wc_robot_model *r = st->r;
    int n = r->n, m = r->m;
    double pose[WC_MAX_POSE], J[WC_MAX_TASK * WC_MAX_LINKS], F[WC_MAX_TASK];
    double torques[WC_MAX_LINKS];
    wc_robot_kinematics(r, qs, pose, J);
    const double *total = st->held;
    if (st->env) {
        double twist[WC_MAX_TASK], w[WC_MAX_TASK];
        wc_tip_twist(m, n, J, vs, twist);
        wc_environment_wrench(st->env, pose, twist, w);
        for (int i = 0; i < m; i++) F[i] = st->held[i] + w[i];
        total = F;
    }
    wc_joint_torques(m, n, J, st->tau, total, torques);
    wc_robot_forward_dynamics(r, qs, vs, torques, qdd);
}

void wc_rk4_step_with_wrench(const wc_robot_model *r, const double *q, const double *qd,
                             const double *tau, const double *held, const wc_environment *env,
                             double dt, double *qn, double *vn)
{
    stage st = {r, tau, held, env};
    wc_rk4(accel_wrench, &st, r->n, q, qd, dt, qn, vn);
}
