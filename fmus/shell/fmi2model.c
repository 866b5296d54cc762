/* The FMI 2.0 co-simulation functions of every wavecosim FMU: the one FMI shell of both flavours.
 *
 * The model is one block (wc_block.h): a compiled block (e.g. delay_block.c over the C ports of
 * plant/ and controllers/, no Python at run time) or the Python block (python_block.c, which
 * calls the Python core in the FMU's resources). The variables and the parameter declarations
 * are the tables fmus/cbuild.py generates for the FMU from its modelDescription.xml and from
 * the Parameter objects (wc_fmu_tables.c, the struct wc_fmu_model). The shell owns:
 *
 *   - every parameter is checked, and the block built, when initialization mode is left; a bad
 *     one is logged naming the parameter, its value and the valid range, and
 *     fmi2ExitInitializationMode returns fmi2Error; outputs read during initialization follow
 *     the parameters and inputs set so far;
 *   - a step the block refuses (a non-finite input, a step that is no whole number of sample
 *     periods, a failure of its equations) is logged and fmi2DoStep returns fmi2Error; the
 *     instance is then in FMI's error state (only getters, fmi2SetFMUstate, fmi2Terminate,
 *     fmi2Reset and fmi2FreeInstance) until fmi2SetFMUstate or fmi2Reset;
 *   - value references are checked (existence, type, settable now) and the offender named;
 *   - fmi2GetFMUstate/fmi2SetFMUstate and serialization cover the block's whole state, as JSON
 *     (fmi2state.c); fmi2Fatal is never returned.
 *
 * Build (fmus/cbuild.py does it): gcc -shared -fPIC -O2 -ffp-contract=off -fvisibility=hidden
 *   -Wl,--no-undefined -o <modelIdentifier>.so fmi2model.c fmi2instance.c fmi2state.c
 *   fmi2fmustate.c wc_check.c wc_params.c wc_fmu_tables.c <the block's sources> -lm
 *   (the Python block: python_block.c embed.c, against Python's headers, -ldl -lpthread)
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2instance.h"

/* ---- common functions -------------------------------------------------------------------- */

FMI2_EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
FMI2_EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

FMI2_EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                           const fmi2String categories[])
{
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    int wanted[N_CATEGORIES] = {0};
    for (size_t i = 0; i < n; i++) {
        int k = categories && categories[i] ? wc_category_index(categories[i]) : -1;
        if (k < 0) {
            wc_log(m, fmi2Error, "fmi2SetDebugLogging: unknown log category '%s' (this FMU has "
                   "logStatusWarning, logStatusDiscard, logStatusError, logStatusFatal, logAll)",
                   categories && categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
        wanted[k] = 1;
    }
    m->logging_on = on ? 1 : 0;
    m->all_categories = n == 0;
    memcpy(m->category_on, wanted, sizeof wanted);
    return fmi2OK;
}

FMI2_EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String guid, fmi2String resourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)visible;
    if (!functions) return NULL;
    const char *name = instanceName ? instanceName : "";
#define FAIL(...)                                                                               \
    do {                                                                                        \
        if (functions->logger)                                                                  \
            functions->logger(functions->componentEnvironment, name, fmi2Error,                 \
                              "logStatusError", __VA_ARGS__);                                   \
    } while (0)
    if (fmuType != fmi2CoSimulation) {
        FAIL("fmi2Instantiate: %s is a co-simulation FMU only (fmuType = %d)",
             MODEL.model_identifier, (int)fmuType);
        return NULL;
    }
    if (!guid || strcmp(guid, MODEL.guid) != 0) {
        FAIL("fmi2Instantiate: GUID %s does not match this binary's %s (modelDescription.xml "
             "and binary from different builds?)", guid ? guid : "(null)", MODEL.guid);
        return NULL;
    }
    Instance *m = calloc(1, sizeof(Instance));
    if (!m) return NULL;
    memcpy((void *)&m->cb, functions, sizeof(fmi2CallbackFunctions));
    m->name = strdup(name);
    m->resources = wc_uri_to_path(resourceLocation);   /* the Python flavour's core is there */
    m->logging_on = loggingOn ? 1 : 0;
    m->all_categories = 1;
    m->mode = INSTANTIATED;
    wc_error err = {""};
    if (!m->name || wc_values_new(&m->v, MODEL.n_variables)
        || wc_values_new(&m->built, MODEL.n_variables) || wc_start_over(m, &err)) {
        FAIL("fmi2Instantiate: %s", err.text[0] ? err.text : "out of memory");
        wc_free_instance(m);
        return NULL;
    }
    return m;
#undef FAIL
}

FMI2_EXPORT void fmi2FreeInstance(fmi2Component c)
{
    if (c) wc_free_instance((Instance *)c);
}

