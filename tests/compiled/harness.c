/* Test helper of tests/compiled/test_native_core.py: the native blocks behind a few plain
 * functions that ctypes can call (a block by kind from lists of parameter names and values,
 * its inputs, outputs, steps and state). Not part of any FMU. */
#include <stdio.h>
#include <string.h>

#include "arm.h"
#include "rng.h"
#include "wc_block.h"

enum { H_REAL, H_INT, H_STRING };

static const wc_block_type *type_of(const char *kind)
{
    if (strcmp(kind, "c1") == 0) return &wc_c1_type;
    if (strcmp(kind, "c2") == 0) return &wc_c2_type;
    if (strcmp(kind, "reference") == 0) return &wc_reference_type;
    if (strcmp(kind, "network") == 0) return &wc_network_type;
    return NULL;
}

static void copy_error(const wc_error *e, char *out, int size)
{
    if (out && size > 0) snprintf(out, (size_t)size, "%s", e->text);
}

/* a block of `kind` from n parameters: names[i] with types[i] (H_REAL: reals[i], H_INT:
 * ints[i], H_STRING: strings[i]); NULL with the message in err */
wc_block *h_create(const char *kind, int n, const char **names, const int *types,
                   const double *reals, const int *ints, const char **strings, char *err,
                   int err_size)
{
    wc_error e = {{0}};
    const wc_block_type *t = type_of(kind);
    if (!t) {
        snprintf(err, (size_t)err_size, "no native block of kind %s", kind);
        return NULL;
    }
    wc_params *p = wc_params_new();
    for (int i = 0; i < n; i++) {
        if (types[i] == H_REAL)
            wc_params_set_real(p, names[i], reals[i]);
        else if (types[i] == H_INT)
            wc_params_set_int(p, names[i], ints[i]);
        else
            wc_params_set_string(p, names[i], strings[i]);
    }
    wc_block *b = t->create(p, &e);
    wc_params_free(p);
    if (!b) copy_error(&e, err, err_size);
    return b;
}

void h_destroy(wc_block *b) { b->type->destroy(b); }
int h_n_in(const wc_block *b) { return b->n_in; }
int h_n_out(const wc_block *b) { return b->n_out; }
double *h_u(wc_block *b) { return b->u; }
double *h_y(wc_block *b) { return b->y; }
const char *h_timing(const wc_block *b) { return b->type->timing; }
void h_reset(wc_block *b) { b->type->reset(b); }

int h_initialize(wc_block *b, char *err, int err_size)
{
    wc_error e = {{0}};
    int rc = b->type->initialize(b, &e);
    if (rc) copy_error(&e, err, err_size);
    return rc;
}

int h_step(wc_block *b, double h, char *err, int err_size)
{
    wc_error e = {{0}};
    int rc = b->type->step(b, h, &e);
    if (rc) copy_error(&e, err, err_size);
    return rc;
}

/* n_steps steps of h with the inputs held; stops at the first failure (its index in *done) */
int h_run(wc_block *b, double h, int n_steps, double *outputs, int *done, char *err,
          int err_size)
{
    for (int k = 0; k < n_steps; k++) {
        int rc = h_step(b, h, err, err_size);
        *done = k;
        if (rc) return rc;
        memcpy(outputs + (size_t)k * (size_t)b->n_out, b->y, sizeof(double) * (size_t)b->n_out);
    }
    *done = n_steps;
    return 0;
}

/* the state as the shell copies it (fmus/shell/block_state.c: the declared groups, or the
 * block's own callbacks) */
size_t h_state_size(const wc_block *b) { return wc_block_state_size(b); }
void h_get_state(const wc_block *b, void *buf) { wc_block_get_state(b, buf); }

int h_set_state(wc_block *b, const void *buf, char *err, int err_size)
{
    wc_error e = {{0}};
    int rc = wc_block_set_state(b, buf, &e);
    if (rc) copy_error(&e, err, err_size);
    return rc;
}

size_t h_arm_size(void) { return sizeof(wc_arm); }
size_t h_rng_size(void) { return sizeof(wc_rng); }
