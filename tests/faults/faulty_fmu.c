/* A minimal FMI 2.0 co-simulation FMU that fails on demand (fault-injection tests).
 *
 * Variables (value references as in the modelDescription.xml written by conftest.py):
 *   0  u        Real input, start 0.5
 *   1  y        Real output, y = u + n after the n-th completed fmi2DoStep (y = u before any)
 *   2  fail_at  Integer parameter: the fmi2DoStep with step index k == fail_at (k = 0, 1, ...)
 *               logs "step <k> (t = <t>): injected fault (fail_at = <k>)" and fails (-1: never)
 *   3  nan_at   Integer parameter: from step index k == nan_at on, y = NaN (-1: never)
 *   4  mode     Integer parameter: how the fault at fail_at shows
 *               0 fmi2DoStep returns fmi2Error    1 fmi2DoStep returns fmi2Discard
 *               2 fmi2Terminate returns fmi2Error (fail_at is then unused)
 *               3 fmi2ExitInitializationMode returns fmi2Error
 * Its state (u, t, steps and the parameters) can be got, set and serialized, so the engine's
 * compiled loop, which rewinds to a stop inside a block, takes it as it takes any FMU.
 *
 * Build: gcc -shared -fPIC -O2 -I fmus/native -o <modelIdentifier>.so faulty_fmu.c
 */

#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_types.h"   /* fmus/native: the FMI 2.0 types, shared with the FMU shell */

#define EXPORT FMI2_EXPORT
#define GUID "{8c4e810f-3df3-4a00-8276-176fa3c9f000}"

enum { VR_U, VR_Y, VR_FAIL_AT, VR_NAN_AT, VR_MODE, N_VR };

typedef struct {
    fmi2CallbackFunctions cb;   /* a copy: the caller's struct need not outlive us */
    char *name;
    int logging;
    double u;
    int steps;                  /* completed fmi2DoStep calls */
    int fail_at, nan_at, mode;
    double time;
} Model;

#define LOG(m, status, category, ...)                                                          \
    do {                                                                                        \
        if ((m)->cb.logger)                                                                     \
            (m)->cb.logger((m)->cb.componentEnvironment, (m)->name, status, category,          \
                           __VA_ARGS__);                                                        \
    } while (0)

static double output_y(const Model *m) {
    if (m->nan_at >= 0 && m->steps > m->nan_at) return NAN;  /* step nan_at and later */
    return m->u + m->steps;
}

