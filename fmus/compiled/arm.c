/* C port of plant/arm.py (PlanarArm, rk4); plant/arm3.py is the Python's independent
 * cross-check of the 3-link model and has no run-time role, so it is not ported.
 *
 * Every expression keeps the Python's operands and their order (C and Python associate
 * a - b - c and a * b * c the same way), and sums run in the Python's order from 0.0, so the
 * results are the Python's bit for bit (with -ffp-contract=off, no fast-math).
 */
#include "arm.h"

#include <math.h>
#include <string.h>

int wc_arm_init(wc_arm *arm, int n, const double *l, const double *m, double g0, wc_error *err)
{
    if (n < 1 || n > WC_MAX_LINKS)
        return wc_fail(err, "plant: the arm has %d links; the native model takes 1 to %d", n,
                       WC_MAX_LINKS);
    memset(arm, 0, sizeof *arm);
    arm->n = n;
    arm->g0 = g0;
    for (int i = 0; i < n; i++) {
        arm->l[i] = l[i];
        arm->m[i] = m[i];
        arm->lc[i] = l[i] / 2.0;
        arm->inertia[i] = m[i] * l[i] * l[i] / 12.0;
    }
    /* C_jk = sum_{i >= max(j,k)} m_i L_j(i) L_k(i), lever L_j(i) = l_j (j < i) or lc_i */
    for (int j = 0; j < n; j++) {
        for (int k = 0; k < n; k++) {
            double acc = 0.0;
            for (int i = j > k ? j : k; i < n; i++) {
                double lj = j < i ? arm->l[j] : arm->lc[i];
                double lk = k < i ? arm->l[k] : arm->lc[i];
                acc += arm->m[i] * lj * lk;
            }
            arm->C[j][k] = acc;
        }
        arm->C[j][j] += arm->inertia[j];
    }
    for (int k = 0; k < n; k++) {
        double tail = 0.0;               /* sum(m[k+1:]) */
        for (int i = k + 1; i < n; i++) tail += arm->m[i];
        arm->P[k] = arm->m[k] * arm->lc[k] + arm->l[k] * tail;
        arm->gP[k] = arm->g0 * arm->P[k];
    }
    return 0;
}

void wc_arm_trig(const wc_arm *arm, const double *q, double *c, double *s)
{
    double a = 0.0;
    for (int i = 0; i < arm->n; i++) {
        a += q[i];
        c[i] = cos(a);
        s[i] = sin(a);
    }
}

/* S^T x in place: element j becomes sum_{i >= j} x_i (PlanarArm._suffix) */
static void suffix(double *x, int n)
{
    for (int j = n - 2; j >= 0; j--) x[j] += x[j + 1];
}

/* the absolute-angle inertia A (PlanarArm._abs_inertia) */
static void abs_inertia(const wc_arm *arm, const double *c, const double *s, double *A)
{
    int n = arm->n;
    for (int j = 0; j < n; j++) {
        A[j * n + j] = arm->C[j][j];
        for (int k = j + 1; k < n; k++) {
            double v = arm->C[j][k] * (c[j] * c[k] + s[j] * s[k]);
            A[j * n + k] = v;
            A[k * n + j] = v;
        }
    }
}

/* ---- kinematics ----------------------------------------------------------------------- */

void wc_arm_forward_kinematics(const wc_arm *arm, const double *q, double pose[3])
{
    double x = 0.0, y = 0.0, a = 0.0;
    for (int i = 0; i < arm->n; i++) {
        a += q[i];
        x += arm->l[i] * cos(a);
        y += arm->l[i] * sin(a);
    }
    pose[0] = x;
    pose[1] = y;
    pose[2] = a;
}

void wc_arm_joint_positions(const wc_arm *arm, const double *q, double *xy)
{
    double x = 0.0, y = 0.0, a = 0.0;
    xy[0] = 0.0;
    xy[1] = 0.0;
    for (int i = 0; i < arm->n; i++) {
        a += q[i];
        x += arm->l[i] * cos(a);
        y += arm->l[i] * sin(a);
        xy[2 * i + 2] = x;
        xy[2 * i + 3] = y;
    }
}

void wc_arm_kinematics(const wc_arm *arm, const double *q, double pose[3], double *Jx,
                       double *Jy, double *Jp)
{
    int n = arm->n;
    double c[WC_MAX_LINKS], s[WC_MAX_LINKS];
    wc_arm_trig(arm, q, c, s);
    double ax = 0.0, ay = 0.0;
    for (int k = n - 1; k >= 0; k--) {
        ax += arm->l[k] * c[k];
        ay += arm->l[k] * s[k];
        Jx[k] = -ay;
        Jy[k] = ax;
        Jp[k] = 1.0;
    }
    double phi = 0.0;
    for (int i = 0; i < n; i++) phi += q[i];
    pose[0] = ax;
    pose[1] = ay;
    pose[2] = phi;
}

