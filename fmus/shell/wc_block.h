/* The compiled blocks of wavecosim's native FMUs (issue 18): the interface every block follows.
 *
 * One C block per Python block of fmus/blocks.py (plant, c1, c2, reference, delay, environment,
 * network), built on C ports of plant/ and controllers/ that follow the Python core file for
 * file and operation for operation (compiled with -ffp-contract=off and no fast-math, so the
 * arithmetic is the Python's, bit for bit where the order is kept).
 *
 * A block owns its inputs u[n_in] and outputs y[n_out], in the order of the Python block's
 * `inputs` and `outputs` (the FMU's model description lists them in that order). The shell
 * writes u, calls step, reads y. Every call that can fail returns 0 on success and non-zero
 * with a message in `err` (what the Python block's exception would say).
 */
#ifndef WC_BLOCK_H
#define WC_BLOCK_H

#include <stddef.h>

/* ---- parameter values of one instance, by FMU variable name ("Kd[1]", "design") ----------- */
typedef struct wc_params wc_params;

wc_params *wc_params_new(void);
void wc_params_free(wc_params *p);
/* set (or replace) a value; strings are copied */
int wc_params_set_real(wc_params *p, const char *name, double value);
int wc_params_set_int(wc_params *p, const char *name, int value);
int wc_params_set_string(wc_params *p, const char *name, const char *value);
/* get: 0 if found with that type, -1 if absent */
int wc_param_real(const wc_params *p, const char *name, double *out);
int wc_param_int(const wc_params *p, const char *name, int *out);
const char *wc_param_string(const wc_params *p, const char *name);   /* NULL if absent */
/* a vector parameter "name" stored as "name[1]", "name[2]", ...: the number of consecutive
 * elements found (at most max) written to out */
int wc_param_vector(const wc_params *p, const char *name, double *out, int max);
/* an int vector stored the same way ("c2_joints[1]" ...), written as ints */
int wc_param_ints(const wc_params *p, const char *name, int *out, int max);

/* ---- errors ------------------------------------------------------------------------------ */
typedef struct {
    char text[1024];
} wc_error;

/* printf into err->text; returns -1 so that `return wc_fail(err, ...)` reads naturally */
int wc_fail(wc_error *err, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

/* ---- blocks ------------------------------------------------------------------------------ */
typedef struct wc_block wc_block;
typedef struct wc_block_type wc_block_type;

struct wc_block {
    const wc_block_type *type;
    int n_in, n_out;
    double *u;      /* inputs, n_in, written by the shell before step/initialize */
    double *y;      /* outputs, n_out, valid after create, reset, initialize and step */
};

struct wc_block_type {
    const char *kind;             /* "plant", "c1", "c2", "reference", "delay", ... */
    const char *timing;           /* "sampled" or "continuous" */
    /* build from parameters (checked here as the Python block's construction checks them);
     * NULL with a message on failure. Inputs start at their start values, the state is the
     * initial one (as after the Python block's __init__) */
    wc_block *(*create)(const wc_params *p, wc_error *err);
    void (*destroy)(wc_block *b);
    void (*reset)(wc_block *b);                          /* as Block.reset() */
    int (*initialize)(wc_block *b, wc_error *err);       /* as Block.initialize(), u set */
    int (*step)(wc_block *b, double h, wc_error *err);   /* as Block.step(h), u set */
    /* the whole state as bytes (the FMI state): size, then copy out / in */
    size_t (*state_size)(const wc_block *b);
    void (*get_state)(const wc_block *b, void *buf);
    int (*set_state)(wc_block *b, const void *buf, wc_error *err);
};

/* the types, defined in each block's file */
extern const wc_block_type wc_plant_type, wc_environment_type, wc_delay_type, wc_c1_type,
    wc_c2_type, wc_reference_type, wc_network_type;

#endif
