/* C port of controllers/network.py (NetworkChannel, _energy, _samples). */
#include "network.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "parameters.h"
#include "wc_layout.h"

/* _energy: dt |w|^2 / 2 (sender and receiver use this one formula) */
static double energy(double dt, int width, const double *w)
{
    double s = 0.0;
    for (int i = 0; i < width; i++) s += w[i] * w[i];
    return 0.5 * dt * s;
}

/* _samples: value/dt as a whole number, or the refusal naming the parameter */
static int samples(const char *name, double value, double dt, long long *n, wc_error *err)
{
    double k, ratio;
    if (!wc_whole_multiple(value, dt, &k, &ratio))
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
    c->fill = p->queue_fill;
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
    /* the congestion sawtooth: packets per cycle from delay_min to delay_max */
    c->cycle = c->fill ? ceil((double)(c->n_max - c->n_min + 1) / c->fill) : 0.0;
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
    wc_rng_seed(&c->rng, (uint64_t)p->seed);     /* state = seed */
    /* _trace */
    if (trace) {
        const char *names[] = {"jitter", "queue_fill"};
        const double values[] = {p->jitter, p->queue_fill};
        for (int i = 0; i < 2; i++)
            if (values[i])
                return wc_fail(err, "network parameter '%s' = %g: expected 0 with a delay trace "
                               "(the trace gives every packet's delay)", names[i], values[i]);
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
    /* zeroed: the state lists free packets too */
    c->head = calloc((size_t)c->slots, sizeof(int));
    c->next = calloc((size_t)c->cap, sizeof(int));
    c->index = calloc((size_t)c->cap, sizeof(long long));
    c->S = calloc((size_t)c->cap, sizeof(double));
    c->wave = calloc((size_t)c->cap * (size_t)width, sizeof(double));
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
    else if (c->fill) {
        /* k mod cycle (a cycle beyond any k that a long long holds never wraps) */
        long long in_cycle = c->cycle > 9e18 ? k : k % (long long)c->cycle;
        n = c->n_min + (long long)floor((double)in_cycle * c->fill);
        if (c->J) n += wc_rng_randint(&c->rng, -c->J, c->J);
    } else if (c->J)
        n = c->link + wc_rng_randint(&c->rng, -c->J, c->J);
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
            if (wc_rng_random(&c->rng) < c->p_bg) c->bad = 0;
        } else if (wc_rng_random(&c->rng) < c->p_gb)
            c->bad = 1;
        return c->bad;
    }
    return c->loss > 0.0 && wc_rng_random(&c->rng) < c->loss;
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

/* ---- state: the declared groups of fmus/network_block.py (the channel's part, before y and
 * u), at the offsets of wc_layout.h for the shape {w = width, P = capacity}: the packets in
 * flight by arrival sample, then send index, as the Python channel lists them ------------- */

int wc_network_capacity(const wc_network *c) { return c->slots - 1; }

static wc_shape shape_of(const wc_network *c)
{
    wc_shape s = {0};
    s.w = c->width;
    s.P = wc_network_capacity(c);
    return s;
}

/* the energies and the counters, in the order of the groups `energies` and `counters` */
static void fields(wc_network *c, double *energy[6], long long *count[6])
{
    double *e[6] = {&c->sent, &c->received, &c->raw_received, &c->heard, &c->removed,
                    &c->generated_peak};
    long long *n[6] = {&c->n_sent, &c->n_lost, &c->n_used, &c->n_dropped, &c->n_empty,
                       &c->n_clipped};
    memcpy(energy, e, sizeof e);
    memcpy(count, n, sizeof n);
}

void wc_network_save(const wc_network *c, double *st)
{
    wc_shape sh = shape_of(c);
    const wc_shape *s = &sh;
    double *clock = st + WC_NETWORK_ST_CLOCK(s), *en = st + WC_NETWORK_ST_ENERGIES(s),
           *n = st + WC_NETWORK_ST_COUNTERS(s), *arrival = st + WC_NETWORK_ST_ARRIVAL(s),
           *index = st + WC_NETWORK_ST_INDEX(s), *energy = st + WC_NETWORK_ST_ENERGY(s),
           *wave = st + WC_NETWORK_ST_WAVE(s);
    int P = s->P, w = c->width;
    size_t row = sizeof(double) * (size_t)w;
    clock[0] = (double)c->k;
    clock[1] = (double)c->last_index;
    clock[2] = c->bad;
    clock[3] = (double)(c->rng.state >> 32);
    clock[4] = (double)(c->rng.state & 0xFFFFFFFFu);
    double *energy_of[6];
    long long *count_of[6];
    fields((wc_network *)c, energy_of, count_of);
    for (int i = 0; i < 6; i++) {
        en[i] = *energy_of[i];
        n[i] = (double)*count_of[i];
    }
    memcpy(st + WC_NETWORK_ST_LAST_VALUE(s), c->last_value, row);
    /* every packet in flight arrives within the next P samples: one slot each */
    int m = 0;
    for (long long a = c->k; a < c->k + P; a++) {
        int first = m;
        for (int i = c->head[a % c->slots]; i >= 0; i = c->next[i]) {
            int j = m++;        /* insert by send index among this sample's arrivals */
            while (j > first && index[j - 1] > (double)c->index[i]) {
                arrival[j] = arrival[j - 1];
                index[j] = index[j - 1];
                energy[j] = energy[j - 1];
                memcpy(wave + (size_t)j * (size_t)w, wave + (size_t)(j - 1) * (size_t)w, row);
                j--;
            }
            arrival[j] = (double)a;
            index[j] = (double)c->index[i];
            energy[j] = c->S[i];
            memcpy(wave + (size_t)j * (size_t)w, c->wave + (size_t)i * (size_t)w, row);
        }
    }
    st[WC_NETWORK_ST_IN_FLIGHT(s)] = m;
    for (int j = m; j < P; j++) arrival[j] = index[j] = energy[j] = 0.0;
    memset(wave + (size_t)m * (size_t)w, 0, row * (size_t)(P - m));
}

