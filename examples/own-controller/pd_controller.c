/* pd_controller: a joint PD controller for one joint, as an FMI 2.0 co-simulation FMU.
 *
 * A sampled controller: fmi2DoStep(t, h) computes the torque from the inputs as they are at t
 * (set before the call) and holds it over the step; the outputs after the step are that
 * torque. After fmi2ExitInitializationMode (before the first step) the torque is computed the
 * same way from the initial inputs.
 *
 *   tau = K (q_ref - q) + B (qd_ref - qd)   mode 1 (PD)
 *   tau = K (q_ref - q)                     mode 2 (P only)
 *   tau = 0                                 mode 0 (off)
 * then, when limit is true, clipped to [-tau_max, tau_max].
 *
 * Variables (value reference, name, type, causality; units in the model description):
 *   0 K        Real     parameter  1000 N.m/rad, min 0     stiffness
 *   1 B        Real     parameter  40 N.m.s/rad, min 0     damping
 *   2 mode     Integer  parameter  1, [0, 2]               0 off, 1 PD, 2 P only
 *   3 limit    Boolean  parameter  false                   saturate |tau| at tau_max
 *   4 tau_max  Real     parameter  100 N.m, min 0          torque limit
 *   5 q        Real     input      0 rad                   measured joint position
 *   6 qd       Real     input      0 rad/s                 measured joint velocity
 *   7 q_ref    Real     input      0 rad                   reference position
 *   8 qd_ref   Real     input      0 rad/s                 reference velocity
 *   9 tau      Real     output     N.m                     joint torque (held over a step)
 *  10 saturated   Boolean output                           tau was clipped at the last update
 *  11 n_saturated Integer output                           number of steps whose tau was clipped
 *
 * The parameters are tunable: a change takes effect at the next step. A parameter outside its
 * range, or a non-finite input at fmi2DoStep, is refused (fmi2Error, with a logged message).
 * The FMU state (get, set, serialize) holds all of it, the counter included.
 *
 * Standalone: the FMI 2.0 declarations it needs are written out below. Build with
 * build_fmu.py next to this file, or by hand:
 *   cc -shared -fPIC -O2 -o pd_controller.so pd_controller.c -lm
 */

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

/* ---- FMI 2.0 (fmi2TypesPlatform.h, fmi2FunctionTypes.h): what this FMU uses ---- */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef void *fmi2FMUstate;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Integer;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;
typedef char fmi2Byte;
#define fmi2True 1
#define fmi2False 0

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;
typedef enum { fmi2DoStepStatus, fmi2PendingStatus, fmi2LastSuccessfulTime, fmi2Terminated } fmi2StatusKind;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String,
                                   fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);
typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

#if defined(_WIN32)
#define EXPORT __declspec(dllexport)
#else
#define EXPORT __attribute__((visibility("default")))
#endif

#define GUID "{0f6c1d2e-3a4b-4c5d-8e9f-a0b1c2d3e4f5}"  /* the same literal as in build_fmu.py */

/* ---- the controller ---- */
enum { VR_K, VR_B, VR_MODE, VR_LIMIT, VR_TAU_MAX, VR_Q, VR_QD, VR_Q_REF, VR_QD_REF,
       VR_TAU, VR_SATURATED, VR_N_SATURATED, N_VR };
typedef enum { INSTANTIATED, INITIALIZATION, STEPPING, TERMINATED } Phase;

static const char *const NAMES[N_VR] = {"K", "B", "mode", "limit", "tau_max", "q", "qd",
                                        "q_ref", "qd_ref", "tau", "saturated", "n_saturated"};

typedef struct {   /* all of the controller: what an FMU state saves */
    double K, B, tau_max, q, qd, q_ref, qd_ref, tau, time;
    int32_t mode, limit, saturated, n_saturated, phase;
} State;

typedef struct {
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory alloc;
    fmi2CallbackFreeMemory release;
    fmi2ComponentEnvironment env;
    char name[64];
    int logging;
    State s;
} Controller;

#define LOG_ERROR(c, ...)                                                                      \
    do {                                                                                        \
        if ((c)->logger)                                                                        \
            (c)->logger((c)->env, (c)->name, fmi2Error, "logStatusError", __VA_ARGS__);         \
    } while (0)

