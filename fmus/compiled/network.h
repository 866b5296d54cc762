/* C port of controllers/network.py: NetworkChannel, one direction of an imperfect link (SPEC
 * section 9): per-packet delay constant, jittered (drawn from the channel's own SplitMix64,
 * rng.c, started at state = seed, as controllers/rng.py defines it), a congestion sawtooth
 * (plus jitter) or from a trace, clipped to the bounds; Bernoulli or Gilbert-Elliott loss; the
 * newest packet wins; hold or zero when nothing new arrived; the wave-domain passivity
 * controller. */
#ifndef WC_NETWORK_H
#define WC_NETWORK_H

#include <stddef.h>

#include "rng.h"
#include "wc_block.h"

/* the values of NETWORK_PARAMETERS (ranges checked by the shell) */
typedef struct {
    double jitter, delay_min, delay_max, queue_fill, loss, p_gb, p_bg;
    int hold;         /* loss_policy 'hold' (1) or 'zero' (0) */
    int passive;      /* passivity 'on' (1) or 'off' (0) */
    long long seed;
} wc_network_params;

/* PASSIVITY_GUARD = 4 eps */
#define WC_PASSIVITY_GUARD (4.0 * 2.220446049250313e-16)

typedef struct {
    double dt;
    long long hidden, link, N, J, n_min, n_max;
    double fill, cycle;             /* the congestion sawtooth: queue_fill, packets per cycle */
    long long *trace;               /* per-packet delays in samples (NULL: none) */
    int n_trace;
    double loss, p_gb, p_bg;
    int hold, passive;
    long long seed;
    int width;
    /* the state: everything below, and the packets in flight */
    wc_rng rng;
    long long k, last_index;
    int bad;
    double sent, received, raw_received, heard, removed, generated_peak;
    long long n_sent, n_lost, n_used, n_dropped, n_empty, n_clipped;
    double *last_value;             /* width */
    /* packets in flight: a pool of `cap` packets, listed per arrival sample in `slots` rings
     * (every packet in flight arrives within slots - 1 samples, so each slot holds one sample's
     * arrivals); free ones in a list */
    int cap, slots, free_head;
    int *head, *next;               /* slots, cap: -1 ends a list */
    long long *index;               /* cap: send index */
    double *S, *wave;               /* cap, cap x width: energy sent up to it, its waves */
} wc_network;

/* NetworkChannel(dt, T_d, w0 (width), params, trace=, hidden=): 0, or -1 with a message naming
 * the parameter, its value and what was expected (the Python's refusals, in C's formats).
 * wc_network_free releases it (also after a failure). */
int wc_network_init(wc_network *c, double dt, double T_d, int width, const double *w0,
                    const wc_network_params *p, const long long *trace, int n_trace,
                    long long hidden, wc_error *err);
void wc_network_free(wc_network *c);

/* sample k: out = the wave the receiver uses now; then w is sent as packet k */
void wc_network_step(wc_network *c, const double *w, double *out);

/* sent - received */
double wc_network_in_transit(const wc_network *c);

/* The channel's part of the network block's declared state (fmus/network_block.py LAYOUT:
 * the groups before y), laid out at wc_layout.h's WC_NETWORK_ST_* offsets for the shape
 * {w = width, P = wc_network_capacity}, as the Python channel's get_state: save writes it,
 * load checks every integer entry (-1 with a message naming the slot, its value and the range;
 * the channel unchanged) and then restores it. */
int wc_network_capacity(const wc_network *c);    /* the most packets in flight, n_max - hidden */
void wc_network_save(const wc_network *c, double *st);
int wc_network_load(wc_network *c, const double *st, wc_error *err);

#endif