/* an integer entry within [low, high] into *out, or -1 with the message naming it */
static int whole(double v, const char *name, int row, long long low, long long high,
                 long long *out, wc_error *err)
{
    if (!(v >= (double)low && v <= (double)high) || v != (double)(long long)v) {
        char at[16] = "";
        if (row) snprintf(at, sizeof at, "@%d", row);
        return wc_fail(err, "network: not a state of this channel (%s%s = %g: expected a whole "
                       "number in [%lld, %lld])", name, at, v, low, high);
    }
    *out = (long long)v;
    return 0;
}

int wc_network_load(wc_network *c, const double *st, wc_error *err)
{
    wc_shape sh = shape_of(c);
    const wc_shape *s = &sh;
    const double *clock = st + WC_NETWORK_ST_CLOCK(s), *en = st + WC_NETWORK_ST_ENERGIES(s),
                 *n = st + WC_NETWORK_ST_COUNTERS(s), *arrival = st + WC_NETWORK_ST_ARRIVAL(s),
                 *index = st + WC_NETWORK_ST_INDEX(s), *energy = st + WC_NETWORK_ST_ENERGY(s),
                 *wave = st + WC_NETWORK_ST_WAVE(s);
    const long long big = 9007199254740992LL, word = 4294967295LL;   /* 2^53, 2^32 - 1 */
    int P = s->P, w = c->width;
    long long k = 0, last = 0, bad = 0, hi = 0, lo = 0, counts[6] = {0}, m = 0, x = 0;
    static const char *const count_names[6] = {"n_sent", "n_lost", "n_used", "n_dropped",
                                               "n_empty", "n_clipped"};
    /* everything checked before anything changes */
    if (whole(clock[0], "k", 0, 0, big, &k, err)
        || whole(clock[1], "last_index", 0, -big, big, &last, err)
        || whole(clock[2], "bad", 0, 0, 1, &bad, err)
        || whole(clock[3], "rng.hi", 0, 0, word, &hi, err)
        || whole(clock[4], "rng.lo", 0, 0, word, &lo, err))
        return -1;
    for (int i = 0; i < 6; i++)
        if (whole(n[i], count_names[i], 0, 0, big, &counts[i], err)) return -1;
    if (whole(st[WC_NETWORK_ST_IN_FLIGHT(s)], "in_flight", 0, 0, P, &m, err)) return -1;
    for (int j = 0; j < m; j++) {
        long long a = 0;
        if (whole(arrival[j], "arrival", j + 1, k, k + P - 1, &a, err)
            || whole(index[j], "index", j + 1, a - P, a - 1 < k - 1 ? a - 1 : k - 1, &x, err))
            return -1;
    }
    c->k = k;
    c->last_index = last;
    c->bad = (int)bad;
    c->rng.state = ((uint64_t)hi << 32) | (uint64_t)lo;
    double *energy_of[6];
    long long *count_of[6];
    fields(c, energy_of, count_of);
    for (int i = 0; i < 6; i++) {
        *energy_of[i] = en[i];
        *count_of[i] = counts[i];
    }
    memcpy(c->last_value, st + WC_NETWORK_ST_LAST_VALUE(s), sizeof(double) * (size_t)w);
    /* the pool again: every packet free, then the ones in flight listed per arrival slot */
    for (int i = 0; i < c->slots; i++) c->head[i] = -1;
    for (int i = 0; i < c->cap; i++) c->next[i] = i + 1 < c->cap ? i + 1 : -1;
    c->free_head = 0;
    for (int j = 0; j < m; j++) {
        int p = c->free_head;            /* m <= P < cap */
        c->free_head = c->next[p];
        c->index[p] = (long long)index[j];
        c->S[p] = energy[j];
        memcpy(c->wave + (size_t)p * (size_t)w, wave + (size_t)j * (size_t)w,
               sizeof(double) * (size_t)w);
        int to = (int)((long long)arrival[j] % c->slots);
        c->next[p] = c->head[to];
        c->head[to] = p;
    }
    return 0;
}