static void defaults(State *s) {
    memset(s, 0, sizeof *s);
    s->K = 1000.0; s->B = 40.0; s->mode = 1; s->limit = 0; s->tau_max = 100.0;
    s->phase = INSTANTIATED;
}

/* the torque from the inputs as they are now; returns whether it was clipped */
static int control(State *s) {
    double tau;
    if (s->mode == 1) tau = s->K * (s->q_ref - s->q) + s->B * (s->qd_ref - s->qd);
    else if (s->mode == 2) tau = s->K * (s->q_ref - s->q);
    else tau = 0.0;
    int clipped = 0;
    if (s->limit) {
        if (tau > s->tau_max) { tau = s->tau_max; clipped = 1; }
        else if (tau < -s->tau_max) { tau = -s->tau_max; clipped = 1; }
    }
    s->tau = tau;
    s->saturated = clipped;
    return clipped;
}

static const char *name_of(fmi2ValueReference vr) { return vr < N_VR ? NAMES[vr] : "?"; }

/* ---- common functions ---- */
EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)n; (void)cats;
    ((Controller *)c)->logging = on != fmi2False;
    return fmi2OK;
}

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String guid,
                                     fmi2String resourceLocation,
                                     const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                                     fmi2Boolean loggingOn) {
    (void)resourceLocation; (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    const char *name = instanceName ? instanceName : "";
    if (fmuType != fmi2CoSimulation || !guid || strcmp(guid, GUID) != 0) {
        if (functions->logger)
            functions->logger(functions->componentEnvironment, name, fmi2Error, "logStatusError",
                              "pd_controller: expected co-simulation and GUID %s, got type %d"
                              " and GUID %s", GUID, (int)fmuType, guid ? guid : "(null)");
        return NULL;
    }
    Controller *c = (Controller *)functions->allocateMemory(1, sizeof(Controller));
    if (!c) return NULL;
    c->logger = functions->logger;
    c->alloc = functions->allocateMemory;
    c->release = functions->freeMemory;
    c->env = functions->componentEnvironment;
    c->logging = loggingOn != fmi2False;
    strncpy(c->name, name, sizeof c->name - 1);
    defaults(&c->s);
    control(&c->s);
    return c;
}

EXPORT void fmi2FreeInstance(fmi2Component c) {
    Controller *ctl = (Controller *)c;
    if (ctl) ctl->release(ctl);
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol,
                                      fmi2Real start, fmi2Boolean stopDef, fmi2Real stop) {
    (void)tolDef; (void)tol; (void)stopDef; (void)stop;
    ((Controller *)c)->s.time = start;
    return fmi2OK;
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Controller *ctl = (Controller *)c;
    if (ctl->s.phase != INSTANTIATED) {
        LOG_ERROR(ctl, "fmi2EnterInitializationMode is only allowed after fmi2Instantiate");
        return fmi2Error;
    }
    ctl->s.phase = INITIALIZATION;
    return fmi2OK;
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Controller *ctl = (Controller *)c;
    if (ctl->s.phase != INITIALIZATION) {
        LOG_ERROR(ctl, "fmi2ExitInitializationMode outside initialization mode");
        return fmi2Error;
    }
    ctl->s.n_saturated = 0;
    control(&ctl->s);   /* the torque before the first step: from the initial inputs */
    ctl->s.phase = STEPPING;
    return fmi2OK;
}

EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    ((Controller *)c)->s.phase = TERMINATED;
    return fmi2OK;
}

EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    Controller *ctl = (Controller *)c;
    defaults(&ctl->s);
    control(&ctl->s);
    return fmi2OK;
}

