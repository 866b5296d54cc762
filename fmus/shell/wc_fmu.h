/* The tables fmus/cbuild.py generates for one compiled FMU (wc_fmu_tables.h), and the
 * shell's helpers over them. Not part of the block API (wc_block.h): only the FMI shell
 * (fmi2model.c, fmi2state.c, wc_check.c) reads these.
 *
 * The variables are those of the FMU's modelDescription.xml, by value reference (0, 1, ...):
 * parameters first, then the inputs, then the outputs, as fmus/python_fmu.py registers them. The
 * declared parameters are those of fmus/blocks.py BLOCK_PARAMETERS the block takes, in that
 * order, with their ranges taken from the Parameter objects (never copied by hand).
 */
#ifndef WC_FMU_H
#define WC_FMU_H

#include "wc_block.h"

typedef struct {
    const char *name;
    char type;              /* 'R'eal, 'I'nteger, 'S'tring */
    char causality;         /* 'p'arameter, 'i'nput, 'o'utput */
    double real_start;
    int int_start;
    const char *string_start;
} wc_variable;

typedef struct {
    const char *name, *owner, *doc, *unit;
    const char *range_text;     /* Parameter.range_text() */
    char kind;                  /* 'r'eal, 'i'nt, 'v'ector, 'c'hoice, 't'ext (any string) */
    int first_vr, size;         /* its FMU variables: first value reference, count */
    int has_low, has_high, low_open, high_open;
    double low, high;
    const char *const *choices;
    int n_choices;
} wc_declared;

/* One FMU: what fmus/cbuild.py generates (wc_fmu_tables.c defines wc_fmu_model). */
typedef struct {
    const char *guid, *model_identifier, *kind;
    const wc_block_type *block_type;
    const wc_variable *variables;
    size_t n_variables, n_params, in0, n_in, out0, n_out;
    const wc_declared *declared;
    int n_declared;
    double cross_defaults[5];   /* T_d, dt, wall_normal[1..wall_dim]: for a block without them */
    int wall_dim;               /* 2 (the planar arm) or 3 (a spatial robot) */
    int n_links, n_c2, delay_size, network_size;
    const int *c2_joints;
    /* a spatial robot (else ""): its model, the MJB file relative to the resources folder (the
     * blocks' create_hosted resolve it), and its task frame; the string parameters "robot" and
     * "tip" of the blocks that take them */
    const char *robot, *tip;
    const char *python_module;  /* the Python flavour: the module of the core's CoreBlock */
} wc_model;

extern const wc_model wc_fmu_model;

/* What the shell holds of an instance's variable values (by value reference). */
typedef struct {
    double *reals;
    int *ints;
    char **strings;
} wc_values;

/* resolve()'s checks (fmus/block.py): every declared range, in declaration order, then the
 * cross-checks (a whole delay T_d/dt, a nonzero wall normal). 0, or -1 with the message. */
int wc_check_parameters(const wc_model *model, const wc_values *v, wc_error *err);

/* parameters.closest(): up to n choices close to `word` (difflib's ratio >= 0.5, else a
 * substring match), written as " (did you mean 'A', 'B'?)" into out, or "" */
void wc_closest_hint(const char *word, const char *const *choices, int n_choices, char *out,
                     size_t size);

/* The FMU state as JSON (the layout of fmus/python_fmu.py BlockShell.get_state): 0 or -1 + err */
typedef struct {
    double *block;              /* n_block doubles (the block's state bytes) */
    size_t n_block;
    int n_groups;               /* writing: the block's declared groups (wc_block) */
    const int *group_size;
    const unsigned char *group_int;
    char *block_json;           /* writing: a block's JSON state (NULL: the doubles); reading:
                                 * the block entry's text, always */
    int block_is_doubles;       /* reading: the block entry was an array of numbers */
    double *inputs;
    size_t n_inputs;
    wc_values params;           /* parameter values, by value reference (first n_params) */
    size_t n_params;
    size_t n_params_found;      /* read: how many parameter values the JSON had */
    double t;
    int running;
} wc_state;

char *wc_state_to_json(const wc_state *s, const wc_variable *vars, size_t *size);
int wc_state_from_json(const char *text, size_t size, const wc_variable *vars, size_t n_params,
                       wc_state *s, wc_error *err);
void wc_state_clear(wc_state *s);

#endif
