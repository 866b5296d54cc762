/* C port of fmus/blocks.py EnvironmentBlock: the environment as a component of its own. Inputs
 * the tip pose x, y, phi and twist xd, yd, phid; outputs the wrench F_ext.x|y|phi it exerts on
 * the tip, computed from the inputs at the start of each step (sampled). State: its inputs
 * (EnvironmentBlock.LAYOUT, placed by wc_layout.h), which the shell saves and restores. */
#include "block.h"
#include "environment.h"
#include "wc_layout.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    wc_block base;
    wc_environment env;
    int exists;
    double u[6], y[3];      /* u: the inputs, which are the state */
} environment_block;

static const wc_shape shape = {.m = 3, .p = 3};   /* the planar task space */

static void compute(environment_block *e)
{
    if (!e->exists) {
        e->y[0] = e->y[1] = e->y[2] = 0.0;
        return;
    }
    wc_environment_wrench(&e->env, e->u + WC_ENVIRONMENT_IN_POSE(&shape),
                          e->u + WC_ENVIRONMENT_IN_TWIST(&shape), e->y);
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
    if (wc_environment_from(p, &e->env, &e->exists, err)) {
        free(e);
        return NULL;
    }
    wc_block *b = &e->base;
    b->type = &wc_environment_type;
    b->n_in = WC_ENVIRONMENT_N_IN(&shape);
    b->n_out = WC_ENVIRONMENT_N_OUT(&shape);
    b->u = e->u;
    b->n_groups = wc_environment_state_sizes(&shape, b->group_size, b->group_int);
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
    return e->u + (g == WC_ENVIRONMENT_S_POSE ? WC_ENVIRONMENT_ST_POSE(&shape)
                                              : WC_ENVIRONMENT_ST_TWIST(&shape));
}

const wc_block_type wc_environment_type = {
    .kind = "environment", .timing = "sampled", .create = create, .destroy = wc_destroy_free,
    .reset = reset, .initialize = initialize, .step = step, .state_slot = state_slot,
    .restored = restored,
};
