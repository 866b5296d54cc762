/* C port of controllers/network.py (NetworkChannel, _energy, _samples). */
#include "network.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "parameters.h"

/* _energy: dt |w|^2 / 2 (sender and receiver use this one formula) */
static double energy(double dt, int width, const double *w)
{
    double s = 0.0;
    for (int i = 0; i < width; i++) s += w[i] * w[i];
    return 0.5 * dt * s;
}

/* _samples: value/dt as a whole number, or the Python's refusal */
static int samples(const char *name, double value, double dt, long long *n, wc_error *err)
{
    double k, ratio;
    int whole = wc_whole_multiple(value, dt, &k, &ratio, err);
    if (whole < 0) return -1;
    if (!whole)
        return wc_fail(err, "network parameter '%s' = %g s is not a whole number of sample "
                       "periods dt = %g s (%s/dt = %.6g)", name, value, dt, name, ratio);
    *n = (long long)k;
    return 0;
}

/* _delays: nominal, jitter and bounds in whole samples (of the whole link, `hidden` of which
 * lie outside the channel) */
static int delays(wc_network *c, const wc_network_params *p, double T_d, wc_error *err)
{
    double dt = c->dt;
    long long link, least = c->hidden + 1;
    if (wc_delay_samples(T_d, dt, &link, err)) return -1;
    if (link < least) {
        char added[80] = "";
        if (c->hidden) snprintf(added, sizeof added, ", and the stepping scheme adds %lld",
                                c->hidden);
        return wc_fail(err, "network parameter 'T_d' = %g s: expected at least %lld sample "
                       "period(s) dt = %g s (a packet arrives at the earliest one sample after "
                       "it is sent%s)", T_d, least, dt, added);
    }
    c->link = link;
    c->N = link - c->hidden;              /* samples the channel itself holds a packet */
    if (samples("jitter", p->jitter, dt, &c->J, err)) return -1;
    c->n_min = least;
    if (p->delay_min && samples("delay_min", p->delay_min, dt, &c->n_min, err)) return -1;
    c->n_max = link + c->J;
    if (p->delay_max && samples("delay_max", p->delay_max, dt, &c->n_max, err)) return -1;
    if (c->n_min < least) {
        char added[80] = "";
        if (c->hidden) snprintf(added, sizeof added, " (the stepping scheme adds %lld to every "
                                "packet)", c->hidden);
        return wc_fail(err, "network parameter 'delay_min' = %g s: expected at least %lld "
                       "sample period(s) dt = %g s%s", p->delay_min, least, dt, added);
    }
    if (!(c->n_min <= link && link <= c->n_max)) {
        int high = link > c->n_max;
        return wc_fail(err, "network parameter '%s' = %g s: expected delay_min <= T_d <= "
                       "delay_max, with T_d = %g s (%g <= %g <= %g s)",
                       high ? "delay_max" : "delay_min", high ? p->delay_max : p->delay_min,
                       T_d, (double)c->n_min * dt, T_d, (double)c->n_max * dt);
    }
    return 0;
}

