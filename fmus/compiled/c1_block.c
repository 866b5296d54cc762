/* C port of ComplianceBlock (fmus/blocks.py): C#1, Section V or VI (parameter design).
 *
 * Inputs q[j], qd[j] of C#1's joints and the received wave v_v[i]; outputs tau[j], u_v[i],
 * qv[i], qv_dot[i], q2bar[i], tau_v2[i], e_fig.*, e_ctrl.* (the task space's: x|y|phi, or
 * x|y|z|rx|ry|rz), P_port. Starts at the consistent equilibrium of q0. The state is
 * ComplianceController.get_state as doubles. The variables' and the state's slots are
 * ComplianceBlock.LAYOUT's (wc_layout.h). A MuJoCo warning during a step fails it.
 */
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "compliance.h"
#include "start.h"
#include "task.h"
#include "wc_layout.h"

#define KIND "c1"

typedef struct {
    wc_block base;
    wc_sampled sampled;
    wc_robot robot;
    wc_robot_model model;
    int c1[WC_MAX_LINKS], c2[WC_MAX_LINKS], n1, n2;
    wc_shape shape;
    wc_start start;
    double r_d[WC_MAX_POSE], T_d, Kd[WC_MAX_TASK], Dd[WC_MAX_TASK], qbar_tol;
    double b[WC_MAX_LINKS], K[WC_MAX_LINKS], M_v[WC_MAX_LINKS];
    int design, qbar_max_iter, has_Dq1;
    double Dq1[WC_MAX_LINKS];
    wc_compliance core;
    wc_name names[3 * WC_MAX_LINKS];
    double u_start[3 * WC_MAX_LINKS];
    double u[3 * WC_MAX_LINKS], y[6 * WC_MAX_LINKS + 2 * WC_MAX_TASK + 1];
} c1_block;

static void outputs(c1_block *k)
{
    const wc_compliance *c = &k->core;
    const wc_shape *s = &k->shape;
    size_t n1 = sizeof(double) * (size_t)k->n1, n2 = sizeof(double) * (size_t)k->n2;
    size_t m = sizeof(double) * (size_t)s->m;
    double *y = k->y;
    memcpy(y + WC_C1_OUT_TAU(s), c->tau, n1);
    memcpy(y + WC_C1_OUT_U_V(s), c->u, n2);
    memcpy(y + WC_C1_OUT_QV(s), c->qv_used, n2);
    memcpy(y + WC_C1_OUT_QV_DOT(s), c->qv_dot_used, n2);
    memcpy(y + WC_C1_OUT_Q2BAR(s), c->q2bar, n2);
    memcpy(y + WC_C1_OUT_TAU_V2(s), c->tau_v2, n2);
    memcpy(y + WC_C1_OUT_E_FIG(s), c->e_fig, m);
    memcpy(y + WC_C1_OUT_E_CTRL(s), c->e_ctrl, m);
    y[WC_C1_OUT_P_PORT(s)] = c->power;
}

/* ComplianceBlock.reset: a new controller at the consistent start, the inputs at their start */
static int restart(c1_block *k, wc_error *err)
{
    const wc_start *cs = &k->start;
    wc_robot_clear(&k->model);
    if (wc_compliance_init(&k->core, &k->model, k->c1, k->n1, k->c2, k->n2, k->design, k->Kd,
                           k->Dd, k->r_d, k->b, k->T_d, k->K, k->M_v, k->robot.dt, cs->qv,
                           NULL, cs->tau1, cs->u_v, NULL, k->qbar_tol, k->qbar_max_iter,
                           k->has_Dq1 ? k->Dq1 : NULL, k->robot.q0, err)
        || wc_robot_check(&k->model, KIND, err))
        return -1;
    memcpy(k->u, k->u_start, sizeof(double) * (size_t)k->base.n_in);
    outputs(k);
    return 0;
}

static void destroy(wc_block *b)
{
    c1_block *k = (c1_block *)b;
    if (!k) return;
    wc_robot_model_free(&k->model);
    free(k);
}

