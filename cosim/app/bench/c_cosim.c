/* A fixed-step Gauss-Seidel co-simulation master in plain C, with no Python linked in: it runs
 * a whole wavecosim scenario through the FMUs the way a non-Python tool would (Simulink, Dymola,
 * a C++ engine), so that each FMU's shell has to start, or share, an embedded interpreter.
 *
 * Usage: c_cosim <spec file>. The spec, one item a line (written by cosim/app/bench/bench_floor.py's
 * write_spec from wavecosim's own plan of the same system):
 *
 *   step <h>                          communication step, s
 *   steps <n>                         number of steps
 *   fmu <name> <unzipped dir> <modelIdentifier> <guid>       in stepping order
 *   real|integer|string <name> <vr> <value>                  a parameter, set before init
 *   link <src> <output vr> <dst> <input vr> <back>           a connection: the consumer reads
 *                                     the producer's output `back` pushes behind the newest
 *                                     (0: the newest; wavecosim's own delay-line rule)
 *   print <name> <vr>                 a Real printed after every step
 *
 * Semantics are wavecosim's master's (cosim/algorithm.py): instantiate, set up (start 0), set
 * the parameters and enter initialization, FMU by FMU; every connected input takes its
 * producer's initial output and initialization ends, FMU by FMU; the delay lines are filled with
 * the final initial outputs; then per step, FMU by FMU: set the connected inputs, fmi2DoStep(t_k,
 * h) with t_k = k h, get all outputs, push the delay lines. Printed: the `print` values after each
 * step (%.17g, one line a step). The FMUs' log goes to stderr as "[status] instance: category:
 * message"; a failing call ends the run with exit code 1, a bad spec with 2.
 *
 * Build: gcc -O2 -Wall -Wextra -Werror -I fmus/native -o c_cosim c_cosim.c -ldl (host_log.h
 * beside it)
 */

#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fmi2_types.h"
#include "host_log.h"

/* The platform's library loading and clock: POSIX, or Windows (the win64 binaries, tested
 * under Wine: tests/compiled/test_win64.py). */
#if defined(_WIN32)
#include <windows.h>
#define PLATFORM "win64"
#define LIBRARY_SUFFIX ".dll"
static void *dlopen(const char *path, int flags) { (void)flags; return (void *)LoadLibraryA(path); }
static void *dlsym(void *lib, const char *name) {
    return (void *)(uintptr_t)GetProcAddress((HMODULE)lib, name);
}
static const char *dlerror(void) {
    static char text[64];
    snprintf(text, sizeof text, "Windows error %lu", (unsigned long)GetLastError());
    return text;
}
#define RTLD_NOW 0
#define RTLD_LOCAL 0
static double seconds_now(void) {
    LARGE_INTEGER count, rate;
    QueryPerformanceCounter(&count);
    QueryPerformanceFrequency(&rate);
    return (double)count.QuadPart / (double)rate.QuadPart;
}
#else
#include <dlfcn.h>
#define PLATFORM "linux64"
#define LIBRARY_SUFFIX ".so"
static double seconds_now(void) {
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + 1e-9 * (double)now.tv_nsec;
}
#endif

/* the wall time of the step loop alone (the benchmark's floor reads it when it loads this file
 * as a library) */
double c_cosim_loop_seconds;

#define MAX_FMUS 16
#define MAX_VARS 256
#define MAX_LINKS 256

typedef fmi2Component (*T_Instantiate)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                       const fmi2CallbackFunctions *, fmi2Boolean, fmi2Boolean);
typedef fmi2Status (*T_Setup)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean,
                              fmi2Real);
typedef fmi2Status (*T_Call)(fmi2Component);
typedef fmi2Status (*T_DoStep)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);
typedef fmi2Status (*T_SetReal)(fmi2Component, const fmi2ValueReference[], size_t,
                                const fmi2Real[]);
typedef fmi2Status (*T_GetReal)(fmi2Component, const fmi2ValueReference[], size_t, fmi2Real[]);
typedef fmi2Status (*T_SetInteger)(fmi2Component, const fmi2ValueReference[], size_t,
                                   const fmi2Integer[]);
typedef fmi2Status (*T_SetString)(fmi2Component, const fmi2ValueReference[], size_t,
                                  const fmi2String[]);
typedef void (*T_Free)(fmi2Component);

typedef struct {
    char name[1024], id[1024], guid[1024], dir[1024];
    void *lib;
    fmi2Component c;
    T_Instantiate instantiate;
    T_Setup setup;
    T_Call enter_init, exit_init, terminate;
    T_DoStep do_step;
    T_SetReal set_real;
    T_GetReal get_real;
    T_SetInteger set_integer;
    T_SetString set_string;
    T_Free free_instance;
    /* outputs: every Real vr some link or print reads, fetched after each step */
    fmi2ValueReference out_vr[MAX_VARS];
    double out[MAX_VARS];
    size_t n_out;
    fmi2ValueReference in_vr[MAX_VARS];
    double in[MAX_VARS];
    size_t n_in;
} Fmu;

