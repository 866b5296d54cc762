/* A minimal FMI 2.0 co-simulation host in plain C, with no Python linked in: it loads an FMU's
 * linux64 binary the way a non-Python tool (Simulink, Dymola, libcosim's C++ CLI) would, so that
 * wavecosim's FMI shell has to start its own embedded interpreter.
 *
 * Usage: c_host <unzipped_fmu_dir> <modelIdentifier> <guid> <n_steps> <step_size> <vr>...
 *
 * Runs fmi2Instantiate (resources at file://<dir>/resources), fmi2SetupExperiment (start 0),
 * fmi2EnterInitializationMode, fmi2ExitInitializationMode, then <n_steps> fmi2DoStep of
 * <step_size>, printing after each step the Real values of the given value references (%.17g,
 * separated by spaces, one line per step) to stdout; then fmi2Terminate and fmi2FreeInstance.
 * The FMU's log goes to stderr as "[status] category: message". Any status above fmi2Warning:
 * the function name and the status go to stderr and the exit code is 1.
 *
 * C_HOST_BAD_STEP=1: the first step is step_size * 1.5 and must be refused with fmi2Error
 * (status 3): prints "refused with status 3" and exits 0 if it is, exits 1 otherwise.
 *
 * Build: gcc -O2 -Wall -Wextra -Werror -I fmus/native -o c_host c_host.c -ldl
 */

#include <dlfcn.h>
#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define HOST_LOG_INSTANCE 0
#include "fmi2_types.h"
#include "host_log.h"

typedef fmi2Component (*T_fmi2Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                           const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef void (*T_fmi2FreeInstance)(fmi2Component);
typedef fmi2Status (*T_fmi2SetupExperiment)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                            fmi2Boolean, fmi2Real);
typedef fmi2Status (*T_fmi2Component)(fmi2Component);
typedef fmi2Status (*T_fmi2DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*T_fmi2GetReal)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);

static void *lookup(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (!f) {
        fprintf(stderr, "c_host: %s not found in the FMU binary: %s\n", name, dlerror());
        exit(1);
    }
    return f;
}

static void check(const char *function, fmi2Status status) {
    if (status > fmi2Warning) {
        fprintf(stderr, "c_host: %s returned status %d (%s)\n", function, (int)status,
                status_name(status));
        exit(1);
    }
}

static double number(const char *text, const char *what) {
    char *end = NULL;
    errno = 0;
    double v = strtod(text, &end);
    if (errno || !end || *end || end == text) {
        fprintf(stderr, "c_host: %s '%s' is not a number\n", what, text);
        exit(2);
    }
    return v;
}

int main(int argc, char **argv) {
    if (argc < 6) {
        fprintf(stderr, "usage: %s <unzipped_fmu_dir> <modelIdentifier> <guid> <n_steps> "
                        "<step_size> <vr>...\n", argv[0]);
        return 2;
    }
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    long n_steps = (long)number(argv[4], "n_steps");
    double h = number(argv[5], "step_size");
    size_t nvr = (size_t)(argc - 6);
    fmi2ValueReference *vr = calloc(nvr ? nvr : 1, sizeof *vr);
    fmi2Real *values = calloc(nvr ? nvr : 1, sizeof *values);
    if (!vr || !values) return 1;
    for (size_t k = 0; k < nvr; k++) vr[k] = (fmi2ValueReference)number(argv[6 + k], "vr");
    const char *bad = getenv("C_HOST_BAD_STEP");
    int bad_step = bad && strcmp(bad, "1") == 0;

    size_t len = strlen(dir) + strlen(id) + 64;
    char *so = malloc(len), *resources = malloc(len);
    if (!so || !resources) return 1;
    snprintf(so, len, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(resources, len, "file://%s/resources", dir);   /* dir is absolute: file:///... */

    void *lib = dlopen(so, RTLD_NOW | RTLD_LOCAL);
    if (!lib) {
        fprintf(stderr, "c_host: dlopen %s failed: %s\n", so, dlerror());
        return 1;
    }
    T_fmi2Instantiate instantiate = (T_fmi2Instantiate)lookup(lib, "fmi2Instantiate");
    T_fmi2FreeInstance free_instance = (T_fmi2FreeInstance)lookup(lib, "fmi2FreeInstance");
    T_fmi2SetupExperiment setup = (T_fmi2SetupExperiment)lookup(lib, "fmi2SetupExperiment");
    T_fmi2Component enter_init = (T_fmi2Component)lookup(lib, "fmi2EnterInitializationMode");
    T_fmi2Component exit_init = (T_fmi2Component)lookup(lib, "fmi2ExitInitializationMode");
    T_fmi2Component terminate = (T_fmi2Component)lookup(lib, "fmi2Terminate");
    T_fmi2DoStep do_step = (T_fmi2DoStep)lookup(lib, "fmi2DoStep");
    T_fmi2GetReal get_real = (T_fmi2GetReal)lookup(lib, "fmi2GetReal");

    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = instantiate("c_host", fmi2CoSimulation, guid, resources, &callbacks,
                                  fmi2False, fmi2True);
    if (!c) {
        fprintf(stderr, "c_host: fmi2Instantiate returned NULL\n");
        return 1;
    }
    check("fmi2SetupExperiment", setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0));
    check("fmi2EnterInitializationMode", enter_init(c));
    check("fmi2ExitInitializationMode", exit_init(c));

    double t = 0.0;
    for (long i = 0; i < n_steps; i++) {
        if (bad_step && i == 0) {
            fmi2Status s = do_step(c, t, h * 1.5, fmi2True);
            if (s == fmi2Error) {
                printf("refused with status %d\n", (int)s);
                fflush(stdout);
                terminate(c);   /* allowed in the error state */
                free_instance(c);
                return 0;
            }
            fprintf(stderr, "c_host: fmi2DoStep of %.17g returned status %d (%s), expected "
                            "fmi2Error (3)\n", h * 1.5, (int)s, status_name(s));
            return 1;
        }
        check("fmi2DoStep", do_step(c, t, h, fmi2True));
        t = (double)(i + 1) * h;   /* communication points without accumulated rounding */
        if (nvr) check("fmi2GetReal", get_real(c, vr, nvr, values));
        for (size_t k = 0; k < nvr; k++) printf(k ? " %.17g" : "%.17g", values[k]);
        putchar('\n');
    }
    if (bad_step) {   /* n_steps was 0: no step was tried */
        fprintf(stderr, "c_host: C_HOST_BAD_STEP=1 needs n_steps >= 1\n");
        return 1;
    }
    check("fmi2Terminate", terminate(c));
    free_instance(c);
    free(so);
    free(resources);
    free(vr);
    free(values);
    return 0;
}
