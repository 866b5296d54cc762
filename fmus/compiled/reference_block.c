/* C port of ReferenceBlock (fmus/blocks.py): law (3) on one computer.
 *
 * Inputs q[i], qd[i] of every joint, outputs tau[i]; the output before the first sample is
 * g(q0) (equilibrium). The state is ReferenceController.get_state (tau) as doubles.
 */
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "reference.h"
#include "task.h"

#define KIND "reference"

typedef struct {
    wc_block base;
    wc_sampled sampled;
    wc_robot robot;
    wc_arm model;
    double Kd[3], Dd[3], r_d[3], tau0[WC_MAX_LINKS];
    wc_reference core;
    wc_name names[2 * WC_MAX_LINKS];
    double u_start[2 * WC_MAX_LINKS];
    double u[2 * WC_MAX_LINKS], y[WC_MAX_LINKS];
} reference_block;

static void outputs(reference_block *k)
{
    memcpy(k->y, k->core.tau, sizeof(double) * (size_t)k->model.n);
}

/* ReferenceBlock.reset */
static void restart(reference_block *k)
{
    wc_reference_init(&k->core, &k->model, k->Kd, k->Dd, k->r_d, k->tau0);
    memcpy(k->u, k->u_start, sizeof(double) * (size_t)k->base.n_in);
    outputs(k);
}

static wc_block *create(const wc_params *p, wc_error *err)
{
    reference_block *k = calloc(1, sizeof *k);
    if (!k) {
        wc_fail(err, KIND ": out of memory");
        return NULL;
    }
    wc_robot *r = &k->robot;
    double r_step[3], pose0[3];
    if (wc_read_robot(p, KIND, r, err)
        || wc_arm_init(&k->model, r->n, r->l, r->m, r->g0, err)
        || wc_need_vector(p, KIND, "Kd", 3, k->Kd, err)
        || wc_need_vector(p, KIND, "Dd", 3, k->Dd, err)
        || wc_need_vector(p, KIND, "r_step", 3, r_step, err)) {
        free(k);
        return NULL;
    }
    int n = r->n, all[WC_MAX_LINKS];
    wc_arm_forward_kinematics(&k->model, r->q0, pose0);
    wc_target_pose(pose0, r_step, k->r_d);
    wc_arm_gravity(&k->model, r->q0, k->tau0);
    for (int i = 0; i < n; i++) all[i] = i;
    wc_joint_names("q", all, n, k->names);
    wc_joint_names("qd", all, n, k->names + n);
    for (int i = 0; i < n; i++) {
        k->u_start[i] = r->q0[i];
        k->u_start[n + i] = 0.0;
    }
    k->base.type = &wc_reference_type;
    k->base.n_in = 2 * n;
    k->base.n_out = n;
    k->base.u = k->u;
    k->base.y = k->y;
    wc_sampled_init(&k->sampled, r->dt);
    restart(k);
    return &k->base;
}

static void reset(wc_block *b) { restart((reference_block *)b); }

static int step(wc_block *b, double h, wc_error *err)
{
    reference_block *k = (reference_block *)b;
    long long n;
    if (wc_sampled_check(&k->sampled, KIND, h, b->n_in, k->u, k->names, &n, err)) return -1;
    for (long long i = 0; i < n; i++) wc_reference_step(&k->core, k->u, k->u + k->model.n);
    outputs(k);
    return 0;
}

static size_t state_size(const wc_block *b)
{
    return sizeof(double) * (size_t)((const reference_block *)b)->model.n;
}

static void get_state(const wc_block *b, void *buf)
{
    const reference_block *k = (const reference_block *)b;
    memcpy(buf, k->core.tau, state_size(b));
}

static int set_state(wc_block *b, const void *buf, wc_error *err)
{
    (void)err;
    reference_block *k = (reference_block *)b;
    memcpy(k->core.tau, buf, state_size(b));
    outputs(k);
    return 0;
}

const wc_block_type wc_reference_type = {"reference", "sampled", create, wc_destroy_free,
                                         reset, wc_initialize_nothing, step, state_size,
                                         get_state, set_state};
