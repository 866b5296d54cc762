/* Test helper of tests/compiled/test_native_core.py and test_native_spatial.py: the native
 * blocks behind a few plain functions that ctypes can call (a block by kind from lists of
 * parameter names and values, its inputs, outputs, steps and state), and a robot model (the
 * planar arm or a spatial robot from an MJB file) for the functions of robot.h. Not part of
 * any FMU. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "arm.h"
#include "rng.h"
#include "robot.h"
#include "wc_block.h"

enum { H_REAL, H_INT, H_STRING };

static const wc_block_type *type_of(const char *kind)
{
    if (strcmp(kind, "plant") == 0) return &wc_plant_type;
    if (strcmp(kind, "environment") == 0) return &wc_environment_type;
    if (strcmp(kind, "wave_port") == 0) return &wc_wave_port_type;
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
 * ints[i], H_STRING: strings[i]); with `resources` (not NULL) made as the shell makes it for an
 * FMU with a resources folder (create_hosted, when the block has it); NULL with the message
 * in err */
wc_block *h_create_in(const char *kind, int n, const char **names, const int *types,
                      const double *reals, const int *ints, const char **strings,
                      const char *resources, char *err, int err_size)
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
    wc_host host = {"test", resources, kind, NULL, NULL, NULL};
    wc_block *b = resources && t->create_hosted ? t->create_hosted(p, &host, &e)
                                                : t->create(p, &e);
    wc_params_free(p);
    if (!b) copy_error(&e, err, err_size);
    return b;
}

wc_block *h_create(const char *kind, int n, const char **names, const int *types,
                   const double *reals, const int *ints, const char **strings, char *err,
                   int err_size)
{
    return h_create_in(kind, n, names, types, reals, ints, strings, NULL, err, err_size);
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

/* a robot model: the spatial robot of the MJB file `path` (n_armature 0: the file's); NULL with
 * the message */
wc_robot_model *h_robot_spatial(const char *path, const char *tip, double g0,
                                const double *armature, int n_armature, char *err, int err_size)
{
    wc_error e = {{0}};
    wc_robot_model *r = calloc(1, sizeof *r);
    if (!r) return NULL;
    if (wc_robot_model_spatial(r, path, tip, g0, armature, n_armature, &e)) {
        copy_error(&e, err, err_size);
        free(r);
        return NULL;
    }
    return r;
}

/* the planar arm of n links */
wc_robot_model *h_robot_planar(int n, const double *l, const double *m, double g0, char *err,
                               int err_size)
{
    wc_error e = {{0}};
    wc_robot_model *r = calloc(1, sizeof *r);
    if (!r) return NULL;
    if (wc_robot_model_planar(r, n, l, m, g0, &e)) {
        copy_error(&e, err, err_size);
        free(r);
        return NULL;
    }
    return r;
}

void h_robot_free(wc_robot_model *r)
{
    wc_robot_model_free(r);
    free(r);
}

int h_robot_n(const wc_robot_model *r) { return r->n; }
int h_robot_m(const wc_robot_model *r) { return r->m; }
int h_robot_p(const wc_robot_model *r) { return r->p; }
const char *h_robot_problem(const wc_robot_model *r) { return wc_robot_problem(r); }
