/* The blocks behind wavecosim's one FMI shell (fmus/shell): the interface every block follows.
 *
 * The shell (fmi2model.c, fmi2instance.c, fmi2fmustate.c, fmi2state.c, wc_check.c) owns the
 * FMI state machine, the checks of calls, value references and parameters, logging and the
 * FMU state; a block supplies only the callbacks of wc_block_type. Two families of blocks:
 *
 *   - the compiled flavour: one C block per Python block of fmus/blocks.py (plant, c1, c2,
 *     wave_port, reference, delay, environment, network; fmus/compiled/<kind>_block.c), built on C ports of
 *     plant/ and controllers/ that follow the Python core operation for operation (compiled
 *     with -ffp-contract=off and no fast-math, so the arithmetic is the Python's);
 *   - the Python flavour: one block type, wc_python_type (python_block.c), whose callbacks
 *     call the Python core carried in the FMU's resources (embedding Python where the host
 *     has none: embed.c).
 *
 * A block owns its inputs u[n_in] and outputs y[n_out], in the order of the Python block's
 * `inputs` and `outputs` (the FMU's model description lists them in that order). The shell
 * writes u, calls step, reads y. Every call that can fail returns 0 on success and non-zero
 * with a message in `err` (what the Python block's exception would say).
 */
#ifndef WC_BLOCK_H
#define WC_BLOCK_H

#include <stddef.h>

/* printf-style checking of format strings; MinGW-w64 builds with its own C99 printf
 * (__USE_MINGW_ANSI_STDIO), whose formats are GNU's, not the Microsoft runtime's */
#if defined(__MINGW32__)
#define WC_PRINTF(f, a) __attribute__((format(gnu_printf, f, a)))
#else
#define WC_PRINTF(f, a) __attribute__((format(printf, f, a)))
#endif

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

/* every entry in the order set: the count, then entry i's name (NULL past the end) with its
 * type ('R', 'I' or 'S') and value */
size_t wc_params_count(const wc_params *p);
const char *wc_params_entry(const wc_params *p, size_t i, char *type, double *real, int *integer,
                            const char **string);

/* ---- errors ------------------------------------------------------------------------------ */
typedef struct {
    char text[8192];    /* room for a Python traceback */
} wc_error;

/* printf into err->text; returns -1 so that `return wc_fail(err, ...)` reads naturally */
int wc_fail(wc_error *err, const char *fmt, ...) WC_PRINTF(2, 3);

/* ---- blocks ------------------------------------------------------------------------------ */

/* the most groups a block's state declares */
#define WC_MAX_GROUPS 16
typedef struct wc_block wc_block;
typedef struct wc_block_type wc_block_type;

struct wc_block {
    const wc_block_type *type;
    int n_in, n_out;
    double *u;      /* inputs, n_in, written by the shell before step/initialize */
    double *y;      /* outputs, n_out, valid after create, reset, initialize and step */
    /* the block's declared state (fmus/layout.py; the groups of wc_layout.h WC_<KIND>_S_*):
     * the size of each group and whether it holds integers, set at create by the generated
     * wc_<kind>_state_sizes. The shell saves and restores the state by copying each group
     * from and to where the block's state_slot says it lives (wc_block_get_state...), and
     * writes an integer group's entries as JSON integers. The Python block (its state is the
     * core's JSON) has callbacks of its own and leaves n_groups 0. */
    int n_groups;
    int group_size[WC_MAX_GROUPS];
    unsigned char group_int[WC_MAX_GROUPS];
};

/* The block's state through its declaration (state_slot) or its own callbacks: the size in
 * bytes, a copy out (after `settle`), a copy in (then `take`, which may refuse it, and
 * `restored`). */
size_t wc_block_state_size(const wc_block *b);
void wc_block_get_state(const wc_block *b, void *buf);
int wc_block_set_state(wc_block *b, const void *buf, wc_error *err);

/* What the shell tells a block about the instance it serves (create_hosted). */
typedef struct {
    const char *instance;         /* the instance name */
    const char *resources;        /* the FMU's resources folder as a path, or NULL */
    const char *kind;             /* the block kind of the FMU ("c1", ...) */
    const char *python_module;    /* the Python flavour: the module of the core's CoreBlock */
    /* a warning for the host's logger (e.g. what an embedded Python ignored) */
    void (*warn)(void *env, const char *text);
    void *env;
} wc_host;

struct wc_block_type {
    const char *kind;             /* "plant", "c1", "c2", "reference", "delay", ..., "python" */
    const char *timing;           /* "sampled" or "continuous" */
    /* build from parameters (checked here as the Python block's construction checks them);
     * NULL with a message on failure. Inputs start at their start values, the state is the
     * initial one (as after the Python block's __init__) */
    wc_block *(*create)(const wc_params *p, wc_error *err);
    void (*destroy)(wc_block *b);
    void (*reset)(wc_block *b);                          /* as Block.reset() */
    int (*initialize)(wc_block *b, wc_error *err);       /* as Block.initialize(), u set */
    int (*step)(wc_block *b, double h, wc_error *err);   /* as Block.step(h), u set */
    /* a block with a declared state: where group g (WC_<KIND>_S_*) of its state lives */
    double *(*state_slot)(wc_block *b, int g);
    /* else the whole state as bytes (the Python block's JSON): size, then copy out / in */
    size_t (*state_size)(const wc_block *b);
    void (*get_state)(const wc_block *b, void *buf);
    int (*set_state)(wc_block *b, const void *buf, wc_error *err);
    /* a block with a declared state: what follows a restore (its outputs again) */
    void (*restored)(wc_block *b);
    /* optional, a block whose declared state is a copy (filled by settle): take the restored
     * copy back, or refuse a state it cannot be in (-1 with the message naming the slot);
     * before `restored` */
    int (*take)(wc_block *b, wc_error *err);
    /* optional, a block with a declared state: put it where state_slot says before it is
     * copied out (e.g. turn a ring buffer to start at its oldest entry) */
    void (*settle)(wc_block *b);
    /* optional: create with what the shell knows of the instance (used instead of create) */
    wc_block *(*create_hosted)(const wc_params *p, const wc_host *host, wc_error *err);
    /* the state bytes are one JSON value (UTF-8 text), not doubles: the FMU state carries it
     * as it is (the Python flavour: the core's Block.get_state) */
    int state_is_json;
};

/* the types, defined in each block's file */
extern const wc_block_type wc_plant_type, wc_environment_type, wc_delay_type, wc_c1_type,
    wc_c2_type, wc_wave_port_type, wc_reference_type, wc_network_type, wc_python_type;

#endif