/* ---- dynamics ------------------------------------------------------------------------- */

void wc_arm_mass_matrix(const wc_arm *arm, const double *q, double *M)
{
    int n = arm->n;
    double c[WC_MAX_LINKS], s[WC_MAX_LINKS];
    if (n < 1) return;                   /* wc_arm_init refuses it (keeps gcc's flow clear) */
    wc_arm_trig(arm, q, c, s);
    abs_inertia(arm, c, s, M);
    /* column suffix sums, then row suffix sums */
    for (int j = 0; j < n; j++)
        for (int k = n - 2; k >= 0; k--) M[j * n + k] += M[j * n + k + 1];
    for (int j = n - 2; j >= 0; j--)
        for (int k = 0; k < n; k++) M[j * n + k] += M[(j + 1) * n + k];
}

/* squared absolute angular velocities (a_dot_i)^2 */
static void abs_speed2(int n, const double *qd, double *w2)
{
    double ad = 0.0;
    for (int i = 0; i < n; i++) {
        ad += qd[i];
        w2[i] = ad * ad;
    }
}

void wc_arm_coriolis(const wc_arm *arm, const double *q, const double *qd, double *h)
{
    int n = arm->n;
    double c[WC_MAX_LINKS], s[WC_MAX_LINKS], w2[WC_MAX_LINKS];
    wc_arm_trig(arm, q, c, s);
    abs_speed2(n, qd, w2);
    for (int j = 0; j < n; j++) {
        double acc = 0.0;
        for (int k = 0; k < n; k++)
            if (k != j) acc += arm->C[j][k] * (s[j] * c[k] - c[j] * s[k]) * w2[k];
        h[j] = acc;
    }
    suffix(h, n);
}

void wc_arm_gravity(const wc_arm *arm, const double *q, double *g)
{
    double c[WC_MAX_LINKS], s[WC_MAX_LINKS];
    wc_arm_trig(arm, q, c, s);
    for (int k = 0; k < arm->n; k++) g[k] = arm->gP[k] * c[k];
    suffix(g, arm->n);
}

void wc_arm_gravity_and_pose_3(const wc_arm *arm, const double *q, double *g, double pose[3])
{
    const double *l = arm->l, *gP = arm->gP;
    double a1 = q[0];
    double a2 = a1 + q[1];
    double a3 = a2 + q[2];
    double c1 = cos(a1), c2 = cos(a2), c3 = cos(a3);
    double g3 = gP[2] * c3;
    double g2 = gP[1] * c2 + g3;
    g[0] = gP[0] * c1 + g2;
    g[1] = g2;
    g[2] = g3;
    pose[0] = l[0] * c1 + l[1] * c2 + l[2] * c3;
    pose[1] = l[0] * sin(a1) + l[1] * sin(a2) + l[2] * sin(a3);
    pose[2] = a3;
}

void wc_arm_gravity_and_pose_n(const wc_arm *arm, const double *q, double *g, double pose[3])
{
    int n = arm->n;
    double a = 0.0, x = 0.0, y = 0.0, acc = 0.0, c[WC_MAX_LINKS];
    for (int i = 0; i < n; i++) {
        a += q[i];
        double ci = cos(a);
        double si = sin(a);
        c[i] = ci;
        x += arm->l[i] * ci;
        y += arm->l[i] * si;
    }
    for (int k = n - 1; k >= 0; k--) {
        acc += arm->gP[k] * c[k];
        g[k] = acc;
    }
    pose[0] = x;
    pose[1] = y;
    pose[2] = a;
}

void wc_arm_gravity_and_pose(const wc_arm *arm, const double *q, double *g, double pose[3])
{
    if (arm->n == 3)
        wc_arm_gravity_and_pose_3(arm, q, g, pose);
    else
        wc_arm_gravity_and_pose_n(arm, q, g, pose);
}

void wc_arm_gravity_hessian(const wc_arm *arm, const double *q, double *H)
{
    int n = arm->n;
    double c[WC_MAX_LINKS], s[WC_MAX_LINKS], suf[WC_MAX_LINKS];
    wc_arm_trig(arm, q, c, s);
    for (int k = 0; k < n; k++) suf[k] = -arm->gP[k] * s[k];
    suffix(suf, n);
    for (int j = 0; j < n; j++)
        for (int m = 0; m < n; m++) H[j * n + m] = suf[j > m ? j : m];
}