typedef struct {
    int src, dst;
    size_t out_index, in_index;
    int back, size, head;
    double *ring;
} Link;

static Fmu fmus[MAX_FMUS];
static int n_fmus;
static Link links[MAX_LINKS];
static int n_links;
static int print_fmu[MAX_VARS];
static size_t print_index[MAX_VARS];
static int n_print;

static void check(const Fmu *f, const char *call, fmi2Status s) {
    if (s > fmi2Warning) {
        fprintf(stderr, "c_cosim: %s: %s returned %s\n", f->name, call, status_name(s));
        exit(1);
    }
}

static void *symbol(Fmu *f, const char *name) {
    void *p = dlsym(f->lib, name);
    if (!p) {
        fprintf(stderr, "c_cosim: %s: %s not found: %s\n", f->name, name, dlerror());
        exit(1);
    }
    return p;
}

static int find(const char *name) {
    for (int i = 0; i < n_fmus; i++)
        if (strcmp(fmus[i].name, name) == 0) return i;
    fprintf(stderr, "c_cosim: spec names an unknown FMU '%s'\n", name);
    exit(2);
}

static size_t slot(fmi2ValueReference *vrs, size_t *n, fmi2ValueReference vr) {
    for (size_t i = 0; i < *n; i++)
        if (vrs[i] == vr) return i;
    if (*n == MAX_VARS) {
        fprintf(stderr, "c_cosim: more than %d variables of one FMU\n", MAX_VARS);
        exit(2);
    }
    vrs[*n] = vr;
    return (*n)++;
}

static void load(Fmu *f) {
    char path[2200], resources[1200];
    snprintf(path, sizeof path, "%s/binaries/" PLATFORM "/%s" LIBRARY_SUFFIX, f->dir, f->id);
    snprintf(resources, sizeof resources, "file://%s/resources", f->dir);
    f->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!f->lib) {
        fprintf(stderr, "c_cosim: %s: dlopen %s failed: %s\n", f->name, path, dlerror());
        exit(1);
    }
    f->instantiate = (T_Instantiate)symbol(f, "fmi2Instantiate");
    f->setup = (T_Setup)symbol(f, "fmi2SetupExperiment");
    f->enter_init = (T_Call)symbol(f, "fmi2EnterInitializationMode");
    f->exit_init = (T_Call)symbol(f, "fmi2ExitInitializationMode");
    f->terminate = (T_Call)symbol(f, "fmi2Terminate");
    f->do_step = (T_DoStep)symbol(f, "fmi2DoStep");
    f->set_real = (T_SetReal)symbol(f, "fmi2SetReal");
    f->get_real = (T_GetReal)symbol(f, "fmi2GetReal");
    f->set_integer = (T_SetInteger)symbol(f, "fmi2SetInteger");
    f->set_string = (T_SetString)symbol(f, "fmi2SetString");
    f->free_instance = (T_Free)symbol(f, "fmi2FreeInstance");
    static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    f->c = f->instantiate(f->name, fmi2CoSimulation, f->guid, resources, &callbacks, fmi2False,
                          fmi2False);
    if (!f->c) {
        fprintf(stderr, "c_cosim: %s: fmi2Instantiate returned NULL\n", f->name);
        exit(1);
    }
    check(f, "fmi2SetupExperiment", f->setup(f->c, fmi2False, 0.0, fmi2False, 0.0, 0.0));
}

static void parameter(const char *type, Fmu *f, fmi2ValueReference vr, const char *value) {
    if (strcmp(type, "real") == 0) {
        double v = strtod(value, NULL);
        check(f, "fmi2SetReal", f->set_real(f->c, &vr, 1, &v));
    } else if (strcmp(type, "integer") == 0) {
        fmi2Integer v = (fmi2Integer)strtol(value, NULL, 10);
        check(f, "fmi2SetInteger", f->set_integer(f->c, &vr, 1, &v));
    } else {
        check(f, "fmi2SetString", f->set_string(f->c, &vr, 1, &value));
    }
}

