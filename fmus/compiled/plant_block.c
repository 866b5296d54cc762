/* C port of fmus/blocks.py PlantBlock: the robot (the planar arm or a spatial robot: robot.h).
 * Inputs tau[i] and the external tip wrench F_ext (world frame, held over the step: the planar
 * F_ext.x|y|phi, a spatial robot's force and moment F_ext.x|y|z|rx|ry|rz); outputs q[i],
 * qd[i], the tip pose (x, y, phi; or x, y, z, R11..R33), its twist (xd, yd, phid; or xd, yd,
 * zd, wx, wy, wz) and the wrench F_env of the environment evaluated inside the plant.
 * Continuous; a step of h is ceil(h/dt) RK4 steps with the torque and the external wrench
 * held. Its variables and its state (q, qd, then the held inputs tau, F_ext: PlantBlock.LAYOUT)
 * are placed by wc_layout.h; the state is the array x, which the shell saves and restores, and
 * the inputs u are its last slots. A MuJoCo warning during a step fails it (its message). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "robot.h"
#include "wc_layout.h"

#define KIND "plant"

typedef struct {
    wc_block base;
    wc_robot robot;
    wc_robot_model arm;
    wc_environment env;
    int has_env;
    wc_shape shape;
    double *q, *qd;     /* slices of x */
    double x[3 * WC_MAX_LINKS + WC_MAX_TASK];
    double y[2 * WC_MAX_LINKS + WC_MAX_POSE + 2 * WC_MAX_TASK];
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
    wc_robot_pose_and_twist(&k->arm, k->q, k->qd, pose, twist);
    if (k->has_env)
        wc_environment_wrench(&k->env, pose, twist, wrench);
    else
        for (int i = 0; i < k->arm.m; i++) wrench[i] = 0.0;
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

static void destroy(wc_block *b)
{
    plant_block *k = (plant_block *)b;
    if (!k) return;
    wc_robot_model_free(&k->arm);
    free(k);
}

static wc_block *create_in(const wc_params *p, const char *resources, wc_error *err)
{
    plant_block *k = calloc(1, sizeof *k);
    if (!k) {
        wc_fail(err, KIND ": out of memory");
        return NULL;
    }
    wc_robot *r = &k->robot;
    if (wc_read_robot(p, KIND, resources, WC_ROBOT_FOR_PLANT, r, &k->arm, err)) {
        free(k);
        return NULL;
    }
    if (wc_environment_from(p, r->spatial, &k->env, &k->has_env, err)) {
        destroy(&k->base);
        return NULL;
    }
    wc_block *b = &k->base;
    k->shape = (wc_shape){.n = r->n, .m = k->arm.m, .p = k->arm.p};
    const wc_shape *s = &k->shape;
    b->type = &wc_plant_type;
    b->n_in = WC_PLANT_N_IN(s);
    b->n_out = WC_PLANT_N_OUT(s);
    b->n_groups = wc_plant_state_sizes(s, b->group_size, b->group_int);
    k->q = k->x + WC_PLANT_ST_Q(s);
    k->qd = k->x + WC_PLANT_ST_QD(s);
    b->u = k->x + WC_PLANT_ST_TAU(s);   /* the held inputs: tau, then F_ext (as the inputs) */
    b->y = k->y;
    wc_robot_clear(&k->arm);
    reset(b);
    if (wc_robot_check(&k->arm, KIND, err)) {
        destroy(b);
        return NULL;
    }
    return b;
}

static wc_block *create(const wc_params *p, wc_error *err) { return create_in(p, NULL, err); }

static wc_block *create_hosted(const wc_params *p, const wc_host *host, wc_error *err)
{
    return create_in(p, host ? host->resources : NULL, err);
}

static int step(wc_block *b, double h, wc_error *err)
{
    plant_block *k = (plant_block *)b;
    double steps = ceil(h / k->robot.dt - 1e-9);
    long long n = steps > 1.0 ? (long long)steps : 1;
    double dt = h / (double)n;
    const double *u = b->u, *held = u + WC_PLANT_IN_F_EXT(&k->shape);
    int any = 0;
    for (int i = 0; i < k->arm.m; i++)
        if (held[i] != 0.0) any = 1;
    wc_robot_clear(&k->arm);
    if (!k->has_env && !any) {
        for (long long i = 0; i < n; i++)   /* free space: the plain robot */
            wc_robot_rk4_step(&k->arm, k->q, k->qd, u, dt, k->q, k->qd);
    } else {
        const wc_environment *env = k->has_env ? &k->env : NULL;
        for (long long i = 0; i < n; i++)
            wc_rk4_step_with_wrench(&k->arm, k->q, k->qd, u, held, env, dt, k->q, k->qd);
    }
    outputs(k);
    return wc_robot_check(&k->arm, KIND, err);
}

const wc_block_type wc_plant_type = {
    .kind = KIND, .timing = "continuous", .create = create, .destroy = destroy,
    .reset = reset, .initialize = wc_initialize_nothing, .step = step, .state_slot = state_slot,
    .restored = restored, .create_hosted = create_hosted,
};
