/* C port of fmus/blocks.py DelayBlock: a delay line of `delay_size` signals (sampled). After
 * its step k, output y[i] is the input u[i] it received at its step k - N, N = T_d/dt. At reset
 * the line is filled with the current inputs, which are also the outputs before the first step.
 * State (DelayBlock.get_state): the line oldest first, then y, then u. */
#include "block.h"
#include "parameters.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    wc_block base;
    int size;
    long N, head;
    double dt;
    double *line;   /* N rows of `size`, a ring starting at head */
} delay_block;

static void destroy(wc_block *b)
{
    delay_block *d = (delay_block *)b;
    if (!d) return;
    free(d->line);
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
    b->n_in = b->n_out = size;
    d->size = size;
    d->N = N;
    d->dt = dt;
    b->u = calloc((size_t)size, sizeof(double));    /* start values 0 */
    b->y = calloc((size_t)size, sizeof(double));
    d->line = calloc((size_t)(N * size) + 1, sizeof(double));
    if (!b->u || !b->y || !d->line) {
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

static size_t state_size(const wc_block *b)
{
    const delay_block *d = (const delay_block *)b;
    return (size_t)(d->N + 2) * (size_t)d->size * sizeof(double);
}

/* the line oldest first (no ring index: every entry is a plain signal value), y, u */
static void get_state(const wc_block *b, void *buf)
{
    const delay_block *d = (const delay_block *)b;
    double *out = buf;
    size_t row = (size_t)d->size;
    for (long k = 0; k < d->N; k++)
        memcpy(out + k * row, d->line + ((d->head + k) % d->N) * row, row * sizeof(double));
    memcpy(out + d->N * row, b->y, row * sizeof(double));
    memcpy(out + (d->N + 1) * row, b->u, row * sizeof(double));
}

static int set_state(wc_block *b, const void *buf, wc_error *err)
{
    (void)err;
    delay_block *d = (delay_block *)b;
    const double *in = buf;
    size_t row = (size_t)d->size;
    memcpy(d->line, in, (size_t)d->N * row * sizeof(double));
    d->head = 0;
    memcpy(b->y, in + d->N * row, row * sizeof(double));
    memcpy(b->u, in + (d->N + 1) * row, row * sizeof(double));
    return 0;
}

const wc_block_type wc_delay_type = {
    .kind = "delay", .timing = "sampled", .create = create, .destroy = destroy, .reset = reset,
    .initialize = initialize, .step = step, .state_size = state_size, .get_state = get_state,
    .set_state = set_state,
};
