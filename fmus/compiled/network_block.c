/* C port of fmus/network_block.py: NetworkBlock (one direction of the link for `size` signals,
 * one packet per sample) and read_delay_trace.
 *
 * Inputs u[1..size], outputs y[1..size] then the monitors E_sent, E_received, E_removed,
 * E_generated, n_lost. Parameters: those of NetworkBlock.parameters, with the structure's
 * network_size (the number of signals). State: the declared groups (fmus/network_block.py
 * LAYOUT): the channel's (network.c wc_network_save), then y, then u; the shell copies them
 * from `st`, filled before (settle) and read after (take).
 */
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "network.h"
#include "parameters.h"
#include "wc_layout.h"

#define KIND "network"

typedef struct {
    wc_block base;
    int size;
    double dt, T_d;
    wc_network_params params;
    long long hidden, *trace;
    int n_trace;
    wc_network channel;
    wc_name *names;
    wc_shape shape;                 /* w = size, P = the channel's capacity */
    double *st;                     /* the declared state, WC_NETWORK_N_ST(&shape) */
    int at[WC_NETWORK_S_COUNT];     /* where each group starts in st */
} network_block;

/* the blanks around a delay: C's isspace (in the "C" locale) less the line end */
static int is_blank(int c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

static int is_digit(int c) { return c >= '0' && c <= '9'; }

/* a delay as fmus/network_block.py's _DELAY defines it: [+-] (digits [. [digits]] | . digits)
 * [(e|E) [+-] digits], the whole text */
static int is_delay(const char *t)
{
    if (*t == '+' || *t == '-') t++;
    int before = 0, after = 0;
    while (is_digit(*t)) t++, before++;
    if (*t == '.')
        for (t++; is_digit(*t); t++) after++;
    if (!before && !after) return 0;
    if (*t == 'e' || *t == 'E') {
        t++;
        if (*t == '+' || *t == '-') t++;
        if (!is_digit(*t)) return 0;
        while (is_digit(*t)) t++;
    }
    return *t == '\0';
}

/* read_delay_trace(path, dt): per-packet delays in whole samples of dt, the file's format as
 * fmus/network_block.py defines it (lines end at \n; '#' comments; blanks around; one decimal
 * number of seconds per line) */
static int read_delay_trace(const char *path, double dt, long long **trace, int *n_trace,
                            wc_error *err)
{
#define BAD(...)                                                                                \
    do {                                                                                        \
        char why[800];                                                                          \
        snprintf(why, sizeof why, __VA_ARGS__);                                                 \
        wc_fail(err, "network parameter 'delay_trace' = '%s': %s", path, why);                  \
        goto fail;                                                                              \
    } while (0)
    char *text = NULL;
    long long *out = NULL;
    int count = 0, cap = 0;
    FILE *f = fopen(path, "rb");
    if (!f) BAD("cannot be read (%s)", strerror(errno));
    size_t size = 0, got;
    char chunk[4096];
    while ((got = fread(chunk, 1, sizeof chunk, f)) > 0) {
        char *grown = realloc(text, size + got + 1);
        if (!grown) {
            fclose(f);
            BAD("cannot be read (out of memory)");
        }
        text = grown;
        memcpy(text + size, chunk, got);
        size += got;
    }
    int failed = ferror(f) ? errno : 0;
    fclose(f);
    if (failed) BAD("cannot be read (%s)", strerror(failed));
    if (!text) text = calloc(1, 1);
    if (!text) BAD("cannot be read (out of memory)");
    text[size] = '\0';
    int number = 0;
    for (char *line = text, *end = text + size; line;) {
        char *stop = memchr(line, '\n', (size_t)(end - line)), *after = stop ? stop + 1 : NULL;
        if (!stop) stop = end;
        char *hash = memchr(line, '#', (size_t)(stop - line));      /* a comment from # on */
        if (hash) stop = hash;
        /* a NUL byte before it is no blank nor part of a number: the line is no delay */
        int nul = memchr(line, '\0', (size_t)(stop - line)) != NULL;
        *stop = '\0';
        number++;
        while (is_blank((unsigned char)*line)) line++;
        char *e = line + strlen(line);
        while (e > line && is_blank((unsigned char)e[-1])) *--e = '\0';
        if (*line || nul) {
            double value, n, ratio;
            if (nul || !is_delay(line)) BAD("line %d: '%s' is not a delay in s", number, line);
            value = strtod(line, NULL);
            if (!wc_whole_multiple(value, dt, &n, &ratio) || n < 1)
                BAD("line %d: %g s is not a whole number >= 1 of sample periods dt = %g s (%.6g)",
                    number, value, dt, ratio);
            if (count == cap) {
                cap = cap ? 2 * cap : 64;
                long long *grown = realloc(out, sizeof(long long) * (size_t)cap);
                if (!grown) BAD("cannot be read (out of memory)");
                out = grown;
            }
            out[count++] = n < 9e18 ? (long long)n : LLONG_MAX;   /* clipped to delay_max later */
        }
        line = after;
    }
    if (!count) BAD("holds no delay");
#undef BAD
    free(text);
    *trace = out;
    *n_trace = count;
    return 0;
fail:
    free(text);
    free(out);
    return -1;
}

/* NetworkBlock.reset(fill): a new channel whose line is filled with `fill` */
static int restart(network_block *k, const double *fill, wc_error *err)
{
    wc_network_free(&k->channel);
    if (wc_network_init(&k->channel, k->dt, k->T_d, k->size, fill, &k->params, k->trace,
                        k->n_trace, k->hidden, err))
        return -1;
    memmove(k->base.y, fill, sizeof(double) * (size_t)k->size);
    return 0;
}

static void monitors(network_block *k)
{
    const wc_network *c = &k->channel;
    double *m = k->base.y + k->size, generated = c->raw_received - c->sent;
    m[0] = c->sent;
    m[1] = c->received;
    m[2] = c->removed;
    m[3] = generated > 0.0 ? generated : 0.0;     /* max(0.0, raw_received - sent) */
    m[4] = (double)c->n_lost;
}

static void destroy(wc_block *b)
{
    network_block *k = (network_block *)b;
    wc_network_free(&k->channel);
    free(k->trace);
    free(k->names);
    free(k->st);
    free(b->u);
    free(b->y);
    free(k);
}

/* a choice of two, in the declaration's order: *out = 1 for the first */
static int choice(const wc_params *p, const char *name, const char *yes, const char *no,
                  int *out, wc_error *err)
{
    const char *s = wc_need_string(p, KIND, name, err);
    if (!s) return -1;
    if (strcmp(s, yes) && strcmp(s, no))     /* the shell checks the choices: not reached */
        return wc_fail(err, "network parameter '%s' = '%s': expected one of '%s', '%s'", name, s,
                       yes, no);
    *out = strcmp(s, yes) == 0;
    return 0;
}

static wc_block *create(const wc_params *p, wc_error *err)
{
    network_block *k = calloc(1, sizeof *k);
    if (!k) {
        wc_fail(err, KIND ": out of memory");
        return NULL;
    }
    wc_block *b = &k->base;
    wc_network_params *np = &k->params;
    int seed, hidden;
    const char *trace;
    if (wc_need_int(p, KIND, "network_size", &k->size, err)
        || wc_need_real(p, KIND, "dt", &k->dt, err) || wc_need_real(p, KIND, "T_d", &k->T_d, err)
        || wc_need_real(p, KIND, "jitter", &np->jitter, err)
        || wc_need_real(p, KIND, "delay_min", &np->delay_min, err)
        || wc_need_real(p, KIND, "delay_max", &np->delay_max, err)
        || wc_need_real(p, KIND, "queue_fill", &np->queue_fill, err)
        || wc_need_real(p, KIND, "loss", &np->loss, err)
        || wc_need_real(p, KIND, "p_gb", &np->p_gb, err)
        || wc_need_real(p, KIND, "p_bg", &np->p_bg, err)
        || choice(p, "loss_policy", "hold", "zero", &np->hold, err)
        || choice(p, "passivity", "on", "off", &np->passive, err)
        || wc_need_int(p, KIND, "seed", &seed, err)
        || wc_need_int(p, KIND, "latency_added", &hidden, err)
        || !(trace = wc_need_string(p, KIND, "delay_trace", err)))
        goto fail;
    if (k->size < 1) {
        wc_fail(err, KIND ": network_size = %d, expected at least 1 signal", k->size);
        goto fail;
    }
    np->seed = seed;
    k->hidden = hidden;
    if (*trace && read_delay_trace(trace, k->dt, &k->trace, &k->n_trace, err)) goto fail;
    b->type = &wc_network_type;
    b->n_in = k->size;
    b->n_out = k->size + 5;
    b->u = calloc((size_t)b->n_in, sizeof(double));      /* start values 0 */
    b->y = calloc((size_t)b->n_out, sizeof(double));
    k->names = calloc((size_t)k->size, sizeof(wc_name));
    if (!b->u || !b->y || !k->names) {
        wc_fail(err, KIND ": out of memory");
        goto fail;
    }
    for (int i = 0; i < k->size; i++) snprintf(k->names[i], WC_NAME_MAX, "u[%d]", i + 1);
    if (restart(k, b->u, err)) goto fail;
    k->shape.w = k->size;
    k->shape.P = wc_network_capacity(&k->channel);
    b->n_groups = wc_network_state_sizes(&k->shape, b->group_size, b->group_int);
    for (int g = 0, at = 0; g < b->n_groups; g++) {
        k->at[g] = at;
        at += b->group_size[g];
    }
    k->st = calloc((size_t)WC_NETWORK_N_ST(&k->shape), sizeof(double));
    if (!k->st) {
        wc_fail(err, KIND ": out of memory for a state of %d packets", k->shape.P);
        goto fail;
    }
    monitors(k);
    return b;
fail:
    destroy(b);
    return NULL;
}

static void reset(wc_block *b)
{
    network_block *k = (network_block *)b;
    wc_error ignored;
    restart(k, b->u, &ignored);      /* as at create (the same parameters): it cannot fail */
    monitors(k);
}

static int initialize(wc_block *b, wc_error *err)
{
    network_block *k = (network_block *)b;
    if (restart(k, b->u, err)) return -1;    /* the line starts filled with the inputs */
    monitors(k);
    return 0;
}

static int step(wc_block *b, double h, wc_error *err)
{
    network_block *k = (network_block *)b;
    long long n;
    if (wc_check_inputs(KIND, b->n_in, b->u, k->names, err)
        || wc_samples_per_step(h, k->dt, KIND, &n, err))
        return -1;
    for (long long i = 0; i < n; i++) wc_network_step(&k->channel, b->u, b->y);
    monitors(k);
    return 0;
}

/* the declared state lives in st: filled from the channel, y and u before the shell copies it */
static void settle(wc_block *b)
{
    network_block *k = (network_block *)b;
    size_t row = sizeof(double) * (size_t)k->size;
    wc_network_save(&k->channel, k->st);
    memcpy(k->st + WC_NETWORK_ST_Y(&k->shape), b->y, row);
    memcpy(k->st + WC_NETWORK_ST_U(&k->shape), b->u, row);
}

static double *state_slot(wc_block *b, int g)
{
    network_block *k = (network_block *)b;
    return k->st + k->at[g];
}

/* after the shell wrote st: the channel checks and takes its part, then y and u */
static int take(wc_block *b, wc_error *err)
{
    network_block *k = (network_block *)b;
    size_t row = sizeof(double) * (size_t)k->size;
    if (wc_network_load(&k->channel, k->st, err)) return -1;
    memcpy(b->y, k->st + WC_NETWORK_ST_Y(&k->shape), row);
    memcpy(b->u, k->st + WC_NETWORK_ST_U(&k->shape), row);
    monitors(k);
    return 0;
}

const wc_block_type wc_network_type = {
    .kind = "network", .timing = "sampled", .create = create, .destroy = destroy,
    .reset = reset, .initialize = initialize, .step = step, .state_slot = state_slot,
    .settle = settle, .take = take,
};
