/* The FMU state functions of the compiled FMUs (the whole state as JSON, fmi2state.c), the
 * status queries, and what these FMUs do not do (their capability flags say so). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2instance.h"

typedef struct {
    char *json;
    size_t size;
} State;

/* the instance's state as JSON (BlockShell.get_state); NULL with the message */
static char *state_json(Instance *m, size_t *size, wc_error *err)
{
    const wc_block *b = m->block;
    size_t bytes = wc_block_state_size(b);
    int json = b->type->state_is_json;
    if (!json && bytes % sizeof(double)) {
        wc_fail(err, "the %s block's state is %zu bytes, not a whole number of doubles",
                MODEL.kind, bytes);
        return NULL;
    }
    if (json && bytes == 0) {
        wc_fail(err, "the %s block gave no state", MODEL.kind);
        return NULL;
    }
    wc_state s = {0};
    s.n_block = bytes / sizeof(double);
    void *buf = malloc(bytes + sizeof(double));
    if (!buf) {
        wc_fail(err, "out of memory");
        return NULL;
    }
    wc_block_get_state(b, buf);
    if (json) {
        ((char *)buf)[bytes] = '\0';
        s.block_json = buf;
    } else {
        s.block = buf;
        s.n_groups = b->n_groups;
        s.group_size = b->group_size;
        s.group_int = b->group_int;
    }
    s.inputs = &m->v.reals[MODEL.in0];
    s.n_inputs = MODEL.n_in;
    s.params = m->v;
    s.n_params = MODEL.n_params;
    s.t = m->t;
    s.running = m->running;
    char *text = wc_state_to_json(&s, MODEL.variables, size);
    free(buf);
    if (!text) wc_fail(err, "out of memory");
    return text;
}

/* BlockShell.set_state: parameters and inputs, the block again if they were other parameters,
 * the time, then the block's state and its outputs */
static int restore(Instance *m, const State *st, wc_error *err)
{
    wc_state s;
    int rc = wc_state_from_json(st->json, st->size, MODEL.variables, MODEL.n_params, &s, err);
    if (!rc && (s.n_inputs != MODEL.n_in || s.n_params_found != MODEL.n_params))
        rc = wc_fail(err, "the state has %zu parameter values and %zu inputs, this FMU has %zu "
                     "parameter values and %zu inputs", s.n_params_found, s.n_inputs, MODEL.n_params,
                     MODEL.n_in);
    if (!rc) {
        rc = wc_params_copy(&m->v, &s.params);
        memcpy(&m->v.reals[MODEL.in0], s.inputs, MODEL.n_in * sizeof(double));
        if (!rc && !wc_params_equal(&m->v, &m->built)) rc = wc_rebuild(m, err);
    }
    if (!rc && m->block->type->state_is_json) {
        rc = m->block->type->set_state(m->block, s.block_json, err);
    } else if (!rc && !s.block_is_doubles) {
        rc = wc_fail(err, "not a state of a wavecosim FMU (its block entry is not a list of "
                     "numbers)");
    } else if (!rc) {
        wc_block *b = m->block;
        size_t bytes = wc_block_state_size(b);
        if (bytes != s.n_block * sizeof(double))
            rc = wc_fail(err, "the state's block has %zu values, this %s block %zu", s.n_block,
                         MODEL.kind, bytes / sizeof(double));
        else
            rc = wc_block_set_state(b, s.block, err);
    }
    if (!rc) {
        m->t = s.t;
        m->running = s.running;
        m->dirty = 0;
        wc_publish(m);
    }
    wc_state_clear(&s);
    return rc;
}

