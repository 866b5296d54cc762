/* The instance of a wavecosim FMU: logging, variable values, building the block, and the checks
 * of calls and value references. */
#include "fmi2instance.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const wc_mode_names[] = {"instantiated", "initialization mode", "step mode",
                                     "terminated", "error state (after a failed call)"};
const char *const wc_log_categories[N_CATEGORIES] = {"logStatusWarning", "logStatusDiscard",
                                                     "logStatusError", "logStatusFatal", "logAll"};

/* ---- logging -------------------------------------------------------------------------- */

int wc_category_index(const char *category)
{
    for (size_t i = 0; i < N_CATEGORIES; i++)
        if (strcmp(category, wc_log_categories[i]) == 0) return (int)i;
    return -1;
}

static const char *status_category(fmi2Status status)
{
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

/* Errors always reach the logger; other messages with logging on and their category enabled. */
void wc_log(const Instance *m, fmi2Status status, const char *fmt, ...)
{
    if (!m->cb.logger) return;
    const char *category = status_category(status);
    if (status < fmi2Error) {
        if (!m->logging_on) return;
        int k = wc_category_index(category);
        if (!m->all_categories && !m->category_on[N_CATEGORIES - 1] && (k < 0 || !m->category_on[k]))
            return;
    }
    char text[16384];   /* a step's message with a Python traceback (wc_error: 8192) */
    va_list args;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    m->cb.logger(m->cb.componentEnvironment, m->name, status, category, "%s", text);
}

fmi2Status wc_failed(Instance *m, const char *what, const wc_error *err)
{
    wc_log(m, fmi2Error, "%s: %s", what, err->text);
    if (m->mode != INSTANTIATED) m->mode = ERROR_STATE;
    return fmi2Error;
}

/* ---- values and the block ---------------------------------------------------------------- */

int wc_values_new(wc_values *v, size_t n)
{
    v->reals = calloc(n + 1, sizeof(double));
    v->ints = calloc(n + 1, sizeof(int));
    v->strings = calloc(n + 1, sizeof(char *));
    return v->reals && v->ints && v->strings ? 0 : -1;
}

void wc_values_free(wc_values *v, size_t n)
{
    if (v->strings)
        for (size_t i = 0; i < n; i++) free(v->strings[i]);
    free(v->reals);
    free(v->ints);
    free(v->strings);
    memset(v, 0, sizeof *v);
}

int wc_values_set_string(wc_values *v, size_t vr, const char *s)
{
    char *copy = strdup(s ? s : "");
    if (!copy) return -1;
    free(v->strings[vr]);
    v->strings[vr] = copy;
    return 0;
}

/* every variable at its start value (as after fmi2Instantiate) */
static int values_start(wc_values *v)
{
    for (size_t vr = 0; vr < MODEL.n_variables; vr++) {
        const wc_variable *x = &MODEL.variables[vr];
        v->reals[vr] = x->real_start;
        v->ints[vr] = x->int_start;
        if (x->type == 'S' && wc_values_set_string(v, vr, x->string_start)) return -1;
    }
    return 0;
}

/* copy the parameter values (value references 0 .. MODEL.n_params-1) */
int wc_params_copy(wc_values *to, const wc_values *from)
{
    for (size_t vr = 0; vr < MODEL.n_params; vr++) {
        to->reals[vr] = from->reals[vr];
        to->ints[vr] = from->ints[vr];
        if (MODEL.variables[vr].type == 'S' && wc_values_set_string(to, vr, from->strings[vr])) return -1;
    }
    return 0;
}

int wc_params_equal(const wc_values *a, const wc_values *b)
{
    for (size_t vr = 0; vr < MODEL.n_params; vr++) {
        char type = MODEL.variables[vr].type;
        if (type == 'R' && memcmp(&a->reals[vr], &b->reals[vr], sizeof(double)) != 0) return 0;
        if (type == 'I' && a->ints[vr] != b->ints[vr]) return 0;
        if (type == 'S' && strcmp(a->strings[vr], b->strings[vr]) != 0) return 0;
    }
    return 1;
}

/* The block's parameters by FMU variable name, and the structure fixed at build time: ints
 * n_links, c2_joints[1..], delay_size and network_size (the signals of the delay and network
 * blocks); a spatial robot's strings robot (the MJB file, relative to the resources) and tip. */
static wc_params *parameters_of(const wc_values *v)
{
    wc_params *p = wc_params_new();
    int rc = p ? 0 : -1;
    for (size_t vr = 0; !rc && vr < MODEL.n_params; vr++) {
        const wc_variable *x = &MODEL.variables[vr];
        rc = x->type == 'R' ? wc_params_set_real(p, x->name, v->reals[vr])
           : x->type == 'I' ? wc_params_set_int(p, x->name, v->ints[vr])
           : wc_params_set_string(p, x->name, v->strings[vr]);
    }
    if (!rc) rc = wc_params_set_int(p, "n_links", MODEL.n_links);
    for (int i = 0; !rc && i < MODEL.n_c2; i++) {
        char key[32];
        snprintf(key, sizeof key, "c2_joints[%d]", i + 1);
        rc = wc_params_set_int(p, key, MODEL.c2_joints[i]);
    }
    if (!rc) rc = wc_params_set_int(p, "delay_size", MODEL.delay_size);
    if (!rc) rc = wc_params_set_int(p, "network_size", MODEL.network_size);
    if (!rc && MODEL.robot && MODEL.robot[0]) rc = wc_params_set_string(p, "robot", MODEL.robot);
    if (!rc && MODEL.tip && MODEL.tip[0]) rc = wc_params_set_string(p, "tip", MODEL.tip);
    if (rc) {
        wc_params_free(p);
        return NULL;
    }
    return p;
}

/* what an embedded Python ignored of the environment, as a warning of the instance (Python is
 * loaded when the instance's first block is made, in fmi2Instantiate) */
static void warn(void *env, const char *text)
{
    const Instance *m = (const Instance *)env;
    if (m->cb.logger)
        m->cb.logger(m->cb.componentEnvironment, m->name, fmi2Warning, "logStatusWarning",
                     "fmi2Instantiate: %s", text);   /* Python is loaded by the first block */
}

/* A block for the parameters set so far, checked as resolve() checks them (fmus/block.py);
 * with `start`, its inputs set and initialized (BlockShell._build). NULL with the message. */
static wc_block *make_block(const Instance *m, int start, wc_error *err)
{
    if (wc_check_parameters(&MODEL, &m->v, err))
        return NULL;
    wc_params *p = parameters_of(&m->v);
    if (!p) {
        wc_fail(err, "out of memory");
        return NULL;
    }
    const wc_block_type *type = MODEL.block_type;
    wc_host host = {m->name, m->resources, MODEL.kind, MODEL.python_module, warn, (void *)m};
    wc_block *b = type->create_hosted ? type->create_hosted(p, &host, err)
                                      : type->create(p, err);
    wc_params_free(p);
    if (!b) return NULL;
    if ((size_t)b->n_in != MODEL.n_in || (size_t)b->n_out != MODEL.n_out) {
        wc_fail(err, "the block has %d inputs and %d outputs, the model description %zu and %zu "
                "(built from other sources?)", b->n_in, b->n_out, MODEL.n_in, MODEL.n_out);
        b->type->destroy(b);
        return NULL;
    }
    if (start) {
        memcpy(b->u, &m->v.reals[MODEL.in0], MODEL.n_in * sizeof(double));
        if (b->type->initialize(b, err)) {
            b->type->destroy(b);
            return NULL;
        }
    }
    return b;
}

void wc_publish(Instance *m)
{
    memcpy(&m->v.reals[MODEL.out0], m->block->y, MODEL.n_out * sizeof(double));
}

static void replace_block(Instance *m, wc_block *b)
{
    if (m->block) m->block->type->destroy(m->block);
    m->block = b;
    wc_publish(m);
}

/* BlockShell._build: the block for the current values, which then count as built */
int wc_rebuild(Instance *m, wc_error *err)
{
    wc_block *b = make_block(m, 1, err);
    if (!b) return -1;
    replace_block(m, b);
    if (wc_params_copy(&m->built, &m->v)) return wc_fail(err, "out of memory");
    return 0;
}

/* the whole instance as after fmi2Instantiate: start values, the default block */
int wc_start_over(Instance *m, wc_error *err)
{
    if (values_start(&m->v)) return wc_fail(err, "out of memory");
    wc_block *b = make_block(m, 0, err);
    if (!b) return -1;
    replace_block(m, b);
    if (wc_params_copy(&m->built, &m->v)) return wc_fail(err, "out of memory");
    m->t = 0.0;
    m->running = m->dirty = 0;
    return 0;
}

void wc_free_instance(Instance *m)
{
    if (m->block) m->block->type->destroy(m->block);
    wc_values_free(&m->v, MODEL.n_variables);
    wc_values_free(&m->built, MODEL.n_variables);
    free(m->name);
    free(m->resources);
    free(m);
}

/* "file:///a/b%20c/" -> "/a/b c" (also file:/a and file://localhost/a); NULL if not a file URI */
char *wc_uri_to_path(const char *uri)
{
    const char *p = uri;
    if (!p) return NULL;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
    else return NULL;
    char *out = malloc(strlen(p) + 1);
    if (!out) return NULL;
    size_t n = 0;
    for (; *p; p++) {
        int hi, lo;
        if (*p == '%' && sscanf(p + 1, "%1x%1x", &hi, &lo) == 2) {
            out[n++] = (char)(hi * 16 + lo);
            p += 2;
        } else {
            out[n++] = *p;
        }
    }
    while (n > 1 && out[n - 1] == '/') n--;
    out[n] = '\0';
    return out;
}

/* ---- checks of calls and value references ------------------------------------------------ */

int wc_refused(Instance *m, const char *what, unsigned allowed)
{
    if (allowed & (1u << m->mode)) return 0;
    wc_log(m, fmi2Error, "%s is not allowed in %s", what, wc_mode_names[m->mode]);
    return 1;
}

int wc_bad_references(Instance *m, const char *what, const fmi2ValueReference vr[], size_t n,
                          char type, int setting)
{
    const char *tname = type == 'R' ? "a Real" : type == 'I' ? "an Integer"
                      : type == 'B' ? "a Boolean" : "a String";
    if (n > 0 && !vr) {
        wc_log(m, fmi2Error, "%s: no value reference array for %zu values", what, n);
        return 1;
    }
    for (size_t k = 0; k < n; k++) {
        fmi2ValueReference r = vr[k];
        if (r >= MODEL.n_variables) {
            wc_log(m, fmi2Error, "%s: value reference %u does not exist (this FMU has 0..%d)",
                  what, r, (int)MODEL.n_variables - 1);
            return 1;
        }
        const wc_variable *x = &MODEL.variables[r];
        if (x->type != type) {
            wc_log(m, fmi2Error, "%s: variable %s (value reference %u) is not %s", what, x->name,
                  r, tname);
            return 1;
        }
        if (setting) {
            const char *why = NULL;
            if (x->causality == 'p') {
                if (m->mode != INSTANTIATED && m->mode != INIT_MODE)
                    why = "it is a fixed parameter and initialization is over";
            } else if (x->causality != 'i') {
                why = x->causality == 'o' ? "it is an output" : "only inputs and parameters can be set";
            }
            if (why) {
                wc_log(m, fmi2Error, "%s: variable %s (value reference %u) cannot be set: %s",
                      what, x->name, r, why);
                return 1;
            }
        }
    }
    return 0;
}