double wc_arm_gravity_hessian_bound(const wc_arm *arm, const int *joints, int nj)
{
    double suf[WC_MAX_LINKS], acc = 0.0;
    memcpy(suf, arm->gP, sizeof(double) * (size_t)arm->n);
    suffix(suf, arm->n);
    for (int a = 0; a < nj; a++)
        for (int b = 0; b < nj; b++) {
            int j = joints[a], m = joints[b];
            acc += pow(suf[j > m ? j : m], 2.0);      /* Python's x ** 2 on a float */
        }
    return sqrt(acc);
}

double wc_arm_kinetic_energy(const wc_arm *arm, const double *q, const double *qd)
{
    int n = arm->n;
    double c[WC_MAX_LINKS], s[WC_MAX_LINKS], ad[WC_MAX_LINKS], A[WC_MAX_LINKS * WC_MAX_LINKS];
    if (n < 1) return 0.0;               /* wc_arm_init refuses it (keeps gcc's flow clear) */
    wc_arm_trig(arm, q, c, s);
    abs_inertia(arm, c, s, A);
    double acc = 0.0;
    for (int i = 0; i < n; i++) {
        acc += qd[i];
        ad[i] = acc;
    }
    double sum = 0.0;
    for (int j = 0; j < n; j++)
        for (int k = 0; k < n; k++) sum += ad[j] * A[j * n + k] * ad[k];
    return 0.5 * sum;
}

double wc_arm_potential_energy(const wc_arm *arm, const double *q)
{
    double c[WC_MAX_LINKS], s[WC_MAX_LINKS], sum = 0.0;
    wc_arm_trig(arm, q, c, s);
    for (int k = 0; k < arm->n; k++) sum += arm->gP[k] * s[k];
    return sum;
}

double wc_arm_energy(const wc_arm *arm, const double *q, const double *qd)
{
    return wc_arm_kinetic_energy(arm, q, qd) + wc_arm_potential_energy(arm, q);
}

void wc_arm_forward_dynamics_3(const wc_arm *arm, const double *q, const double *qd,
                               const double *tau, double *qdd)
{
    double C11 = arm->C[0][0], C12 = arm->C[0][1], C13 = arm->C[0][2];
    double C22 = arm->C[1][1], C23 = arm->C[1][2], C33 = arm->C[2][2];
    double gP1 = arm->gP[0], gP2 = arm->gP[1], gP3 = arm->gP[2];
    double a1 = q[0];
    double a2 = a1 + q[1];
    double a3 = a2 + q[2];
    double c1 = cos(a1), s1 = sin(a1), c2 = cos(a2), s2 = sin(a2), c3 = cos(a3), s3 = sin(a3);
    double w1 = qd[0];
    double w2 = w1 + qd[1];
    double w3 = w2 + qd[2];
    w1 = w1 * w1;
    w2 = w2 * w2;
    w3 = w3 * w3;
    double c12 = c1 * c2 + s1 * s2;
    double c13 = c1 * c3 + s1 * s3;
    double c23 = c2 * c3 + s2 * s3;
    double s12 = s1 * c2 - c1 * s2;          /* sin(a1 - a2) */
    double s13 = s1 * c3 - c1 * s3;
    double s23 = s2 * c3 - c2 * s3;
    double r1 = tau[0] - tau[1] - gP1 * c1 - C12 * s12 * w2 - C13 * s13 * w3;
    double r2 = tau[1] - tau[2] - gP2 * c2 + C12 * s12 * w1 - C23 * s23 * w3;
    double r3 = tau[2] - gP3 * c3 + C13 * s13 * w1 + C23 * s23 * w2;
    double A12 = C12 * c12, A13 = C13 * c13, A23 = C23 * c23;
    /* Cholesky of A = L L^T */
    double L11 = sqrt(C11);
    double L21 = A12 / L11;
    double L31 = A13 / L11;
    double L22 = sqrt(C22 - L21 * L21);
    double L32 = (A23 - L31 * L21) / L22;
    double L33 = sqrt(C33 - L31 * L31 - L32 * L32);
    double y1 = r1 / L11;
    double y2 = (r2 - L21 * y1) / L22;
    double y3 = (r3 - L31 * y1 - L32 * y2) / L33;
    double x3 = y3 / L33;
    double x2 = (y2 - L32 * x3) / L22;
    double x1 = (y1 - L21 * x2 - L31 * x3) / L11;
    qdd[0] = x1;
    qdd[1] = x2 - x1;
    qdd[2] = x3 - x2;
}

