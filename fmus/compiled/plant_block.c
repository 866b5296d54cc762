/* C port of fmus/blocks.py PlantBlock: the robot arm. Inputs tau[i] and the external tip
 * wrench F_ext.x|y|phi (world frame, held over the step); outputs q[i], qd[i], the tip pose
 * x, y, phi, its twist xd, yd, phid and the wrench F_env.x|y|phi of the environment evaluated
 * inside the plant. Continuous; a step of h is ceil(h/dt) RK4 steps with the torque and the
 * external wrench held. State (PlantBlock.get_state): q, qd, u. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "tip_wrench.h"

#define KIND "plant"

typedef struct {
    wc_block base;
    wc_robot robot;
    wc_arm arm;
    wc_environment env;
    int has_env;
    double q[WC_MAX_LINKS], qd[WC_MAX_LINKS];
    double u[WC_MAX_LINKS + 3], y[2 * WC_MAX_LINKS + 9];
} plant_block;

/* PlantBlock.get_outputs: q + qd + pose + twist + wrench */
static void outputs(plant_block *k)
{
    int n = k->arm.n;
    double *y = k->y;
    memcpy(y, k->q, sizeof(double) * (size_t)n);
    memcpy(y + n, k->qd, sizeof(double) * (size_t)n);
    double *pose = y + 2 * n, *twist = y + 2 * n + 3, *wrench = y + 2 * n + 6;
    wc_pose_and_twist(&k->arm, k->q, k->qd, pose, twist);
    if (k->has_env) wc_environment_wrench(&k->env, pose, twist, wrench);
    else wrench[0] = wrench[1] = wrench[2] = 0.0;
}

static void reset(wc_block *b)
{
    plant_block *k = (plant_block *)b;
    int n = k->arm.n;
    memcpy(k->q, k->robot.q0, sizeof(double) * (size_t)n);
    memset(k->qd, 0, sizeof(double) * (size_t)n);
    memset(k->u, 0, sizeof(double) * (size_t)(n + 3));   /* the inputs' start values */
    outputs(k);
}

static wc_block *create(const wc_params *p, wc_error *err)
{
    plant_block *k = calloc(1, sizeof *k);
    if (!k) {
        wc_fail(err, KIND ": out of memory");
        return NULL;
    }
    wc_robot *r = &k->robot;
    if (wc_read_robot(p, KIND, r, err) || wc_arm_init(&k->arm, r->n, r->l, r->m, r->g0, err)
        || wc_environment_from(p, &k->env, &k->has_env, err)) {
        free(k);
        return NULL;
    }
    wc_block *b = &k->base;
    b->type = &wc_plant_type;
    b->n_in = r->n + 3;
    b->n_out = 2 * r->n + 9;
    b->u = k->u;
    b->y = k->y;
    reset(b);
    return b;
}

static int step(wc_block *b, double h, wc_error *err)
{
    plant_block *k = (plant_block *)b;
    (void)err;
    double steps = ceil(h / k->robot.dt - 1e-9);
    long long n = steps > 1.0 ? (long long)steps : 1;
    double dt = h / (double)n;
    int nj = k->arm.n;
    const double *held = k->u + nj;
    if (!k->has_env && !(held[0] != 0.0 || held[1] != 0.0 || held[2] != 0.0)) {
        for (long long i = 0; i < n; i++)   /* free space: the plain arm */
            wc_arm_rk4_step(&k->arm, k->q, k->qd, k->u, dt, k->q, k->qd);
    } else {
        const wc_environment *env = k->has_env ? &k->env : NULL;
        for (long long i = 0; i < n; i++)
            wc_rk4_step_with_wrench(&k->arm, k->q, k->qd, k->u, held, env, dt, k->q, k->qd);
    }
    outputs(k);
    return 0;
}

static size_t state_size(const wc_block *b)
{
    const plant_block *k = (const plant_block *)b;
    return sizeof(double) * (size_t)(3 * k->arm.n + 3);
}

static void get_state(const wc_block *b, void *buf)
{
    const plant_block *k = (const plant_block *)b;
    size_t n = (size_t)k->arm.n;
    double *out = buf;
    memcpy(out, k->q, sizeof(double) * n);
    memcpy(out + n, k->qd, sizeof(double) * n);
    memcpy(out + 2 * n, k->u, sizeof(double) * (n + 3));
}

static int set_state(wc_block *b, const void *buf, wc_error *err)
{
    (void)err;
    plant_block *k = (plant_block *)b;
    size_t n = (size_t)k->arm.n;
    const double *in = buf;
    memcpy(k->q, in, sizeof(double) * n);
    memcpy(k->qd, in + n, sizeof(double) * n);
    memcpy(k->u, in + 2 * n, sizeof(double) * (n + 3));
    outputs(k);
    return 0;
}

const wc_block_type wc_plant_type = {
    .kind = KIND, .timing = "continuous", .create = create, .destroy = wc_destroy_free,
    .reset = reset, .initialize = wc_initialize_nothing, .step = step, .state_size = state_size,
    .get_state = get_state, .set_state = set_state,
};