static wc_block *create_in(const wc_params *p, const char *resources, wc_error *err)
{
    c1_block *k = calloc(1, sizeof *k);
    if (!k) {
        wc_fail(err, KIND ": out of memory");
        return NULL;
    }
    wc_robot *r = &k->robot;
    const char *design;
    if (wc_read_robot(p, KIND, resources, WC_ROBOT_FOR_CONTROLLER, r, &k->model, err)) {
        free(k);
        return NULL;
    }
    int m = k->model.m;
    if (wc_read_joints(p, KIND, r->n, k->c1, &k->n1, k->c2, &k->n2, err)
        || wc_need_real(p, KIND, "T_d", &k->T_d, err)
        || wc_need_vector(p, KIND, "Kd", m, k->Kd, err)
        || wc_need_vector(p, KIND, "Dd", m, k->Dd, err)
        || wc_need_joints(p, KIND, "b", k->n2, k->b, err)
        || wc_need_joints(p, KIND, "K", k->n2, k->K, err)
        || wc_need_joints(p, KIND, "M_v", k->n2, k->M_v, err)
        || wc_need_real(p, KIND, "qbar_tol", &k->qbar_tol, err)
        || wc_need_int(p, KIND, "qbar_max_iter", &k->qbar_max_iter, err)
        || !(design = wc_need_string(p, KIND, "design", err))
        || wc_design(design, &k->design, err))
        goto fail;
    double r_step[WC_MAX_TASK], pose0[WC_MAX_POSE];
    if (wc_need_vector(p, KIND, "r_step", m, r_step, err)) goto fail;
    int n1 = k->n1, n2 = k->n2;
    wc_robot_clear(&k->model);
    wc_consistent_start(&k->model, r->q0, k->c1, n1, k->c2, n2, k->b, k->K, k->T_d, r->dt,
                        &k->start);
    wc_robot_forward_kinematics(&k->model, r->q0, pose0);
    wc_target_pose(k->model.p, pose0, r_step, k->r_d);
    if (wc_robot_check(&k->model, KIND, err)) goto fail;
    k->has_Dq1 = wc_local_damping(r, k->c1, n1, k->Dq1);
    k->shape = (wc_shape){.n = r->n, .n1 = n1, .n2 = n2, .m = m, .p = k->model.p};
    const wc_shape *s = &k->shape;
    wc_joint_names("q", k->c1, n1, k->names + WC_C1_IN_Q(s));
    wc_joint_names("qd", k->c1, n1, k->names + WC_C1_IN_QD(s));
    wc_joint_names("v_v", k->c2, n2, k->names + WC_C1_IN_V_V(s));
    for (int i = 0; i < n1; i++) {
        k->u_start[WC_C1_IN_Q(s) + i] = r->q0[k->c1[i]];
        k->u_start[WC_C1_IN_QD(s) + i] = 0.0;
    }
    memcpy(k->u_start + WC_C1_IN_V_V(s), k->start.v_2, sizeof(double) * (size_t)n2);
    k->base.type = &wc_c1_type;
    k->base.n_in = WC_C1_N_IN(s);
    k->base.n_out = WC_C1_N_OUT(s);
    k->base.n_groups = wc_c1_state_sizes(s, k->base.group_size, k->base.group_int);
    k->base.u = k->u;
    k->base.y = k->y;
    wc_sampled_init(&k->sampled, r->dt);
    if (restart(k, err)) goto fail;
    return &k->base;
fail:
    destroy(&k->base);
    return NULL;
}

static wc_block *create(const wc_params *p, wc_error *err) { return create_in(p, NULL, err); }

static wc_block *create_hosted(const wc_params *p, const wc_host *host, wc_error *err)
{
    return create_in(p, host ? host->resources : NULL, err);
}

static void reset(wc_block *b)
{
    wc_error ignored;
    restart((c1_block *)b, &ignored);     /* it succeeded at create: it cannot fail now */
}

static int step(wc_block *b, double h, wc_error *err)
{
    c1_block *k = (c1_block *)b;
    long long n;
    if (wc_sampled_check(&k->sampled, KIND, h, b->n_in, k->u, k->names, &n, err)) return -1;
    const wc_shape *s = &k->shape;
    int rc = 0;
    wc_robot_clear(&k->model);
    for (long long i = 0; i < n && rc == 0; i++)
        rc = wc_compliance_step(&k->core, k->u + WC_C1_IN_Q(s), k->u + WC_C1_IN_QD(s),
                                k->u + WC_C1_IN_V_V(s), err);
    outputs(k);
    if (rc == 0) rc = wc_robot_check(&k->model, KIND, err);
    return rc;
}

/* where each group of the declared state (WC_C1_S_*) lives: the shell copies them */
static double *state_slot(wc_block *b, int g)
{
    c1_block *k = (c1_block *)b;
    wc_compliance *c = &k->core;
    switch (g) {
    case WC_C1_S_QV: return c->qv;
    case WC_C1_S_QV_DOT: return c->qv_dot;
    case WC_C1_S_Q2BAR: return c->q2bar;
    case WC_C1_S_TAU: return c->tau;
    case WC_C1_S_U_V: return c->u;
    case WC_C1_S_QV_USED: return c->qv_used;
    case WC_C1_S_QV_DOT_USED: return c->qv_dot_used;
    case WC_C1_S_TAU_V2: return c->tau_v2;
    case WC_C1_S_E_FIG: return c->e_fig;
    case WC_C1_S_E_CTRL: return c->e_ctrl;
    default: return &c->power;          /* WC_C1_S_POWER */
    }
}

static void restored(wc_block *b) { outputs((c1_block *)b); }

const wc_block_type wc_c1_type = {
    .kind = "c1", .timing = "sampled", .create = create, .destroy = destroy,
    .reset = reset, .initialize = wc_initialize_nothing, .step = step, .state_slot = state_slot,
    .restored = restored, .create_hosted = create_hosted,
};
