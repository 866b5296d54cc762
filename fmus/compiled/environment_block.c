/* C port of fmus/blocks.py EnvironmentBlock: the environment as a component of its own. Inputs
 * the tip pose (x, y, phi; a spatial robot's x, y, z, R11..R33) and twist (xd, yd, phid; xd,
 * yd, zd, wx, wy, wz); outputs the wrench F_ext (x|y|phi; x|y|z|rx|ry|rz) it exerts on the
 * tip, computed from the inputs at the start of each step (sampled). A spatial robot's (the
 * string parameter `robot` given and not empty, as is_spatial): a 3-D wall, the wrench of 6.
 * State: its inputs (EnvironmentBlock.LAYOUT, placed by wc_layout.h), which the shell saves
 * and restores. */
#include "block.h"
#include "environment.h"
#include "wc_layout.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    wc_block base;
    wc_environment env;
    int exists;
    wc_shape shape;         /* the task space: planar (m 3, p 3) or spatial (m 6, p 12) */
    double u[18], y[6];     /* u: the inputs, which are the state */
} environment_block;

static void compute(environment_block *e)
{
    if (!e->exists) {
        for (int i = 0; i < e->shape.m; i++) e->y[i] = 0.0;
        return;
    }
    wc_environment_wrench(&e->env, e->u + WC_ENVIRONMENT_IN_POSE(&e->shape),
                          e->u + WC_ENVIRONMENT_IN_TWIST(&e->shape), e->y);
}

static void reset(wc_block *b)
{
    environment_block *e = (environment_block *)b;
    memset(e->u, 0, sizeof e->u);   /* the inputs' start values */
    compute(e);
}

static wc_block *create(const wc_params *p, wc_error *err)
{
    environment_block *e = calloc(1, sizeof *e);
    if (!e) {
        wc_fail(err, "environment: out of memory");
        return NULL;
    }
    int spatial = wc_is_spatial(p);
    if (wc_environment_from(p, spatial, &e->env, &e->exists, err)) {
        free(e);
        return NULL;
    }
    e->shape = spatial ? (wc_shape){.m = 6, .p = 12} : (wc_shape){.m = 3, .p = 3};
    const wc_shape *shape = &e->shape;
    wc_block *b = &e->base;
    b->type = &wc_environment_type;
    b->n_in = WC_ENVIRONMENT_N_IN(shape);
    b->n_out = WC_ENVIRONMENT_N_OUT(shape);
    b->u = e->u;
    b->n_groups = wc_environment_state_sizes(shape, b->group_size, b->group_int);
    b->y = e->y;
    reset(b);
    return b;
}

static int initialize(wc_block *b, wc_error *err)
{
    (void)err;
    compute((environment_block *)b);
    return 0;
}

static int step(wc_block *b, double h, wc_error *err)
{
    (void)h, (void)err;
    compute((environment_block *)b);
    return 0;
}

static void restored(wc_block *b) { compute((environment_block *)b); }

/* where each group of the declared state lives (its inputs): the shell copies them */
static double *state_slot(wc_block *b, int g)
{
    environment_block *e = (environment_block *)b;
    return e->u + (g == WC_ENVIRONMENT_S_POSE ? WC_ENVIRONMENT_ST_POSE(&e->shape)
                                              : WC_ENVIRONMENT_ST_TWIST(&e->shape));
}

const wc_block_type wc_environment_type = {
    .kind = "environment", .timing = "sampled", .create = create, .destroy = wc_destroy_free,
    .reset = reset, .initialize = initialize, .step = step, .state_slot = state_slot,
    .restored = restored,
};