/* ---- getters and setters ---- */
EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[]) {
    Controller *ctl = (Controller *)c;
    const State *s = &ctl->s;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_K: value[i] = s->K; break;
        case VR_B: value[i] = s->B; break;
        case VR_TAU_MAX: value[i] = s->tau_max; break;
        case VR_Q: value[i] = s->q; break;
        case VR_QD: value[i] = s->qd; break;
        case VR_Q_REF: value[i] = s->q_ref; break;
        case VR_QD_REF: value[i] = s->qd_ref; break;
        case VR_TAU: value[i] = s->tau; break;
        default:
            LOG_ERROR(ctl, "fmi2GetReal: %u (%s) is not a Real variable", vr[i], name_of(vr[i]));
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer value[]) {
    Controller *ctl = (Controller *)c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_MODE: value[i] = ctl->s.mode; break;
        case VR_N_SATURATED: value[i] = ctl->s.n_saturated; break;
        default:
            LOG_ERROR(ctl, "fmi2GetInteger: %u (%s) is not an Integer variable", vr[i],
                      name_of(vr[i]));
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean value[]) {
    Controller *ctl = (Controller *)c;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_LIMIT: value[i] = ctl->s.limit ? fmi2True : fmi2False; break;
        case VR_SATURATED: value[i] = ctl->s.saturated ? fmi2True : fmi2False; break;
        default:
            LOG_ERROR(ctl, "fmi2GetBoolean: %u (%s) is not a Boolean variable", vr[i],
                      name_of(vr[i]));
            return fmi2Error;
        }
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String value[]) {
    (void)vr; (void)value;
    if (n == 0) return fmi2OK;
    LOG_ERROR((Controller *)c, "fmi2GetString: pd_controller has no String variables");
    return fmi2Error;
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real value[]) {
    Controller *ctl = (Controller *)c;
    for (size_t i = 0; i < n; i++) {   /* all checked first: on an error nothing is set */
        switch (vr[i]) {
        case VR_K: case VR_B: case VR_TAU_MAX:
            if (!(value[i] >= 0.0) || isinf(value[i])) {
                LOG_ERROR(ctl, "fmi2SetReal: %s = %g is out of its range (finite, min 0)",
                          name_of(vr[i]), value[i]);
                return fmi2Error;
            }
            break;
        case VR_Q: case VR_QD: case VR_Q_REF: case VR_QD_REF: break;
        default:
            LOG_ERROR(ctl, "fmi2SetReal: %u (%s) is not a Real parameter or input", vr[i],
                      name_of(vr[i]));
            return fmi2Error;
        }
    }
    State *s = &ctl->s;
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_K: s->K = value[i]; break;
        case VR_B: s->B = value[i]; break;
        case VR_TAU_MAX: s->tau_max = value[i]; break;
        case VR_Q: s->q = value[i]; break;
        case VR_QD: s->qd = value[i]; break;
        case VR_Q_REF: s->q_ref = value[i]; break;
        default: s->qd_ref = value[i]; break;
        }
    }
    if (s->phase != STEPPING) control(s);   /* before the first step: from the inputs now */
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer value[]) {
    Controller *ctl = (Controller *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_MODE) {
            LOG_ERROR(ctl, "fmi2SetInteger: %u (%s) is not an Integer parameter", vr[i],
                      name_of(vr[i]));
            return fmi2Error;
        }
        if (value[i] < 0 || value[i] > 2) {
            LOG_ERROR(ctl, "fmi2SetInteger: mode = %d is out of its range [0, 2]"
                      " (0 off, 1 PD, 2 P only)", value[i]);
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < n; i++) ctl->s.mode = value[i];
    if (ctl->s.phase != STEPPING) control(&ctl->s);
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean value[]) {
    Controller *ctl = (Controller *)c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_LIMIT) {
            LOG_ERROR(ctl, "fmi2SetBoolean: %u (%s) is not a Boolean parameter", vr[i],
                      name_of(vr[i]));
            return fmi2Error;
        }
    }
    for (size_t i = 0; i < n; i++) ctl->s.limit = value[i] != fmi2False;
    if (ctl->s.phase != STEPPING) control(&ctl->s);
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String value[]) {
    (void)vr; (void)value;
    if (n == 0) return fmi2OK;
    LOG_ERROR((Controller *)c, "fmi2SetString: pd_controller has no String variables");
    return fmi2Error;
}