FMI2_EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    ENTER("fmi2SetupExperiment", BIT(INSTANTIATED));
    m->t = startTime;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ENTER("fmi2EnterInitializationMode", BIT(INSTANTIATED));
    m->mode = INIT_MODE;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ENTER("fmi2ExitInitializationMode", BIT(INIT_MODE));
    wc_error err = {""};
    if (wc_rebuild(m, &err)) {   /* the message names the parameter, its value and the range */
        wc_log(m, fmi2Error, "%s: %s", m->name, err.text);
        m->mode = ERROR_STATE;
        return fmi2Error;
    }
    m->running = 1;
    m->dirty = 0;
    m->mode = STEP_MODE;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2Terminate(fmi2Component c)
{
    ENTER("fmi2Terminate", BIT(INIT_MODE) | BIT(STEP_MODE) | BIT(ERROR_STATE));
    m->mode = TERMINATED;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2Reset(fmi2Component c)
{
    ENTER("fmi2Reset", ANY);
    wc_error err = {""};
    if (wc_start_over(m, &err)) {
        m->mode = ERROR_STATE;
        return wc_failed(m, what_, &err);
    }
    m->mode = INSTANTIATED;
    return fmi2OK;
}

/* ---- getting and setting variables ------------------------------------------------------- */

/* outputs read during initialization follow the parameters and inputs set so far (a failure
 * is reported when initialization mode is left) */
static void follow_values(Instance *m)
{
    if (m->dirty && !m->running) {
        wc_error ignored;
        wc_rebuild(m, &ignored);
        m->dirty = 0;
    }
}

FMI2_EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[])
{
    ENTER("fmi2GetReal", ANY);
    if (wc_bad_references(m, what_, vr, nvr, 'R', 0)) return fmi2Error;
    follow_values(m);
    for (size_t k = 0; k < nvr; k++) value[k] = m->v.reals[vr[k]];
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Integer value[])
{
    ENTER("fmi2GetInteger", ANY);
    if (wc_bad_references(m, what_, vr, nvr, 'I', 0)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) value[k] = m->v.ints[vr[k]];
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Boolean value[])
{
    ENTER("fmi2GetBoolean", ANY);
    (void)value;
    return wc_bad_references(m, what_, vr, nvr, 'B', 0) ? fmi2Error : fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[])
{
    ENTER("fmi2GetString", ANY);
    if (wc_bad_references(m, what_, vr, nvr, 'S', 0)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) value[k] = m->v.strings[vr[k]];
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[])
{
    ENTER("fmi2SetReal", SETTABLE);
    if (wc_bad_references(m, what_, vr, nvr, 'R', 1)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) m->v.reals[vr[k]] = value[k];
    if (!m->running) m->dirty = 1;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Integer value[])
{
    ENTER("fmi2SetInteger", SETTABLE);
    if (wc_bad_references(m, what_, vr, nvr, 'I', 1)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) m->v.ints[vr[k]] = value[k];
    m->dirty = 1;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[])
{
    ENTER("fmi2SetBoolean", SETTABLE);
    (void)value;
    return wc_bad_references(m, what_, vr, nvr, 'B', 1) ? fmi2Error : fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[])
{
    ENTER("fmi2SetString", SETTABLE);
    if (wc_bad_references(m, what_, vr, nvr, 'S', 1)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++)
        if (wc_values_set_string(&m->v, vr[k], value[k])) {
            wc_log(m, fmi2Error, "%s: out of memory", what_);
            return fmi2Error;
        }
    m->dirty = 1;
    return fmi2OK;
}

/* ---- stepping ---------------------------------------------------------------------------- */

FMI2_EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER("fmi2DoStep", BIT(STEP_MODE));
    wc_block *b = m->block;
    const double *u = &m->v.reals[MODEL.in0];
    wc_error err = {""};
    memcpy(b->u, u, MODEL.n_in * sizeof(double));
    int rc = 0;
    for (size_t k = 0; k < MODEL.n_in && !rc; k++)   /* Block.check_inputs */
        if (!isfinite(u[k]))
            rc = wc_fail(&err, "%s: input %s = %s is not finite", MODEL.kind,
                         MODEL.variables[MODEL.in0 + k].name,
                         isnan(u[k]) ? "nan" : u[k] > 0 ? "inf" : "-inf");
    if (!rc) rc = b->type->step(b, communicationStepSize, &err);
    if (rc) {
        wc_log(m, fmi2Error, "%s: step at t = %.10g s, h = %g s failed: %s", m->name,
               currentCommunicationPoint, communicationStepSize, err.text);
        m->mode = ERROR_STATE;
        return fmi2Error;
    }
    wc_publish(m);
    m->t = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}