int wc_network_init(wc_network *c, double dt, double T_d, int width, const double *w0,
                    const wc_network_params *p, const long long *trace, int n_trace,
                    long long hidden, wc_error *err)
{
    memset(c, 0, sizeof *c);
    c->dt = dt;
    c->hidden = hidden;
    if (delays(c, p, T_d, err)) return -1;
    /* _losses */
    if (p->loss > 0.0 && p->p_gb > 0.0)
        return wc_fail(err, "network parameters 'loss' = %g and 'p_gb' = %g: expected one loss "
                       "model, Bernoulli (loss > 0) or Gilbert-Elliott (p_gb > 0), not both",
                       p->loss, p->p_gb);
    c->loss = p->loss;
    c->p_gb = p->p_gb;
    c->p_bg = p->p_bg;
    c->hold = p->hold;
    c->passive = p->passive;
    c->seed = p->seed;
    wc_pyrandom_seed(&c->rng, (uint64_t)p->seed);
    /* _trace */
    if (trace) {
        if (c->J)
            return wc_fail(err, "network parameter 'jitter' = %g s: expected 0 with a delay "
                           "trace (the trace gives every packet's delay)", p->jitter);
        if (n_trace < 1)
            return wc_fail(err, "network delay trace: expected whole numbers of samples >= 1, "
                           "got 'an empty trace'");
        for (int i = 0; i < n_trace; i++)
            if (trace[i] < 1)
                return wc_fail(err, "network delay trace: expected whole numbers of samples "
                               ">= 1, got %lld", trace[i]);
        c->trace = malloc(sizeof(long long) * (size_t)n_trace);
        if (!c->trace) return wc_fail(err, "network: out of memory");
        memcpy(c->trace, trace, sizeof(long long) * (size_t)n_trace);
        c->n_trace = n_trace;
    }
    if (width < 1)
        return wc_fail(err, "network initial wave 'w0': expected at least one value");
    c->width = width;
    /* every packet in flight arrives within D = n_max - hidden samples (N <= D) */
    long long D = c->n_max - c->hidden;
    if (D + 2 > 100000000LL) return wc_fail(err, "network: a delay of %lld samples is too long", D);
    c->slots = (int)D + 1;
    c->cap = (int)D + 2;
    c->last_value = calloc((size_t)width, sizeof(double));
    c->head = malloc(sizeof(int) * (size_t)c->slots);
    c->next = malloc(sizeof(int) * (size_t)c->cap);
    c->index = malloc(sizeof(long long) * (size_t)c->cap);
    c->S = malloc(sizeof(double) * (size_t)c->cap);
    c->wave = malloc(sizeof(double) * (size_t)c->cap * (size_t)width);
    if (!c->last_value || !c->head || !c->next || !c->index || !c->S || !c->wave)
        return wc_fail(err, "network: out of memory for %d packets in flight", c->cap);
    for (int s = 0; s < c->slots; s++) c->head[s] = -1;
    for (int i = 0; i < c->cap; i++) c->next[i] = i + 1 < c->cap ? i + 1 : -1;
    c->free_head = 0;
    /* the start: N packets sent before sample 0, arriving at samples 0 .. N-1 */
    double e0 = energy(dt, width, w0);
    for (long long i = -c->N; i < 0; i++) {
        c->sent += e0;
        int slot = c->free_head;
        c->free_head = c->next[slot];
        c->index[slot] = i;
        c->S[slot] = c->sent;
        memcpy(c->wave + (size_t)slot * (size_t)width, w0, sizeof(double) * (size_t)width);
        long long arrival = i + c->N;
        c->next[slot] = c->head[arrival % c->slots];
        c->head[arrival % c->slots] = slot;
    }
    c->last_index = -c->N - 1;
    memcpy(c->last_value, w0, sizeof(double) * (size_t)width);
    return 0;
}

void wc_network_free(wc_network *c)
{
    free(c->trace);
    free(c->last_value);
    free(c->head);
    free(c->next);
    free(c->index);
    free(c->S);
    free(c->wave);
    memset(c, 0, sizeof *c);
}

/* _delay: samples packet k spends in the channel (its link delay less the hidden part) */
static long long delay_of(wc_network *c, long long k)
{
    long long n;
    if (c->trace)
        n = c->trace[k % c->n_trace];
    else if (c->J)
        n = c->link + wc_pyrandom_randint(&c->rng, -c->J, c->J);
    else
        return c->N;
    if (n < c->n_min) n = c->n_min;
    if (n > c->n_max) n = c->n_max;
    return n - c->hidden;
}

/* _lost: Gilbert-Elliott when p_gb > 0 (one transition per packet, starting good), else
 * Bernoulli when loss > 0 */
static int lost(wc_network *c)
{
    if (c->p_gb > 0.0) {
        if (c->bad) {
            if (wc_pyrandom_random(&c->rng) < c->p_bg) c->bad = 0;
        } else if (wc_pyrandom_random(&c->rng) < c->p_gb)
            c->bad = 1;
        return c->bad;
    }
    return c->loss > 0.0 && wc_pyrandom_random(&c->rng) < c->loss;
}

