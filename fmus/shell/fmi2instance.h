/* The instance of a compiled FMU and the shell's helpers over it (fmi2instance.c), shared by
 * the FMI functions (fmi2model.c). */
#ifndef FMI2INSTANCE_H
#define FMI2INSTANCE_H

#include "fmi2_types.h"
#include "wc_block.h"
#include "wc_fmu.h"

#define MODEL wc_fmu_model

typedef enum { INSTANTIATED, INIT_MODE, STEP_MODE, TERMINATED, ERROR_STATE } Mode;
#define N_CATEGORIES 5
extern const char *const wc_mode_names[];
extern const char *const wc_log_categories[N_CATEGORIES];

typedef struct {
    fmi2CallbackFunctions cb;   /* a copy: the caller's struct need not outlive the instance */
    char *name;
    char *resources;            /* the resources folder as a path (NULL: none given) */
    int logging_on, all_categories;
    int category_on[N_CATEGORIES];
    Mode mode;
    wc_values v;                /* every variable's value, by value reference */
    wc_values built;            /* the parameter values the block was built with */
    wc_block *block;
    int dirty, running;
    double t;
} Instance;

int wc_category_index(const char *category);
/* Errors always reach the logger; other messages with logging on and their category enabled. */
void wc_log(const Instance *m, fmi2Status status, const char *fmt, ...)
    WC_PRINTF(3, 4);
/* log "what: <err>", enter the error state (unless instantiated); fmi2Error */
fmi2Status wc_failed(Instance *m, const char *what, const wc_error *err);

int wc_values_new(wc_values *v, size_t n);
void wc_values_free(wc_values *v, size_t n);
int wc_values_set_string(wc_values *v, size_t vr, const char *s);
int wc_params_copy(wc_values *to, const wc_values *from);
int wc_params_equal(const wc_values *a, const wc_values *b);

/* the outputs of the block into the values */
void wc_publish(Instance *m);
/* BlockShell._build: check the parameters, build the block, set its inputs, initialize it;
 * the current values then count as built. 0, or -1 with the message (the block unchanged) */
int wc_rebuild(Instance *m, wc_error *err);
/* as after fmi2Instantiate: start values, the default block, time 0 */
int wc_start_over(Instance *m, wc_error *err);
void wc_free_instance(Instance *m);
/* "file:///a/b%20c/" -> "/a/b c" (malloc'd); NULL if not a file: URI */
char *wc_uri_to_path(const char *uri);

/* a call refused in the current mode (allowed: a bit per Mode), logged */
int wc_refused(Instance *m, const char *what, unsigned allowed);
/* value references checked: in range, of the type, settable now; the offender logged */
int wc_bad_references(Instance *m, const char *what, const fmi2ValueReference vr[], size_t n,
                      char type, int setting);

#define BIT(mode) (1u << (mode))
#define ANY (BIT(INSTANTIATED) | BIT(INIT_MODE) | BIT(STEP_MODE) | BIT(TERMINATED) | BIT(ERROR_STATE))

#define SETTABLE (BIT(INSTANTIATED) | BIT(INIT_MODE) | BIT(STEP_MODE))

/* the start of every FMI function on an instance: refuse it in a mode that does not allow it */
#define ENTER(what, allowed)                                                                    \
    Instance *m = (Instance *)c;                                                                \
    if (!m) return fmi2Error;                                                                   \
    if (wc_refused(m, what, allowed)) return fmi2Error;                                         \
    const char *what_ = what;                                                                   \
    (void)what_

#endif
