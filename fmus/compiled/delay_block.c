/* C port of fmus/blocks.py DelayBlock: a delay line of `delay_size` signals (sampled). After
 * its step k, output y[i] is the input u[i] it received at its step k - N, N = T_d/dt. At reset
 * the line is filled with the current inputs, which are also the outputs before the first step.
 * State (DelayBlock.LAYOUT, placed by wc_layout.h): the line oldest first, then y, then u;
 * the shell copies it, the ring turned to start at its oldest row first (settle). */
#include "block.h"
#include "parameters.h"
#include "wc_layout.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    wc_block base;
    int size;
    long N, head;
    double dt;
    wc_shape shape;
    double *line;   /* N rows of `size`, a ring starting at head */
    double *turn;   /* room for the line, to turn it (settle) */
} delay_block;

static void destroy(wc_block *b)
{
    delay_block *d = (delay_block *)b;
    if (!d) return;
    free(d->line);
    free(d->turn);
    free(b->u);
    free(b->y);
    free(d);
}

/* DelayBlock.reset(fill=self.u) */
static void reset(wc_block *b)
{
    delay_block *d = (delay_block *)b;
    size_t row = (size_t)d->size * sizeof(double);
    for (long k = 0; k < d->N; k++) memcpy(d->line + k * d->size, b->u, row);
    d->head = 0;
    memcpy(b->y, b->u, row);
}

static wc_block *create(const wc_params *p, wc_error *err)
{
    int size;
    double T_d, dt;
    if (wc_param_int(p, "delay_size", &size) || wc_param_real(p, "T_d", &T_d)
        || wc_param_real(p, "dt", &dt)) {
        wc_fail(err, "delay: parameters delay_size, T_d and dt expected");
        return NULL;
    }
    if (size < 1) {
        wc_fail(err, "delay: delay_size = %d, expected at least 1", size);
        return NULL;
    }
    long long N;
    if (wc_delay_samples(T_d, dt, &N, err)) return NULL;
    delay_block *d = calloc(1, sizeof *d);
    if (!d) return NULL;
    wc_block *b = &d->base;
    b->type = &wc_delay_type;
    d->shape = (wc_shape){.w = size, .N = (int)N};
    const wc_shape *s = &d->shape;
    b->n_in = WC_DELAY_N_IN(s);
    b->n_out = WC_DELAY_N_OUT(s);
    b->n_groups = wc_delay_state_sizes(s, b->group_size, b->group_int);
    d->size = size;
    d->N = N;
    d->dt = dt;
    b->u = calloc((size_t)size, sizeof(double));    /* start values 0 */
    b->y = calloc((size_t)size, sizeof(double));
    d->line = calloc((size_t)(N * size) + 1, sizeof(double));
    d->turn = calloc((size_t)(N * size) + 1, sizeof(double));
    if (!b->u || !b->y || !d->line || !d->turn) {
        destroy(b);
        wc_fail(err, "delay: out of memory for a line of %lld x %d", N, size);
        return NULL;
    }
    reset(b);
    return b;
}

static int initialize(wc_block *b, wc_error *err)
{
    (void)err;
    reset(b);   /* the line starts filled with the input's initial value */
    return 0;
}

static int step(wc_block *b, double h, wc_error *err)
{
    delay_block *d = (delay_block *)b;
    long long n;
    if (wc_samples_per_step(h, d->dt, "delay", &n, err)) return -1;
    size_t row = (size_t)d->size * sizeof(double);
    for (long long k = 0; k < n; k++) {
        if (d->N == 0) {
            memcpy(b->y, b->u, row);
            continue;
        }
        double *slot = d->line + d->head * d->size;
        memcpy(b->y, slot, row);
        memcpy(slot, b->u, row);
        d->head = (d->head + 1) % d->N;
    }
    return 0;
}

/* the ring turned to start at its oldest row (the declared state's order; the same line) */
static void settle(wc_block *b)
{
    delay_block *d = (delay_block *)b;
    if (d->head == 0) return;
    size_t row = (size_t)d->size, first = (size_t)(d->N - d->head) * row;
    memcpy(d->turn, d->line + d->head * d->size, first * sizeof(double));
    memcpy(d->turn + first, d->line, (size_t)d->head * row * sizeof(double));
    memcpy(d->line, d->turn, (size_t)d->N * row * sizeof(double));
    d->head = 0;
}

/* where each group of the declared state lives: the shell copies them (after settle) */
static double *state_slot(wc_block *b, int g)
{
    delay_block *d = (delay_block *)b;
    return g == WC_DELAY_S_LINE ? d->line : g == WC_DELAY_S_Y ? b->y : b->u;
}

/* a restored line is oldest first */
static void restored(wc_block *b) { ((delay_block *)b)->head = 0; }

const wc_block_type wc_delay_type = {
    .kind = "delay", .timing = "sampled", .create = create, .destroy = destroy, .reset = reset,
    .initialize = initialize, .step = step, .state_slot = state_slot, .restored = restored,
    .settle = settle,
};
