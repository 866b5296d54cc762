/* The hot loop of cosim.algorithm.FixedStepAlgorithm in C, for a system whose components are all
 * FMUs (cosim/compiled_loop.py builds this file and hands it the plan; the Python loop in
 * cosim/algorithm.py is the reference it follows statement for statement).
 *
 * Per step k (t_k = start + k*h, with the multiply and add kept apart: -ffp-contract=off) and per
 * unit in stepping order: the probes read before the step, the inputs gathered (delay lines read
 * `back` pushes behind the newest, zero-latency links from the producer's newest outputs,
 * unconnected inputs keep their start values), one fmi2SetReal, one fmi2DoStep, one fmi2GetReal,
 * the pushes into the unit's delay lines and the probes read after the step. Under Jacobi every
 * unit's inputs are set first, from the outputs after step k-1. After each step the probe sample
 * is copied into the next column of `signals` (if given). A call returning more than fmi2Warning stops
 * the loop: `failure` names the step, unit, stage and status, and the state is what the Python
 * loop leaves (units before the failing one have stepped; a failed fmi2GetReal leaves the unit's
 * outputs as they were).
 *
 * No allocation, no library call but the FMUs' own functions.
 */

#include <stddef.h>
#include <string.h>

typedef int (*wc_set_real)(void *, const unsigned int *, size_t, const double *);
typedef int (*wc_do_step)(void *, double, double, int);
typedef int (*wc_get_real)(void *, const unsigned int *, size_t, double *);

typedef struct {
    void *instance;
    wc_set_real set_real;
    wc_do_step do_step;
    wc_get_real get_real;
    size_t n_in, n_out;
    const unsigned int *in_vr, *out_vr;
    double *in;                /* the input vector (unconnected entries: start values) */
    double *out;               /* the last outputs */
    double *scratch;           /* n_out values: fmi2GetReal writes here, copied on success */
    int n_feeds;  const int *feeds;     /* (input, line) pairs */
    int n_direct; const int *direct;    /* (input, producer unit, output) triples */
    int n_pushes; const int *pushes;    /* (output, line) pairs */
    int n_before; const int *before;    /* (output, sample slot) pairs */
    int n_after;  const int *after;     /* (output, sample slot) pairs */
} wc_unit;

typedef struct {
    double *values;
    int size, back, head;
} wc_line;

typedef struct {
    long step;      /* the step k that failed */
    int unit;       /* its index in stepping order */
    int stage;      /* 0 fmi2SetReal, 1 fmi2DoStep, 2 fmi2GetReal */
    int status;     /* the FMI status returned (0 when nothing failed) */
} wc_failure;

enum { SET_INPUTS, DO_STEP, GET_OUTPUTS };
#define FMI2_TRUE 1
#define FMI2_WARNING 1

static double line_read(const wc_line *line) {
    int i = line->head - line->back;
    return line->values[i < 0 ? i + line->size : i];
}

static void line_push(wc_line *line, double value) {
    int head = line->head + 1;
    if (head == line->size) head = 0;
    line->values[head] = value;
    line->head = head;
}

static void capture(const int *pairs, int n, const double *out, double *sample) {
    for (int p = 0; p < n; p++) sample[pairs[2 * p + 1]] = out[pairs[2 * p]];
}

static int set_inputs(const wc_unit *units, const wc_unit *u, wc_line *lines) {
    if (!u->n_in) return 0;
    for (int f = 0; f < u->n_feeds; f++)
        u->in[u->feeds[2 * f]] = line_read(&lines[u->feeds[2 * f + 1]]);
    for (int d = 0; d < u->n_direct; d++)
        u->in[u->direct[3 * d]] = units[u->direct[3 * d + 1]].out[u->direct[3 * d + 2]];
    return u->set_real(u->instance, u->in_vr, u->n_in, u->in);
}

/* fmi2DoStep and fmi2GetReal of one unit, then its pushes and after-probes; the failing stage
 * (or -1) and its status in *status. */
static int step_unit(const wc_unit *u, wc_line *lines, double t, double h, double *sample,
                     int *status) {
    *status = u->do_step(u->instance, t, h, FMI2_TRUE);
    if (*status > FMI2_WARNING) return DO_STEP;
    if (u->n_out) {
        *status = u->get_real(u->instance, u->out_vr, u->n_out, u->scratch);
        if (*status > FMI2_WARNING) return GET_OUTPUTS;
        memcpy(u->out, u->scratch, u->n_out * sizeof(double));
    }
    for (int p = 0; p < u->n_pushes; p++)
        line_push(&lines[u->pushes[2 * p + 1]], u->out[u->pushes[2 * p]]);
    capture(u->after, u->n_after, u->out, sample);
    return -1;
}

/* Steps k0 .. k0+n-1; returns how many completed. signals (or NULL): one row of `stride`
 * samples per signal, probe p of the sample after step k0+i written to signals[p*stride + i]
 * (each signal's samples contiguous, as the observers read them). */
long wc_advance(const wc_unit *units, int n_units, wc_line *lines, int jacobi, double start,
                double h, long k0, long n, double *sample, int n_probes, double *signals,
                long stride, wc_failure *failure) {
    failure->status = 0;
    for (long i = 0; i < n; i++) {
        long k = k0 + i;
        double t = start + (double)k * h;
        int stage = -1, status = 0, at;
        if (jacobi) {           /* all inputs first, from the outputs after step k-1 ... */
            for (at = 0; at < n_units; at++) {
                const wc_unit *u = &units[at];
                capture(u->before, u->n_before, u->out, sample);
                status = set_inputs(units, u, lines);
                if (status > FMI2_WARNING) { stage = SET_INPUTS; goto failed; }
            }
            for (at = 0; at < n_units; at++) {      /* ... then all steps */
                stage = step_unit(&units[at], lines, t, h, sample, &status);
                if (stage >= 0) goto failed;
            }
        } else {
            for (at = 0; at < n_units; at++) {
                const wc_unit *u = &units[at];
                capture(u->before, u->n_before, u->out, sample);
                status = set_inputs(units, u, lines);
                if (status > FMI2_WARNING) { stage = SET_INPUTS; goto failed; }
                stage = step_unit(u, lines, t, h, sample, &status);
                if (stage >= 0) goto failed;
            }
        }
        if (signals)            /* signal p of step k0+i at signals[p * stride + i] */
            for (int p = 0; p < n_probes; p++) signals[p * stride + i] = sample[p];
        continue;
    failed:
        failure->step = k;
        failure->unit = at;
        failure->stage = stage;
        failure->status = status;
        return i;
    }
    return n;
}