void wc_network_step(wc_network *c, const double *w, double *out)
{
    long long k = c->k;
    double dt = c->dt;
    int width = c->width;
    size_t row = sizeof(double) * (size_t)width;
    /* receive: the newest arrival wins, older ones (and any older than the last used) drop;
     * the order within a sample's arrivals changes nothing (a maximum, and a count) */
    int slot = (int)(k % c->slots), newest = -1, n_arrived = 0;
    for (int i = c->head[slot]; i >= 0; i = c->next[i]) {
        n_arrived++;
        if (c->S[i] > c->heard) c->heard = c->S[i];
        if (c->index[i] > c->last_index && (newest < 0 || c->index[i] > c->index[newest]))
            newest = i;
    }
    c->n_dropped += n_arrived - (newest >= 0);
    if (newest >= 0) {
        c->last_index = c->index[newest];
        memcpy(c->last_value, c->wave + (size_t)newest * (size_t)width, row);
        memcpy(out, c->last_value, row);
        c->n_used++;
    } else {
        c->n_empty++;
        if (c->hold)
            memcpy(out, c->last_value, row);
        else
            memset(out, 0, row);
    }
    /* the slot's packets back to the free list */
    for (int i = c->head[slot], nxt; i >= 0; i = nxt) {
        nxt = c->next[i];
        c->next[i] = c->free_head;
        c->free_head = i;
    }
    c->head[slot] = -1;
    double e = energy(dt, width, out);
    c->raw_received += e;
    if (c->passive && !(c->received + e <= c->heard + WC_PASSIVITY_GUARD * c->heard)) {
        double left = c->heard - c->received;
        if (left > 0.0 && e > 0.0) {
            double scale = sqrt(left / e);   /* |w'| = sqrt(2 left / dt) = |w| sqrt(left / e) */
            for (int i = 0; i < width; i++) out[i] = out[i] * scale;
        } else
            memset(out, 0, row);
        double e_clipped = energy(dt, width, out);
        c->removed += e - e_clipped;
        e = e_clipped;
        c->n_clipped++;
    }
    c->received += e;
    /* send packet k */
    c->sent += energy(dt, width, w);
    c->n_sent++;
    long long delay = delay_of(c, k);
    if (lost(c))
        c->n_lost++;
    else {
        int p = c->free_head;        /* never -1: at most cap - 1 packets are in flight here */
        c->free_head = c->next[p];
        c->index[p] = k;
        c->S[p] = c->sent;
        memcpy(c->wave + (size_t)p * (size_t)width, w, row);
        int to = (int)((k + delay) % c->slots);
        c->next[p] = c->head[to];
        c->head[to] = p;
    }
    if (c->raw_received - c->sent > c->generated_peak)
        c->generated_peak = c->raw_received - c->sent;
    c->k = k + 1;
}

double wc_network_in_transit(const wc_network *c) { return c->sent - c->received; }

/* ---- state: the scalars, the generator, the last wave and the whole packet pool --------- */

#define FIELDS(X)                                                                               \
    X(rng) X(k) X(last_index) X(bad) X(sent) X(received) X(raw_received) X(heard) X(removed)   \
    X(generated_peak) X(n_sent) X(n_lost) X(n_used) X(n_dropped) X(n_empty) X(n_clipped)       \
    X(free_head)
#define SIZE_OF(f) +sizeof(((wc_network *)0)->f)

static size_t arrays(const wc_network *c, void **where, size_t *sizes)
{
    size_t w = (size_t)c->width, cap = (size_t)c->cap;
    void *p[] = {c->last_value, c->head, c->next, c->index, c->S, c->wave};
    size_t s[] = {w * sizeof(double), (size_t)c->slots * sizeof(int), cap * sizeof(int),
                  cap * sizeof(long long), cap * sizeof(double), cap * w * sizeof(double)};
    size_t total = 0;
    for (int i = 0; i < 6; i++) {
        if (where) where[i] = p[i];
        if (sizes) sizes[i] = s[i];
        total += s[i];
    }
    return total;
}

size_t wc_network_state_size(const wc_network *c) { return 0 FIELDS(SIZE_OF) + arrays(c, 0, 0); }

void wc_network_get_state(const wc_network *c, unsigned char *buf)
{
#define PUT(f)                                                                                  \
    memcpy(buf, &c->f, sizeof c->f);                                                            \
    buf += sizeof c->f;
    FIELDS(PUT)
#undef PUT
    void *where[6];
    size_t sizes[6];
    arrays(c, where, sizes);
    for (int i = 0; i < 6; i++) {
        memcpy(buf, where[i], sizes[i]);
        buf += sizes[i];
    }
}

void wc_network_set_state(wc_network *c, const unsigned char *buf)
{
#define TAKE(f)                                                                                 \
    memcpy(&c->f, buf, sizeof c->f);                                                            \
    buf += sizeof c->f;
    FIELDS(TAKE)
#undef TAKE
    void *where[6];
    size_t sizes[6];
    arrays(c, where, sizes);
    for (int i = 0; i < 6; i++) {
        memcpy(where[i], buf, sizes[i]);
        buf += sizes[i];
    }
}