void wc_arm_forward_dynamics_n(const wc_arm *arm, const double *q, const double *qd,
                               const double *tau, double *qdd)
{
    int n = arm->n;
    double c[WC_MAX_LINKS], s[WC_MAX_LINKS], w2[WC_MAX_LINKS], rhs[WC_MAX_LINKS];
    double y[WC_MAX_LINKS], L[WC_MAX_LINKS][WC_MAX_LINKS];
    if (n < 1) return;                   /* wc_arm_init refuses it (keeps gcc's flow clear) */
    wc_arm_trig(arm, q, c, s);
    /* right-hand side in absolute coordinates: Q - s - G, Q = S^-T tau */
    abs_speed2(n, qd, w2);
    for (int j = 0; j < n; j++) {
        const double *Cj = arm->C[j];
        double acc = tau[j] - (j + 1 < n ? tau[j + 1] : 0.0) - arm->gP[j] * c[j];
        for (int k = 0; k < n; k++)
            if (k != j) acc -= Cj[k] * (s[j] * c[k] - c[j] * s[k]) * w2[k];
        rhs[j] = acc;
    }
    /* Cholesky solve of A add = rhs (A symmetric positive definite) */
    for (int j = 0; j < n; j++) {
        const double *Cj = arm->C[j];
        for (int k = 0; k <= j; k++) {
            double a_jk = k != j ? Cj[k] * (c[j] * c[k] + s[j] * s[k]) : Cj[j];
            for (int p = 0; p < k; p++) a_jk -= L[j][p] * L[k][p];
            L[j][k] = k == j ? sqrt(a_jk) : a_jk / L[k][k];
        }
    }
    for (int j = 0; j < n; j++) {
        double acc = rhs[j];
        for (int p = 0; p < j; p++) acc -= L[j][p] * y[p];
        y[j] = acc / L[j][j];
    }
    for (int j = n - 1; j >= 0; j--) {
        double acc = y[j];
        for (int p = j + 1; p < n; p++) acc -= L[p][j] * y[p];
        y[j] = acc / L[j][j];
    }
    /* back to relative accelerations: qdd = S^-1 add */
    qdd[0] = y[0];
    for (int j = 1; j < n; j++) qdd[j] = y[j] - y[j - 1];
}

void wc_arm_forward_dynamics(const wc_arm *arm, const double *q, const double *qd,
                             const double *tau, double *qdd)
{
    if (arm->n == 3)
        wc_arm_forward_dynamics_3(arm, q, qd, tau, qdd);
    else
        wc_arm_forward_dynamics_n(arm, q, qd, tau, qdd);
}

/* ---- integration ---------------------------------------------------------------------- */

void wc_rk4(wc_accel_fn accel, void *ctx, int n, const double *q, const double *qd, double dt,
            double *qn, double *vn)
{
    double h2 = 0.5 * dt;
    double k1v[WC_MAX_LINKS], k2v[WC_MAX_LINKS], k3v[WC_MAX_LINKS], k4v[WC_MAX_LINKS];
    double q2[WC_MAX_LINKS], v2[WC_MAX_LINKS], q3[WC_MAX_LINKS], v3[WC_MAX_LINKS];
    double q4[WC_MAX_LINKS], v4[WC_MAX_LINKS];
    accel(ctx, q, qd, k1v);
    for (int i = 0; i < n; i++) {
        q2[i] = q[i] + h2 * qd[i];
        v2[i] = qd[i] + h2 * k1v[i];
    }
    accel(ctx, q2, v2, k2v);
    for (int i = 0; i < n; i++) {
        q3[i] = q[i] + h2 * v2[i];
        v3[i] = qd[i] + h2 * k2v[i];
    }
    accel(ctx, q3, v3, k3v);
    for (int i = 0; i < n; i++) {
        q4[i] = q[i] + dt * v3[i];
        v4[i] = qd[i] + dt * k3v[i];
    }
    accel(ctx, q4, v4, k4v);
    double d6 = dt / 6.0;
    /* element i of qn and vn reads only element i of q and qd: in place is safe */
    for (int i = 0; i < n; i++) {
        double qi = q[i] + d6 * (qd[i] + 2.0 * (v2[i] + v3[i]) + v4[i]);
        double vi = qd[i] + d6 * (k1v[i] + 2.0 * (k2v[i] + k3v[i]) + k4v[i]);
        qn[i] = qi;
        vn[i] = vi;
    }
}

typedef struct {
    const wc_arm *arm;
    const double *tau;
} held_torque;

static void accel_held(void *ctx, const double *q, const double *qd, double *qdd)
{
    const held_torque *h = ctx;
    wc_arm_forward_dynamics(h->arm, q, qd, h->tau, qdd);
}

void wc_arm_rk4_step(const wc_arm *arm, const double *q, const double *qd, const double *tau,
                     double dt, double *qn, double *vn)
{
    held_torque h = {arm, tau};
    wc_rk4(accel_held, &h, arm->n, q, qd, dt, qn, vn);
}
