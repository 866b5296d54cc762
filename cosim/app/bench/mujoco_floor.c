/* The rigid-body floor of a spatial robot's co-simulation step: the MuJoCo calls its steps
 * need, and nothing else, timed in C (cosim/app/bench/bench_spatial.py loads it through
 * ctypes).
 *
 * Per step, on the model of an MJB file (SpatialRobot.save_model: the edited, compiled model)
 * with gravity (0, 0, -g0):
 *   - the plant's RK4 step: four forward dynamics, each MuJoCo's own (qpos, qvel, qfrc_applied
 *     set; mj_fwdPosition, mj_fwdVelocity, mj_fwdAcceleration; qacc_smooth read), the stages'
 *     states and the step's arithmetic those of wc_rk4 (the torque held: g(q0));
 *   - C#1's q2bar: the gravity at the new state on a second mjData whose qvel is zero
 *     (mj_kinematics, mj_comPos, mj_rne);
 *   - C#1's Jacobian and pose at the new state (mj_kinematics, mj_comPos, mj_jacSite, or
 *     mj_jacBody for a body tip).
 * The plant's output twist (mj_objectVelocity) and everything of C#2 are not counted.
 * MuJoCo's profiling timer (mjcb_time, which the Python bindings set) is off during the loop,
 * as in a C program of its own, and put back after.
 *
 * Build: gcc -O2 -shared -fPIC -I<mujoco>/include mujoco_floor.c -L<dir> -l:libmujoco.so.<v>
 */
#include <mujoco/mujoco.h>

#include <stdlib.h>
#include <string.h>
#include <time.h>

static double seconds_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

#define COPY(dst, src, n) memcpy((dst), (src), sizeof(double) * (size_t)(n))

static void forward_dynamics(const mjModel *m, mjData *d, const double *q, const double *qd,
                             const double *tau, double *qdd)
{
    int n = m->nv;
    COPY(d->qpos, q, n);
    COPY(d->qvel, qd, n);
    COPY(d->qfrc_applied, tau, n);
    mj_fwdPosition(m, d);
    mj_fwdVelocity(m, d);
    mj_fwdAcceleration(m, d);
    COPY(qdd, d->qacc_smooth, n);
}

/* the seconds of `steps` steps (negative: the model could not be loaded, or the tip not
 * found); `last` (n doubles, may be NULL) receives the final joint positions */
double wc_mujoco_floor(const char *path, const char *tip, double g0, const double *armature,
                       int n_armature, const double *q0, long steps, double dt, double *last)
{
    mjModel *m = mj_loadModel(path, NULL);
    if (!m) return -1.0;
    int n = (int)m->nv;
    int site = mj_name2id(m, mjOBJ_SITE, tip), body = mj_name2id(m, mjOBJ_BODY, tip);
    if (site < 0 && body <= 0) {
        mj_deleteModel(m);
        return -2.0;
    }
    m->opt.gravity[0] = 0.0;
    m->opt.gravity[1] = 0.0;
    m->opt.gravity[2] = -g0;
    for (int j = 0; j < n_armature && j < n; j++) m->dof_armature[j] = armature[j];
    mjData *d = mj_makeData(m), *dg = mj_makeData(m);
    double *buf = calloc((size_t)(13 * n + 12 * n), sizeof(double));
    if (!d || !dg || !buf) {
        if (d) mj_deleteData(d);
        if (dg) mj_deleteData(dg);
        free(buf);
        mj_deleteModel(m);
        return -3.0;
    }
    double *q = buf, *qd = q + n, *tau = qd + n, *g = tau + n, *J = g + n;
    double *k1 = J + 6 * n, *k2 = k1 + n, *k3 = k2 + n, *k4 = k3 + n;
    double *qs = k4 + n, *vs = qs + n, *v2 = vs + n, *v3 = v2 + n, *v4 = v3 + n;
    COPY(q, q0, n);
    COPY(dg->qpos, q0, n);
    mj_kinematics(m, dg);
    mj_comPos(m, dg);
    mj_comVel(m, dg);                   /* qvel 0: cvel = cdof_dot = 0 for ever */
    mj_rne(m, dg, 0, tau);              /* the torque held: g(q0) */
    mjfTime timer = mjcb_time;
    mjcb_time = NULL;
    double h2 = 0.5 * dt, d6 = dt / 6.0;
    double t0 = seconds_now();
    for (long k = 0; k < steps; k++) {
        forward_dynamics(m, d, q, qd, tau, k1);
        for (int i = 0; i < n; i++) {
            qs[i] = q[i] + h2 * qd[i];
            v2[i] = qd[i] + h2 * k1[i];
        }
        forward_dynamics(m, d, qs, v2, tau, k2);
        for (int i = 0; i < n; i++) {
            qs[i] = q[i] + h2 * v2[i];
            v3[i] = qd[i] + h2 * k2[i];
        }
        forward_dynamics(m, d, qs, v3, tau, k3);
        for (int i = 0; i < n; i++) {
            qs[i] = q[i] + dt * v3[i];
            v4[i] = qd[i] + dt * k3[i];
        }
        forward_dynamics(m, d, qs, v4, tau, k4);
        for (int i = 0; i < n; i++) {
            vs[i] = qd[i] + d6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
            q[i] = q[i] + d6 * (qd[i] + 2.0 * (v2[i] + v3[i]) + v4[i]);
            qd[i] = vs[i];
        }
        /* C#1: the gravity for q2bar, then the Jacobian and pose (two mjData, as spatial.c) */
        COPY(dg->qpos, q, n);
        mj_kinematics(m, dg);
        mj_comPos(m, dg);
        mj_rne(m, dg, 0, g);
        COPY(d->qpos, q, n);
        mj_kinematics(m, d);
        mj_comPos(m, d);
        if (site >= 0)
            mj_jacSite(m, d, J, J + 3 * n, site);
        else
            mj_jacBody(m, d, J, J + 3 * n, body);
    }
    double seconds = seconds_now() - t0;
    if (!mjcb_time) mjcb_time = timer;
    if (last) COPY(last, q, n);
    mj_deleteData(dg);
    mj_deleteData(d);
    mj_deleteModel(m);
    free(buf);
    return seconds;
}
