/* C port of fmus/blocks.py PlantBlock: the robot arm. Inputs tau[i] and the external tip
 * wrench F_ext.x|y|phi (world frame, held over the step); outputs q[i], qd[i], the tip pose
 * x, y, phi, its twist xd, yd, phid and the wrench F_env.x|y|phi of the environment evaluated
 * inside the plant. Continuous; a step of h is ceil(h/dt) RK4 steps with the torque and the
 * external wrench held. Its variables and its state (q, qd, then the held inputs tau, F_ext:
 * PlantBlock.LAYOUT) are placed by wc_layout.h; the state is the array x, which the shell
 * saves and restores, and the inputs u are its last slots. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "tip_wrench.h"
#include "wc_layout.h"

#define KIND "plant"

typedef struct {
    wc_block base;
    wc_robot robot;
    wc_arm arm;
    wc_environment env;
    int has_env;
    wc_shape shape;
    double *q, *qd;     /* slices of x */
    double x[3 * WC_MAX_LINKS + 3], y[2 * WC_MAX_LINKS + 9];
} plant_block;

/* PlantBlock.get_outputs: q + qd + pose + twist + wrench */
static void outputs(plant_block *k)
{
    const wc_shape *s = &k->shape;
    int n = k->arm.n;
    double *y = k->y;
    memcpy(y + WC_PLANT_OUT_Q(s), k->q, sizeof(double) * (size_t)n);
    memcpy(y + WC_PLANT_OUT_QD(s), k->qd, sizeof(double) * (size_t)n);
    double *pose = y + WC_PLANT_OUT_POSE(s), *twist = y + WC_PLANT_OUT_TWIST(s);
    double *wrench = y + WC_PLANT_OUT_F_ENV(s);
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
    memset(b->u, 0, sizeof(double) * (size_t)b->n_in);   /* the inputs' start values */
    outputs(k);
}

static void restored(wc_block *b) { outputs((plant_block *)b); }

/* where each group of the declared state lives (slices of x): the shell copies them */
static double *state_slot(wc_block *b, int g)
{
    plant_block *k = (plant_block *)b;
    const wc_shape *s = &k->shape;
    switch (g) {
    case WC_PLANT_S_Q: return k->x + WC_PLANT_ST_Q(s);
    case WC_PLANT_S_QD: return k->x + WC_PLANT_ST_QD(s);
    case WC_PLANT_S_TAU: return k->x + WC_PLANT_ST_TAU(s);
    default: return k->x + WC_PLANT_ST_F_EXT(s);     /* WC_PLANT_S_F_EXT */
    }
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
    k->shape = (wc_shape){.n = r->n, .m = 3, .p = 3};
    const wc_shape *s = &k->shape;
    b->type = &wc_plant_type;
    b->n_in = WC_PLANT_N_IN(s);
    b->n_out = WC_PLANT_N_OUT(s);
    b->n_groups = wc_plant_state_sizes(s, b->group_size, b->group_int);
    k->q = k->x + WC_PLANT_ST_Q(s);
    k->qd = k->x + WC_PLANT_ST_QD(s);
    b->u = k->x + WC_PLANT_ST_TAU(s);   /* the held inputs: tau, then F_ext (as the inputs) */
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
    const double *u = b->u, *held = u + WC_PLANT_IN_F_EXT(&k->shape);
    if (!k->has_env && !(held[0] != 0.0 || held[1] != 0.0 || held[2] != 0.0)) {
        for (long long i = 0; i < n; i++)   /* free space: the plain arm */
            wc_arm_rk4_step(&k->arm, k->q, k->qd, u, dt, k->q, k->qd);
    } else {
        const wc_environment *env = k->has_env ? &k->env : NULL;
        for (long long i = 0; i < n; i++)
            wc_rk4_step_with_wrench(&k->arm, k->q, k->qd, u, held, env, dt, k->q, k->qd);
    }
    outputs(k);
    return 0;
}

const wc_block_type wc_plant_type = {
    .kind = KIND, .timing = "continuous", .create = create, .destroy = wc_destroy_free,
    .reset = reset, .initialize = wc_initialize_nothing, .step = step, .state_slot = state_slot,
    .restored = restored,
};