/* Read the spec; FMUs are loaded and their parameters set as they come. */
static void read_spec(const char *file, double *h, long *steps) {
    FILE *in = fopen(file, "r");
    if (!in) {
        perror(file);
        exit(2);
    }
    char line[4096], a[1024], b[1024], c[1024], d[1024];
    unsigned vr, vr2;
    int back;
    while (fgets(line, sizeof line, in)) {
        line[strcspn(line, "\n")] = '\0';
        if (sscanf(line, "step %lf", h) == 1 || sscanf(line, "steps %ld", steps) == 1) continue;
        if (sscanf(line, "fmu %63s %1023s %127s %127s", a, b, c, d) == 4) {
            Fmu *f = &fmus[n_fmus++];
            snprintf(f->name, sizeof f->name, "%s", a);
            snprintf(f->dir, sizeof f->dir, "%s", b);
            snprintf(f->id, sizeof f->id, "%s", c);
            snprintf(f->guid, sizeof f->guid, "%s", d);
            load(f);
        } else if (sscanf(line, "link %63s %u %63s %u %d", a, &vr, b, &vr2, &back) == 5) {
            Link *l = &links[n_links++];
            l->src = find(a), l->dst = find(b), l->back = back, l->size = back + 1;
            l->out_index = slot(fmus[l->src].out_vr, &fmus[l->src].n_out, vr);
            l->in_index = slot(fmus[l->dst].in_vr, &fmus[l->dst].n_in, vr2);
            l->ring = calloc((size_t)l->size, sizeof(double));
        } else if (sscanf(line, "print %63s %u", a, &vr) == 2) {
            print_fmu[n_print] = find(a);
            print_index[n_print] = slot(fmus[print_fmu[n_print]].out_vr,
                                        &fmus[print_fmu[n_print]].n_out, vr);
            n_print++;
        } else if (sscanf(line, "%15s %63s %u %1023[^\n]", a, b, &vr, c) == 4) {
            Fmu *f = &fmus[find(b)];
            if (f->n_in || f->n_out) {
                fprintf(stderr, "c_cosim: parameters of %s must come before its links\n", b);
                exit(2);
            }
            parameter(a, f, vr, c);
        } else if (*line) {
            fprintf(stderr, "c_cosim: bad spec line: %s\n", line);
            exit(2);
        }
    }
    fclose(in);
}

static void get_outputs(Fmu *f) {
    if (f->n_out) check(f, "fmi2GetReal", f->get_real(f->c, f->out_vr, f->n_out, f->out));
}

static void set_inputs(Fmu *f, int index, int initial) {
    for (int i = 0; i < n_links; i++) {
        Link *l = &links[i];
        if (l->dst != index) continue;
        f->in[l->in_index] = initial || l->back == 0 ? fmus[l->src].out[l->out_index]
                                                     : l->ring[(l->head - l->back + l->size) % l->size];
    }
    if (f->n_in) check(f, "fmi2SetReal", f->set_real(f->c, f->in_vr, f->n_in, f->in));
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: %s <spec file>\n", argv[0]);
        return 2;
    }
    double h = 0.0;
    long steps = 0;
    read_spec(argv[1], &h, &steps);
    if (h <= 0.0 || steps < 0 || !n_fmus) {
        fprintf(stderr, "c_cosim: the spec needs step > 0, steps >= 0 and an fmu\n");
        return 2;
    }
    for (int i = 0; i < n_fmus; i++) {
        check(&fmus[i], "fmi2EnterInitializationMode", fmus[i].enter_init(fmus[i].c));
        get_outputs(&fmus[i]);
    }
    for (int i = 0; i < n_fmus; i++) {
        set_inputs(&fmus[i], i, 1);
        check(&fmus[i], "fmi2ExitInitializationMode", fmus[i].exit_init(fmus[i].c));
    }
    for (int i = 0; i < n_fmus; i++) get_outputs(&fmus[i]);
    for (int i = 0; i < n_links; i++)
        for (int j = 0; j < links[i].size; j++)
            links[i].ring[j] = fmus[links[i].src].out[links[i].out_index];
    double loop_start = seconds_now();
    for (long k = 0; k < steps; k++) {
        double t = (double)k * h;
        for (int i = 0; i < n_fmus; i++) {
            Fmu *f = &fmus[i];
            set_inputs(f, i, 0);
            check(f, "fmi2DoStep", f->do_step(f->c, t, h, fmi2True));
            get_outputs(f);
            for (int j = 0; j < n_links; j++) {
                Link *l = &links[j];
                if (l->src != i) continue;
                l->head = (l->head + 1) % l->size;
                l->ring[l->head] = f->out[l->out_index];
            }
        }
        if (!n_print) continue;     /* nothing printed: the benchmark's floor */
        for (int p = 0; p < n_print; p++)
            printf(p ? " %.17g" : "%.17g", fmus[print_fmu[p]].out[print_index[p]]);
        putchar('\n');
    }
    c_cosim_loop_seconds = seconds_now() - loop_start;
    for (int i = 0; i < n_fmus; i++) {
        check(&fmus[i], "fmi2Terminate", fmus[i].terminate(fmus[i].c));
        fmus[i].free_instance(fmus[i].c);
    }
    return 0;
}
