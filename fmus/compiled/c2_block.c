/* C port of WaveJointBlock (fmus/blocks.py): C#2.
 *
 * Inputs q[i], qd[i] of C#2's joints and the received wave u_2[i]; outputs tau[i], v_2[i],
 * q2d[i], q2d_dot[i], P_port. Starts at the consistent equilibrium of q0. The state is
 * WaveJointController.get_state as doubles. The variables' and the state's slots are
 * WaveJointBlock.LAYOUT's (wc_layout.h). b, K, B: one value, or one per C#2 joint; a spatial
 * robot's D_q of C#2's joints is subtracted from the applied torque (SPEC section 11).
 */
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "joint.h"
#include "start.h"
#include "wc_layout.h"

#define KIND "c2"

typedef struct {
    wc_block base;
    wc_sampled sampled;
    wc_c2_side side;
    wc_joint core;
    wc_name names[3 * WC_MAX_LINKS];
    double u_start[3 * WC_MAX_LINKS];
    double u[3 * WC_MAX_LINKS], y[4 * WC_MAX_LINKS + 1];
} c2_block;

static void outputs(c2_block *k)
{
    const wc_joint *c = &k->core;
    const wc_shape *s = &k->side.shape;
    size_t n2 = sizeof(double) * (size_t)k->side.n2;
    memcpy(k->y + WC_C2_OUT_TAU(s), c->tau, n2);
    memcpy(k->y + WC_C2_OUT_V_2(s), c->v, n2);
    memcpy(k->y + WC_C2_OUT_Q2D(s), c->q2d_used, n2);
    memcpy(k->y + WC_C2_OUT_Q2D_DOT(s), c->q2d_dot, n2);
    k->y[WC_C2_OUT_P_PORT(s)] = c->power;
}

/* WaveJointBlock.reset */
static void restart(c2_block *k)
{
    const wc_c2_side *d = &k->side;
    const wc_start *cs = &d->start;
    wc_joint_init(&k->core, d->b, d->K, d->B, d->robot.dt, d->n2, cs->q2d, cs->tau2, cs->v_2,
                  d->has_Dq ? d->Dq : NULL);
    memcpy(k->u, k->u_start, sizeof(double) * (size_t)k->base.n_in);
    outputs(k);
}

static void destroy(wc_block *b)
{
    c2_block *k = (c2_block *)b;
    if (!k) return;
    wc_robot_model_free(&k->side.model);
    free(k);
}

static wc_block *create_in(const wc_params *p, const char *resources, wc_error *err)
{
    c2_block *k = calloc(1, sizeof *k);
    if (!k) {
        wc_fail(err, KIND ": out of memory");
        return NULL;
    }
    wc_c2_side *d = &k->side;
    if (wc_read_c2_side(p, KIND, resources, d, err)) {
        free(k);
        return NULL;
    }
    int n2 = d->n2;
    const wc_shape *s = &d->shape;
    wc_joint_names("q", d->c2, n2, k->names + WC_C2_IN_Q(s));
    wc_joint_names("qd", d->c2, n2, k->names + WC_C2_IN_QD(s));
    wc_joint_names("u_2", d->c2, n2, k->names + WC_C2_IN_U_2(s));
    for (int i = 0; i < n2; i++) {
        k->u_start[WC_C2_IN_Q(s) + i] = d->robot.q0[d->c2[i]];
        k->u_start[WC_C2_IN_QD(s) + i] = 0.0;
    }
    memcpy(k->u_start + WC_C2_IN_U_2(s), d->start.u_v, sizeof(double) * (size_t)n2);
    k->base.type = &wc_c2_type;
    k->base.n_in = WC_C2_N_IN(s);
    k->base.n_out = WC_C2_N_OUT(s);
    k->base.n_groups = wc_c2_state_sizes(s, k->base.group_size, k->base.group_int);
    k->base.u = k->u;
    k->base.y = k->y;
    wc_sampled_init(&k->sampled, d->robot.dt);
    restart(k);
    return &k->base;
}

static wc_block *create(const wc_params *p, wc_error *err) { return create_in(p, NULL, err); }

static wc_block *create_hosted(const wc_params *p, const wc_host *host, wc_error *err)
{
    return create_in(p, host ? host->resources : NULL, err);
}

static void reset(wc_block *b) { restart((c2_block *)b); }

static int step(wc_block *b, double h, wc_error *err)
{
    c2_block *k = (c2_block *)b;
    long long n;
    if (wc_sampled_check(&k->sampled, KIND, h, b->n_in, k->u, k->names, &n, err)) return -1;
    const wc_shape *s = &k->side.shape;
    for (long long i = 0; i < n; i++)
        wc_joint_step(&k->core, k->u + WC_C2_IN_Q(s), k->u + WC_C2_IN_QD(s),
                      k->u + WC_C2_IN_U_2(s));
    outputs(k);
    return 0;
}

/* where each group of the declared state (WC_C2_S_*) lives: the shell copies them */
static double *state_slot(wc_block *b, int g)
{
    c2_block *k = (c2_block *)b;
    wc_joint *c = &k->core;
    switch (g) {
    case WC_C2_S_Q2D: return c->q2d;
    case WC_C2_S_Q2D_USED: return c->q2d_used;
    case WC_C2_S_Q2D_DOT: return c->q2d_dot;
    case WC_C2_S_TAU: return c->tau;
    case WC_C2_S_V_2: return c->v;
    default: return &c->power;          /* WC_C2_S_POWER */
    }
}

static void restored(wc_block *b) { outputs((c2_block *)b); }

const wc_block_type wc_c2_type = {
    .kind = "c2", .timing = "sampled", .create = create, .destroy = destroy,
    .reset = reset, .initialize = wc_initialize_nothing, .step = step, .state_slot = state_slot,
    .restored = restored, .create_hosted = create_hosted,
};
