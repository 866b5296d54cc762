/* C port of WaveJointBlock (fmus/blocks.py): C#2.
 *
 * Inputs q[i], qd[i] of C#2's joints and the received wave u_2[i]; outputs tau[i], v_2[i],
 * q2d[i], q2d_dot[i], P_port. Starts at the consistent equilibrium of q0. The state is
 * WaveJointController.get_state as doubles.
 */
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "joint.h"
#include "start.h"

#define KIND "c2"

typedef struct {
    wc_block base;
    wc_sampled sampled;
    wc_robot robot;
    wc_arm model;
    int c1[WC_MAX_LINKS], c2[WC_MAX_LINKS], n1, n2;
    wc_start start;
    double T_d, b, K, B;
    wc_joint core;
    wc_name names[3 * WC_MAX_LINKS];
    double u_start[3 * WC_MAX_LINKS];
    double u[3 * WC_MAX_LINKS], y[4 * WC_MAX_LINKS + 1];
} c2_block;

static void outputs(c2_block *k)
{
    const wc_joint *c = &k->core;
    int n = k->n2;
    const double *parts[] = {c->tau, c->v, c->q2d_used, c->q2d_dot};
    for (int i = 0; i < 4; i++) memcpy(k->y + i * n, parts[i], sizeof(double) * (size_t)n);
    k->y[4 * n] = c->power;
}

/* WaveJointBlock.reset */
static void restart(c2_block *k)
{
    const wc_start *cs = &k->start;
    wc_joint_init(&k->core, k->b, k->K, k->B, k->robot.dt, k->n2, cs->q2d, cs->tau2, cs->v_2);
    memcpy(k->u, k->u_start, sizeof(double) * (size_t)k->base.n_in);
    outputs(k);
}

static wc_block *create(const wc_params *p, wc_error *err)
{
    c2_block *k = calloc(1, sizeof *k);
    if (!k) {
        wc_fail(err, KIND ": out of memory");
        return NULL;
    }
    wc_robot *r = &k->robot;
    if (wc_read_robot(p, KIND, r, err)
        || wc_arm_init(&k->model, r->n, r->l, r->m, r->g0, err)
        || wc_read_joints(p, KIND, r->n, k->c1, &k->n1, k->c2, &k->n2, err)
        || wc_need_real(p, KIND, "T_d", &k->T_d, err)
        || wc_need_real(p, KIND, "b", &k->b, err) || wc_need_real(p, KIND, "K", &k->K, err)
        || wc_need_real(p, KIND, "B", &k->B, err)) {
        free(k);
        return NULL;
    }
    int n2 = k->n2;
    wc_consistent_start(&k->model, r->q0, k->c1, k->n1, k->c2, n2, k->b, k->K, k->T_d, r->dt,
                        &k->start);
    wc_joint_names("q", k->c2, n2, k->names);
    wc_joint_names("qd", k->c2, n2, k->names + n2);
    wc_joint_names("u_2", k->c2, n2, k->names + 2 * n2);
    for (int i = 0; i < n2; i++) {
        k->u_start[i] = r->q0[k->c2[i]];
        k->u_start[n2 + i] = 0.0;
    }
    memcpy(k->u_start + 2 * n2, k->start.u_v, sizeof(double) * (size_t)n2);
    k->base.type = &wc_c2_type;
    k->base.n_in = 3 * n2;
    k->base.n_out = 4 * n2 + 1;
    k->base.u = k->u;
    k->base.y = k->y;
    wc_sampled_init(&k->sampled, r->dt);
    restart(k);
    return &k->base;
}

static void reset(wc_block *b) { restart((c2_block *)b); }

static int step(wc_block *b, double h, wc_error *err)
{
    c2_block *k = (c2_block *)b;
    long long n;
    if (wc_sampled_check(&k->sampled, KIND, h, b->n_in, k->u, k->names, &n, err)) return -1;
    int n2 = k->n2;
    for (long long i = 0; i < n; i++)
        wc_joint_step(&k->core, k->u, k->u + n2, k->u + 2 * n2);
    outputs(k);
    return 0;
}

static size_t state_size(const wc_block *b)
{
    return sizeof(double) * (size_t)wc_joint_state_size(&((const c2_block *)b)->core);
}

/* through a local copy: the shell's buffer need not be aligned for doubles */
static void get_state(const wc_block *b, void *buf)
{
    const wc_joint *c = &((const c2_block *)b)->core;
    double s[5 * WC_MAX_LINKS + 1];
    wc_joint_get_state(c, s);
    memcpy(buf, s, sizeof(double) * (size_t)wc_joint_state_size(c));
}

static int set_state(wc_block *b, const void *buf, wc_error *err)
{
    (void)err;
    c2_block *k = (c2_block *)b;
    double s[5 * WC_MAX_LINKS + 1];
    memcpy(s, buf, sizeof(double) * (size_t)wc_joint_state_size(&k->core));
    wc_joint_set_state(&k->core, s);
    outputs(k);
    return 0;
}

const wc_block_type wc_c2_type = {"c2", "sampled", create, wc_destroy_free, reset,
                                  wc_initialize_nothing, step, state_size, get_state, set_state};
