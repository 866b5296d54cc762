/* C port of fmus/blocks.py EnvironmentBlock: the environment as a component of its own. Inputs
 * the tip pose x, y, phi and twist xd, yd, phid; outputs the wrench F_ext.x|y|phi it exerts on
 * the tip, computed from the inputs at the start of each step (sampled). State: its inputs. */
#include "block.h"
#include "environment.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    wc_block base;
    wc_environment env;
    int exists;
    double u[6], y[3];
} environment_block;

static void compute(environment_block *e)
{
    if (!e->exists) {
        e->y[0] = e->y[1] = e->y[2] = 0.0;
        return;
    }
    wc_environment_wrench(&e->env, e->u, e->u + 3, e->y);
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
    b->n_in = 6;
    b->n_out = 3;
    b->u = e->u;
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

static size_t state_size(const wc_block *b)
{
    (void)b;
    return 6 * sizeof(double);
}

static void get_state(const wc_block *b, void *buf)
{
    memcpy(buf, ((const environment_block *)b)->u, 6 * sizeof(double));
}

static int set_state(wc_block *b, const void *buf, wc_error *err)
{
    (void)err;
    environment_block *e = (environment_block *)b;
    memcpy(e->u, buf, 6 * sizeof(double));
    compute(e);
    return 0;
}

const wc_block_type wc_environment_type = {
    .kind = "environment", .timing = "sampled", .create = create, .destroy = wc_destroy_free,
    .reset = reset, .initialize = initialize, .step = step, .state_size = state_size,
    .get_state = get_state, .set_state = set_state,
};
