/* C port of WavePortBlock (fmus/blocks.py): the wave port for a joint controller of the user's
 * own.
 *
 * Inputs u_2[i] (the received wave) and tau[i] (the controller's torque of the previous
 * sample) of C#2's joints; outputs v_2[i], q_ref[i], qd_ref[i], P_port; B the slope of the
 * controller's torque in its reference velocity. Starts at the consistent equilibrium of q0
 * for a PD of stiffness K. The state is WavePort.get_state as doubles. The variables' and the
 * state's slots are WavePortBlock.LAYOUT's (wc_layout.h). b, K, B: one value, or one per C#2
 * joint.
 */
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "start.h"
#include "wave_port.h"
#include "wc_layout.h"

#define KIND "wave_port"

typedef struct {
    wc_block base;
    wc_sampled sampled;
    wc_c2_side side;
    wc_wave_port core;
    wc_name names[2 * WC_MAX_LINKS];
    double u_start[2 * WC_MAX_LINKS];
    double u[2 * WC_MAX_LINKS], y[3 * WC_MAX_LINKS + 1];
} wave_port_block;

static void outputs(wave_port_block *k)
{
    const wc_wave_port *c = &k->core;
    const wc_shape *s = &k->side.shape;
    size_t n2 = sizeof(double) * (size_t)k->side.n2;
    memcpy(k->y + WC_WAVE_PORT_OUT_V_2(s), c->v, n2);
    memcpy(k->y + WC_WAVE_PORT_OUT_Q_REF(s), c->q2d_used, n2);
    memcpy(k->y + WC_WAVE_PORT_OUT_QD_REF(s), c->q2d_dot, n2);
    k->y[WC_WAVE_PORT_OUT_P_PORT(s)] = c->power;
}

/* WavePortBlock.reset */
static void restart(wave_port_block *k)
{
    const wc_c2_side *d = &k->side;
    wc_wave_port_init(&k->core, d->b, d->B, d->robot.dt, d->n2, d->start.q2d, d->start.v_2);
    memcpy(k->u, k->u_start, sizeof(double) * (size_t)k->base.n_in);
    outputs(k);
}

static void destroy(wc_block *b)
{
    wave_port_block *k = (wave_port_block *)b;
    if (!k) return;
    wc_robot_model_free(&k->side.model);
    free(k);
}

static wc_block *create_in(const wc_params *p, const char *resources, wc_error *err)
{
    wave_port_block *k = calloc(1, sizeof *k);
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
    wc_joint_names("u_2", d->c2, n2, k->names + WC_WAVE_PORT_IN_U_2(s));
    wc_joint_names("tau", d->c2, n2, k->names + WC_WAVE_PORT_IN_TAU(s));
    memcpy(k->u_start + WC_WAVE_PORT_IN_U_2(s), d->start.u_v, sizeof(double) * (size_t)n2);
    memcpy(k->u_start + WC_WAVE_PORT_IN_TAU(s), d->start.tau2, sizeof(double) * (size_t)n2);
    k->base.type = &wc_wave_port_type;
    k->base.n_in = WC_WAVE_PORT_N_IN(s);
    k->base.n_out = WC_WAVE_PORT_N_OUT(s);
    k->base.n_groups = wc_wave_port_state_sizes(s, k->base.group_size, k->base.group_int);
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

static void reset(wc_block *b) { restart((wave_port_block *)b); }

static int step(wc_block *b, double h, wc_error *err)
{
    wave_port_block *k = (wave_port_block *)b;
    long long n;
    if (wc_sampled_check(&k->sampled, KIND, h, b->n_in, k->u, k->names, &n, err)) return -1;
    const wc_shape *s = &k->side.shape;
    for (long long i = 0; i < n; i++)
        wc_wave_port_step(&k->core, k->u + WC_WAVE_PORT_IN_U_2(s), k->u + WC_WAVE_PORT_IN_TAU(s));
    outputs(k);
    return 0;
}

/* where each group of the declared state (WC_WAVE_PORT_S_*) lives: the shell copies them */
static double *state_slot(wc_block *b, int g)
{
    wc_wave_port *c = &((wave_port_block *)b)->core;
    switch (g) {
    case WC_WAVE_PORT_S_Q2D: return c->q2d;
    case WC_WAVE_PORT_S_Q_REF: return c->q2d_used;
    case WC_WAVE_PORT_S_QD_REF: return c->q2d_dot;
    case WC_WAVE_PORT_S_V_2: return c->v;
    default: return &c->power;          /* WC_WAVE_PORT_S_POWER */
    }
}

static void restored(wc_block *b) { outputs((wave_port_block *)b); }

const wc_block_type wc_wave_port_type = {
    .kind = "wave_port", .timing = "sampled", .create = create, .destroy = destroy,
    .reset = reset, .initialize = wc_initialize_nothing, .step = step, .state_slot = state_slot,
    .restored = restored, .create_hosted = create_hosted,
};