/* ---- co-simulation ---- */
EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior) {
    (void)noSetPrior;
    Controller *ctl = (Controller *)c;
    State *s = &ctl->s;
    if (s->phase != STEPPING) {
        LOG_ERROR(ctl, "fmi2DoStep before fmi2ExitInitializationMode or after fmi2Terminate");
        return fmi2Error;
    }
    const double in[4] = {s->q, s->qd, s->q_ref, s->qd_ref};
    for (int i = 0; i < 4; i++) {
        if (!isfinite(in[i])) {
            LOG_ERROR(ctl, "fmi2DoStep(t = %g): input %s = %g is not finite", t,
                      NAMES[VR_Q + i], in[i]);
            return fmi2Error;
        }
    }
    s->n_saturated += control(s);   /* from the inputs at t, held until t + h */
    s->time = t + h;
    return fmi2OK;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c) {
    LOG_ERROR((Controller *)c, "fmi2CancelStep: pd_controller steps synchronously");
    return fmi2Error;
}

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *value) {
    if (k == fmi2DoStepStatus) { *value = fmi2OK; return fmi2OK; }
    LOG_ERROR((Controller *)c, "fmi2GetStatus: status kind %d is not provided", (int)k);
    return fmi2Discard;
}
EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *value) {
    if (k == fmi2LastSuccessfulTime) { *value = ((Controller *)c)->s.time; return fmi2OK; }
    LOG_ERROR((Controller *)c, "fmi2GetRealStatus: status kind %d is not provided", (int)k);
    return fmi2Discard;
}
EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *value) {
    (void)value;
    LOG_ERROR((Controller *)c, "fmi2GetIntegerStatus: status kind %d is not provided", (int)k);
    return fmi2Discard;
}
EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *value) {
    if (k == fmi2Terminated) { *value = fmi2False; return fmi2OK; }
    LOG_ERROR((Controller *)c, "fmi2GetBooleanStatus: status kind %d is not provided", (int)k);
    return fmi2Discard;
}
EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *value) {
    (void)value;
    LOG_ERROR((Controller *)c, "fmi2GetStringStatus: status kind %d is not provided", (int)k);
    return fmi2Discard;
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                              const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    LOG_ERROR((Controller *)c, "fmi2SetRealInputDerivatives: the inputs are sampled, not interpolated");
    return fmi2Error;
}
EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                               const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)n; (void)order; (void)value;
    LOG_ERROR((Controller *)c, "fmi2GetRealOutputDerivatives: the torque is held (no derivatives)");
    return fmi2Error;
}
EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference z[], size_t nz,
                                               const fmi2ValueReference v[], size_t nv,
                                               const fmi2Real dv[], fmi2Real dz[]) {
    (void)z; (void)nz; (void)v; (void)nv; (void)dv; (void)dz;
    LOG_ERROR((Controller *)c, "fmi2GetDirectionalDerivative is not provided");
    return fmi2Error;
}

/* ---- the FMU state: a copy of State ---- */
EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Controller *ctl = (Controller *)c;
    State *saved = *state ? (State *)*state : (State *)ctl->alloc(1, sizeof(State));
    if (!saved) {
        LOG_ERROR(ctl, "fmi2GetFMUstate: out of memory");
        return fmi2Error;
    }
    memcpy(saved, &ctl->s, sizeof(State));
    *state = saved;
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Controller *ctl = (Controller *)c;
    if (!state) {
        LOG_ERROR(ctl, "fmi2SetFMUstate: NULL state");
        return fmi2Error;
    }
    memcpy(&ctl->s, state, sizeof(State));
    return fmi2OK;
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    if (state && *state) {
        ((Controller *)c)->release(*state);
        *state = NULL;
    }
    return fmi2OK;
}

/* serialized: "pd-1" and the State's bytes (this build's layout, native byte order) */
static const char MAGIC[4] = {'p', 'd', '-', '1'};

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *n) {
    (void)c; (void)state;
    *n = sizeof MAGIC + sizeof(State);
    return fmi2OK;
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte b[], size_t n) {
    if (!state || n < sizeof MAGIC + sizeof(State)) {
        LOG_ERROR((Controller *)c, "fmi2SerializeFMUstate: no state or %zu bytes (need %zu)", n,
                  sizeof MAGIC + sizeof(State));
        return fmi2Error;
    }
    memcpy(b, MAGIC, sizeof MAGIC);
    memcpy(b + sizeof MAGIC, state, sizeof(State));
    return fmi2OK;
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *state) {
    Controller *ctl = (Controller *)c;
    if (n != sizeof MAGIC + sizeof(State) || memcmp(b, MAGIC, sizeof MAGIC) != 0) {
        LOG_ERROR(ctl, "fmi2DeSerializeFMUstate: %zu bytes are not a pd_controller state", n);
        return fmi2Error;
    }
    State *saved = *state ? (State *)*state : (State *)ctl->alloc(1, sizeof(State));
    if (!saved) {
        LOG_ERROR(ctl, "fmi2DeSerializeFMUstate: out of memory");
        return fmi2Error;
    }
    memcpy(saved, b + sizeof MAGIC, sizeof(State));
    *state = saved;
    return fmi2OK;
}