FMI2_EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ENTER("fmi2GetFMUstate", ANY);
    if (!FMUstate) {
        wc_log(m, fmi2Error, "fmi2GetFMUstate: no place for the state (FMUstate is NULL)");
        return fmi2Error;
    }
    wc_error err = {""};
    size_t size;
    char *json = state_json(m, &size, &err);
    if (!json) return wc_failed(m, what_, &err);
    State *s = (State *)*FMUstate;
    if (!s) s = calloc(1, sizeof(State));
    if (!s) {
        free(json);
        wc_log(m, fmi2Error, "fmi2GetFMUstate: out of memory");
        return fmi2Error;
    }
    free(s->json);
    s->json = json;
    s->size = size;
    *FMUstate = s;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    ENTER("fmi2SetFMUstate", ANY);
    const State *s = (const State *)FMUstate;
    if (!s || !s->json) {
        wc_log(m, fmi2Error, "fmi2SetFMUstate: no state given");
        return fmi2Error;
    }
    Mode before = m->mode;
    wc_error err = {""};
    if (restore(m, s, &err)) {
        wc_log(m, fmi2Error, "fmi2SetFMUstate: %s: %s", m->name, err.text);
        if (before != INSTANTIATED) m->mode = ERROR_STATE;
        return fmi2Error;
    }
    /* FMI: a restored state leaves the error state */
    m->mode = m->running ? STEP_MODE : before == INSTANTIATED ? INSTANTIATED : INIT_MODE;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    if (!c) return fmi2Error;
    if (!FMUstate || !*FMUstate) return fmi2OK;
    State *s = (State *)*FMUstate;
    free(s->json);
    free(s);
    *FMUstate = NULL;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate,
                                                  size_t *size)
{
    ENTER("fmi2SerializedFMUstateSize", ANY);
    const State *s = (const State *)FMUstate;
    if (!s || !s->json || !size) {
        wc_log(m, fmi2Error, "%s: no state given", what_);
        return fmi2Error;
    }
    *size = s->size;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                             fmi2Byte serializedState[], size_t size)
{
    ENTER("fmi2SerializeFMUstate", ANY);
    const State *s = (const State *)FMUstate;
    if (!s || !s->json) {
        wc_log(m, fmi2Error, "%s: no state given", what_);
        return fmi2Error;
    }
    if (size != s->size) {
        wc_log(m, fmi2Error, "fmi2SerializeFMUstate: buffer of %zu bytes, the state has %zu "
               "(ask fmi2SerializedFMUstateSize)", size, s->size);
        return fmi2Error;
    }
    memcpy(serializedState, s->json, size);
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                               size_t size, fmi2FMUstate *FMUstate)
{
    ENTER("fmi2DeSerializeFMUstate", ANY);
    if (!FMUstate || (size > 0 && !serializedState)) {
        wc_log(m, fmi2Error, "fmi2DeSerializeFMUstate: no %s given",
               FMUstate ? "serialized state" : "place for the state");
        return fmi2Error;
    }
    wc_state check;     /* read now, so that a foreign blob is refused here */
    wc_error err = {""};
    int rc = wc_state_from_json(serializedState, size, MODEL.variables, MODEL.n_params, &check,
                                &err);
    wc_state_clear(&check);
    if (rc) return wc_failed(m, what_, &err);
    State *s = (State *)*FMUstate;
    if (!s) s = calloc(1, sizeof(State));
    char *json = malloc(size + 1);
    if (!s || !json) {
        free(json);
        if (s != *FMUstate) free(s);
        wc_log(m, fmi2Error, "%s: out of memory", what_);
        return fmi2Error;
    }
    memcpy(json, serializedState, size);
    json[size] = '\0';
    free(s->json);
    s->json = json;
    s->size = size;
    *FMUstate = s;
    return fmi2OK;
}

/* ---- status queries, and what these FMUs do not do --------------------------------------- */

static fmi2Status unsupported(fmi2Component c, const char *what, const char *flag)
{
    Instance *m = (Instance *)c;
    if (m) wc_log(m, fmi2Error, "%s is not supported (%s)", what, flag);
    return fmi2Error;
}

FMI2_EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    if (s != fmi2LastSuccessfulTime || !value)
        return unsupported(c, "fmi2GetRealStatus other than fmi2LastSuccessfulTime", "no pending steps");
    ENTER("fmi2GetRealStatus", ANY);
    *value = m->t;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Boolean *value)
{
    if (!c) return fmi2Error;
    if (s != fmi2Terminated || !value)
        return unsupported(c, "fmi2GetBooleanStatus other than fmi2Terminated", "no pending steps");
    *value = fmi2False;   /* the model never asks to end the simulation */
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s, (void)value;
    return unsupported(c, "fmi2GetStatus", "fmi2DoStep never returns fmi2Pending");
}

FMI2_EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Integer *value)
{
    (void)s, (void)value;
    return unsupported(c, "fmi2GetIntegerStatus", "no integer status kinds in FMI 2.0");
}

FMI2_EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s,
                                           fmi2String *value)
{
    (void)s, (void)value;
    return unsupported(c, "fmi2GetStringStatus", "fmi2DoStep never returns fmi2Pending");
}

FMI2_EXPORT fmi2Status fmi2CancelStep(fmi2Component c)
{
    return unsupported(c, "fmi2CancelStep", "fmi2DoStep never runs asynchronously");
}

FMI2_EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                                    size_t nu, const fmi2ValueReference z[],
                                                    size_t nz, const fmi2Real du[], fmi2Real dz[])
{
    (void)u, (void)nu, (void)z, (void)nz, (void)du, (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative = false");
}

FMI2_EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                   size_t nvr, const fmi2Integer order[],
                                                   const fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs = false");
}

FMI2_EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                    size_t nvr, const fmi2Integer order[],
                                                    fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder = 0");
}