/* ---- common functions ---- */
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    ((Model *)c)->logging = on;
    return fmi2OK;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                                     fmi2String resourceLocation,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean loggingOn) {
    (void)resourceLocation; (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    if (fmuType != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logError",
                              "Expected fmuType = fmi2CoSimulation and guid = %s but was %d and %s.",
                              GUID, (int)fmuType, guid ? guid : "(null)");
        return NULL;
    }
    Model *m = (Model *)functions->allocateMemory(1, sizeof(Model));
    if (!m) return NULL;
    memcpy((void *)&m->cb, functions, sizeof(fmi2CallbackFunctions));
    const char *name = instanceName ? instanceName : "";
    m->name = (char *)functions->allocateMemory(strlen(name) + 1, 1);
    if (!m->name) { functions->freeMemory(m); return NULL; }
    strcpy(m->name, name);
    m->logging = loggingOn;
    m->u = 0.5;
    m->fail_at = -1;
    m->nan_at = -1;
    m->mode = 0;
    return m;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    Model *m = (Model *)c;
    if (!m) return;
    fmi2CallbackFreeMemory release = m->cb.freeMemory;
    release(m->name);
    release(m);
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol,
                                      fmi2Real start, fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Model *)c)->time = start;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Model *m = (Model *)c;
    if (m->mode == 3) {
        LOG(m, fmi2Error, "logError", "injected fault in fmi2ExitInitializationMode (mode = 3)");
        return fmi2Error;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    Model *m = (Model *)c;
    if (m->mode == 2) {
        LOG(m, fmi2Error, "logError", "injected fault in fmi2Terminate after %d steps (mode = 2)",
            m->steps);
        return fmi2Error;
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    Model *m = (Model *)c;
    m->u = 0.5; m->steps = 0; m->fail_at = -1; m->nan_at = -1; m->mode = 0; m->time = 0.0;
    return fmi2OK;
}

/* ---- getters and setters ---- */
EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_U: value[i] = m->u; break;
        case VR_Y: value[i] = output_y(m); break;
        default:
            LOG(m, fmi2Error, "logError", "fmi2GetReal: %u is not a Real value reference", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_FAIL_AT: value[i] = m->fail_at; break;
        case VR_NAN_AT: value[i] = m->nan_at; break;
        case VR_MODE: value[i] = m->mode; break;
        default:
            LOG(m, fmi2Error, "logError", "fmi2GetInteger: %u is not an Integer value reference", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    (void)vr; (void)value;
    if (n == 0) return fmi2OK;
    LOG((Model *)c, fmi2Error, "logError", "fmi2GetBoolean: there are no Boolean variables");
    return fmi2Error;
}

EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    (void)vr; (void)value;
    if (n == 0) return fmi2OK;
    LOG((Model *)c, fmi2Error, "logError", "fmi2GetString: there are no String variables");
    return fmi2Error;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_U) {
            LOG(m, fmi2Error, "logError", "fmi2SetReal: %u is not the input u (0)", vr[i]);
            return fmi2Error;
        }
        m->u = value[i];
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    Model *m = (Model *)c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_FAIL_AT: m->fail_at = value[i]; break;
        case VR_NAN_AT: m->nan_at = value[i]; break;
        case VR_MODE: m->mode = value[i]; break;
        default:
            LOG(m, fmi2Error, "logError", "fmi2SetInteger: %u is not an Integer parameter", vr[i]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    (void)vr; (void)value;
    if (n == 0) return fmi2OK;
    LOG((Model *)c, fmi2Error, "logError", "fmi2SetBoolean: there are no Boolean variables");
    return fmi2Error;
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    (void)vr; (void)value;
    if (n == 0) return fmi2OK;
    LOG((Model *)c, fmi2Error, "logError", "fmi2SetString: there are no String variables");
    return fmi2Error;
}

/* ---- the state: what the next steps depend on (so the compiled loop can rewind) ---- */
typedef struct {
    double u, time;
    int steps, fail_at, nan_at, mode;
} Saved;

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Model *m = (Model *)c;
    Saved *s = *state ? (Saved *)*state : malloc(sizeof(Saved));
    if (!s) return fmi2Error;
    *s = (Saved){m->u, m->time, m->steps, m->fail_at, m->nan_at, m->mode};
    *state = s;
    return fmi2OK;
}
EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Model *m = (Model *)c;
    const Saved *s = (const Saved *)state;
    if (!s) return fmi2Error;
    m->u = s->u; m->time = s->time; m->steps = s->steps;
    m->fail_at = s->fail_at; m->nan_at = s->nan_at; m->mode = s->mode;
    return fmi2OK;
}
EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    if (state) { free(*state); *state = NULL; }
    return fmi2OK;
}
EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s;
    *n = sizeof(Saved);
    return fmi2OK;
}
EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {
    (void)c;
    if (!s || n < sizeof(Saved)) return fmi2Error;
    memcpy(b, s, sizeof(Saved));
    return fmi2OK;
}
EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) {
    (void)c;
    if (n != sizeof(Saved)) return fmi2Error;
    Saved *saved = malloc(sizeof(Saved));
    if (!saved) return fmi2Error;
    memcpy(saved, b, sizeof(Saved));
    *s = saved;
    return fmi2OK;
}

/* ---- optional capabilities: declared false in the model description ---- */
#define UNSUPPORTED(c, what)                                                                   \
    do {                                                                                        \
        LOG((Model *)(c), fmi2Error, "logError", "%s is not supported", what);                \
        return fmi2Error;                                                                       \
    } while (0)

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference z[], size_t nz,
                                               const fmi2ValueReference v[], size_t nv,
                                               const fmi2Real dv[], fmi2Real dz[]) {
    (void)z; (void)nz; (void)v; (void)nv; (void)dv; (void)dz;
    UNSUPPORTED(c, "fmi2GetDirectionalDerivative");
}
EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    UNSUPPORTED(c, "fmi2SetRealInputDerivatives");
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    UNSUPPORTED(c, "fmi2GetRealOutputDerivatives");
}

/* ---- co-simulation ---- */
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    (void)noSetPrior;
    Model *m = (Model *)c;
    int k = m->steps;
    if ((m->mode == 0 || m->mode == 1) && k == m->fail_at) {
        LOG(m, m->mode == 0 ? fmi2Error : fmi2Discard, "logError",
            "step %d (t = %g): injected fault (fail_at = %d)", k, t, m->fail_at);
        return m->mode == 0 ? fmi2Error : fmi2Discard;
    }
    m->steps = k + 1;
    m->time = t + h;
    return fmi2OK;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) { UNSUPPORTED(c, "fmi2CancelStep"); }

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value; UNSUPPORTED(c, "fmi2GetStatus");
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Model *m = (Model *)c;
    if (s == fmi2LastSuccessfulTime) { *value = m->time; return fmi2OK; }
    UNSUPPORTED(c, "fmi2GetRealStatus for this status kind");
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)s; (void)value; UNSUPPORTED(c, "fmi2GetIntegerStatus");
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    (void)s; (void)value; UNSUPPORTED(c, "fmi2GetBooleanStatus");
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)s; (void)value; UNSUPPORTED(c, "fmi2GetStringStatus");
}
