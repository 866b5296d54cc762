/* C port of ReferenceBlock (fmus/blocks.py): law (3) on one computer.
 *
 * Inputs q[i], qd[i] of every joint, outputs tau[i]; the output before the first sample is
 * g(q0) (equilibrium). A spatial robot's law subtracts its local joint damping D_q qd (SPEC
 * section 11; D_q as given: the wiring zeroes it off the joints this computer sees delayed).
 * The state is ReferenceController.get_state (tau) as doubles. The variables' and the state's
 * slots are ReferenceBlock.LAYOUT's (wc_layout.h). A MuJoCo warning during a step fails it.
 */
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "reference.h"
#include "task.h"
#include "wc_layout.h"

#define KIND "reference"

typedef struct {
    wc_block base;
    wc_sampled sampled;
    wc_robot robot;
    wc_robot_model model;
    wc_shape shape;
    double Kd[WC_MAX_TASK], Dd[WC_MAX_TASK], r_d[WC_MAX_POSE], tau0[WC_MAX_LINKS];
    wc_reference core;
    wc_name names[2 * WC_MAX_LINKS];
    double u_start[2 * WC_MAX_LINKS];
    double u[2 * WC_MAX_LINKS], y[WC_MAX_LINKS];
} reference_block;

static void outputs(reference_block *k)
{
    memcpy(k->y + WC_REFERENCE_OUT_TAU(&k->shape), k->core.tau,
           sizeof(double) * (size_t)k->model.n);
}

/* ReferenceBlock.reset */
static void restart(reference_block *k)
{
    const wc_robot *r = &k->robot;
    wc_reference_init(&k->core, &k->model, k->Kd, k->Dd, k->r_d, k->tau0,
                      r->has_D_q ? r->D_q : NULL);
    memcpy(k->u, k->u_start, sizeof(double) * (size_t)k->base.n_in);
    outputs(k);
}

static void destroy(wc_block *b)
{
    reference_block *k = (reference_block *)b;
    if (!k) return;
    wc_robot_model_free(&k->model);
    free(k);
}

static wc_block *create_in(const wc_params *p, const char *resources, wc_error *err)
{
    reference_block *k = calloc(1, sizeof *k);
    if (!k) {
        wc_fail(err, KIND ": out of memory");
        return NULL;
    }
    wc_robot *r = &k->robot;
    double r_step[WC_MAX_TASK], pose0[WC_MAX_POSE];
    if (wc_read_robot(p, KIND, resources, WC_ROBOT_FOR_CONTROLLER, r, &k->model, err)) {
        free(k);
        return NULL;
    }
    int m = k->model.m;
    if (wc_need_vector(p, KIND, "Kd", m, k->Kd, err)
        || wc_need_vector(p, KIND, "Dd", m, k->Dd, err)
        || wc_need_vector(p, KIND, "r_step", m, r_step, err)) {
        destroy(&k->base);
        return NULL;
    }
    int n = r->n, all[WC_MAX_LINKS];
    wc_robot_clear(&k->model);
    wc_robot_forward_kinematics(&k->model, r->q0, pose0);
    wc_target_pose(k->model.p, pose0, r_step, k->r_d);
    wc_robot_gravity(&k->model, r->q0, k->tau0);
    if (wc_robot_check(&k->model, KIND, err)) {
        destroy(&k->base);
        return NULL;
    }
    for (int i = 0; i < n; i++) all[i] = i;
    k->shape = (wc_shape){.n = n, .m = m, .p = k->model.p};
    const wc_shape *s = &k->shape;
    wc_joint_names("q", all, n, k->names + WC_REFERENCE_IN_Q(s));
    wc_joint_names("qd", all, n, k->names + WC_REFERENCE_IN_QD(s));
    for (int i = 0; i < n; i++) {
        k->u_start[WC_REFERENCE_IN_Q(s) + i] = r->q0[i];
        k->u_start[WC_REFERENCE_IN_QD(s) + i] = 0.0;
    }
    k->base.type = &wc_reference_type;
    k->base.n_in = WC_REFERENCE_N_IN(s);
    k->base.n_out = WC_REFERENCE_N_OUT(s);
    k->base.n_groups = wc_reference_state_sizes(s, k->base.group_size, k->base.group_int);
    k->base.u = k->u;
    k->base.y = k->y;
    wc_sampled_init(&k->sampled, r->dt);
    restart(k);
    return &k->base;
}

static wc_block *create(const wc_params *p, wc_error *err) { return create_in(p, NULL, err); }

static wc_block *create_hosted(const wc_params *p, const wc_host *host, wc_error *err)
{
    return create_in(p, host ? host->resources : NULL, err);
}

static void reset(wc_block *b) { restart((reference_block *)b); }

static int step(wc_block *b, double h, wc_error *err)
{
    reference_block *k = (reference_block *)b;
    long long n;
    if (wc_sampled_check(&k->sampled, KIND, h, b->n_in, k->u, k->names, &n, err)) return -1;
    const wc_shape *s = &k->shape;
    wc_robot_clear(&k->model);
    for (long long i = 0; i < n; i++)
        wc_reference_step(&k->core, k->u + WC_REFERENCE_IN_Q(s), k->u + WC_REFERENCE_IN_QD(s));
    outputs(k);
    return wc_robot_check(&k->model, KIND, err);
}

/* where the declared state (one group: tau) lives: the shell copies it */
static double *state_slot(wc_block *b, int g)
{
    (void)g;                            /* WC_REFERENCE_S_TAU */
    return ((reference_block *)b)->core.tau;
}

static void restored(wc_block *b) { outputs((reference_block *)b); }

const wc_block_type wc_reference_type = {
    .kind = "reference", .timing = "sampled", .create = create, .destroy = destroy,
    .reset = reset, .initialize = wc_initialize_nothing, .step = step, .state_slot = state_slot,
    .restored = restored, .create_hosted = create_hosted,
};
