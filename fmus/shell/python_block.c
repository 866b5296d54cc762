/* The Python flavour's block: wc_python_type, one more block type behind wavecosim's FMI shell
 * (wc_block.h). Its callbacks call the Python core carried in the FMU's resources folder
 * (fmus/python_fmu.py CoreBlock over fmus/blocks.py); the shell does everything FMI (state
 * machine, checks, logging, FMU state).
 *
 * Python is reached through function pointers looked up at the first create, never through
 * link-time symbols (the link uses -Wl,--no-undefined to prove it): in a Python host (fmpy,
 * libcosimpy, fmpy.ssp) the host's interpreter is used; in any other host a libpython is
 * loaded ($WAVECOSIM_LIBPYTHON, else the one the FMU was built with) and an interpreter
 * configured from that library is started by embed.c, which reports every failure instead of
 * ending the process. Only functions of the stable ABI of Python 3.11 are used, so in a Python
 * host the binary serves any later Python 3 too. Every callback takes the GIL for its calls.
 *
 * The hot call, step, is one Python call: the inputs go in as a list, the outputs are read from
 * the core's output list, a failure comes back as its message (with the traceback of an
 * unexpected exception).
 */

/* no PY_SSIZE_T_CLEAN: it renames Py_BuildValue and PyObject_CallMethod, and no "#" format
 * is used here */
#define _GNU_SOURCE   /* dladdr */
#define Py_LIMITED_API 0x030B0000
#include <Python.h>

#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "embed.h"
#include "wc_block.h"

#ifndef WAVECOSIM_LIBPYTHON
#define WAVECOSIM_LIBPYTHON ""
#endif

/* ---- the Python C API, through pointers ------------------------------------------------- */

#define PY_API(X)                                                                               \
    X(Py_IsInitialized) X(PyEval_SaveThread) X(PyGILState_Ensure) X(PyGILState_Release)          \
    X(Py_IncRef) X(Py_DecRef) X(Py_BuildValue) X(PyImport_ImportModule)                          \
    X(PyObject_GetAttrString) X(PyObject_CallFunctionObjArgs) X(PyObject_CallMethod)             \
    X(PyObject_IsTrue) X(PyObject_Str) X(PyUnicode_FromString) X(PyUnicode_FromStringAndSize)    \
    X(PyUnicode_AsUTF8AndSize) X(PyUnicode_Join) X(PyFloat_FromDouble) X(PyFloat_AsDouble)       \
    X(PyLong_FromLong) X(PyList_New) X(PyList_Size) X(PyList_GetItem) X(PyList_SetItem)          \
    X(PyList_Insert) X(PyDict_New) X(PyDict_SetItemString) X(PyErr_Occurred) X(PyErr_Fetch)      \
    X(PyErr_NormalizeException) X(PyErr_Clear) X(PyErr_Restore) X(PySequence_Contains)

#define PY_TYPEDEF(name) typedef __typeof__(&name) T_##name;
PY_API(PY_TYPEDEF)
#define PY_POINTER(name) static T_##name P_##name;
PY_API(PY_POINTER)

/* the header's reference counting macros call private symbols: use the stable functions */
#undef Py_INCREF
#undef Py_DECREF
#undef Py_XDECREF
#define Py_DECREF(o) P_Py_DecRef((PyObject *)(o))
#define Py_XDECREF(o) P_Py_DecRef((PyObject *)(o))
#define CLEAR(o) do { Py_XDECREF(o); (o) = NULL; } while (0)

static pthread_mutex_t python_lock = PTHREAD_MUTEX_INITIALIZER;
static int python_ready = 0;
static char python_failure[2048];   /* why Python could not be had: every later call says it */

/* A libpython to load in a host without Python: $WAVECOSIM_LIBPYTHON if set (and then only
 * that one: a wrong choice is an error, not a reason to take another Python), else the one the
 * FMU was built with, else the same version by its soname, else libpython3.so. Returns the
 * handle, or NULL with `message` saying what was tried. */
static void *open_libpython(char *message, size_t size, const char **chosen)
{
    static char soname[64];
    snprintf(soname, sizeof soname, "libpython%d.%d.so.1.0", PY_MAJOR_VERSION, PY_MINOR_VERSION);
    const char *given = getenv("WAVECOSIM_LIBPYTHON");
    const char *candidates[] = {WAVECOSIM_LIBPYTHON, soname, "libpython3.so"};
    size_t n = sizeof candidates / sizeof *candidates;
    if (given && *given) {
        candidates[0] = given;
        n = 1;
    }
    size_t used = (size_t)snprintf(message, size, "this host has no Python and none could be "
                                   "loaded:");
    for (size_t i = 0; i < n; i++) {
        if (!*candidates[i]) continue;
        void *lib = dlopen(candidates[i], RTLD_NOW | RTLD_LOCAL);
        const char *why = lib ? NULL : dlerror();
        if (lib && !dlsym(lib, "Py_IsInitialized")) {
            dlclose(lib);
            lib = NULL;
            why = "not a Python library (it has no Py_IsInitialized)";
        }
        if (lib) {   /* global, so that the standard library's extension modules find it */
            *chosen = candidates[i];
            return dlopen(candidates[i], RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL);
        }
        if (used < size)
            used += (size_t)snprintf(message + used, size - used, "%s %s'%s': %s",
                                     i ? ";" : "", given && *given ? "$WAVECOSIM_LIBPYTHON = " : "",
                                     candidates[i], why);
    }
    if (used < size)
        snprintf(message + used, size - used, "; set WAVECOSIM_LIBPYTHON to the path of a "
                 "libpython%d.%d shared library", PY_MAJOR_VERSION, PY_MINOR_VERSION);
    return NULL;
}

/* Find the Python C API (the host's interpreter, else load one and start it). Returns NULL or
 * a message saying what is missing; never ends the process. */
static const char *load_python(const wc_host *host)
{
    const char *result = NULL;
    pthread_mutex_lock(&python_lock);
    if (python_ready) goto done;
    if (*python_failure) {
        result = python_failure;
        goto done;
    }
    void *lib = RTLD_DEFAULT;
    const char *chosen = "the libpython of the host process";
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized")) {
        lib = open_libpython(python_failure, sizeof python_failure, &chosen);
        if (!lib) {
            result = python_failure;
            goto done;
        }
    }
#define PY_LOAD(name)                                                                           \
    P_##name = (T_##name)dlsym(lib, #name);                                                     \
    if (!P_##name) {                                                                            \
        snprintf(python_failure, sizeof python_failure, "the Python found (%s) lacks %s "        \
                 "(Python >= 3.11 needed)", chosen, #name);                                      \
        result = python_failure;                                                                \
        goto done;                                                                              \
    }
    PY_API(PY_LOAD)
    if (!P_Py_IsInitialized()) {   /* a host without a running Python: embed one */
        Dl_info info;
        const char *path = dladdr((void *)P_Py_IsInitialized, &info) && info.dli_fname
                               ? info.dli_fname : chosen;
        result = wavecosim_embed(lib, path, python_failure, sizeof python_failure, host->warn,
                                 host->env);
        if (result) goto done;
        P_PyEval_SaveThread();     /* the GIL is taken per call, from whatever thread calls */
    }
    python_ready = 1;
done:
    pthread_mutex_unlock(&python_lock);
    return result;
}

/* ---- the block --------------------------------------------------------------------------- */

typedef struct {
    wc_block base;
    PyObject *core;             /* the CoreBlock */
    PyObject *step;             /* its bound step method */
    PyObject *outputs;          /* its output list (read after each call) */
    char *state;                /* the state JSON of the last state_size, and its length */
    size_t state_n;
} py_block;

/* The pending Python exception, with its traceback, as the message of `err`. */
static int python_error(wc_error *err, const char *what)
{
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    P_PyErr_Fetch(&type, &value, &tb);
    P_PyErr_NormalizeException(&type, &value, &tb);
    PyObject *text = NULL;
    PyObject *traceback = P_PyImport_ImportModule("traceback");
    if (traceback && type) {
        PyObject *none = P_Py_BuildValue("");
        PyObject *lines = P_PyObject_CallMethod(traceback, "format_exception", "OOO", type,
                                                value ? value : none, tb ? tb : none);
        PyObject *empty = P_PyUnicode_FromString("");
        if (lines && empty) text = P_PyUnicode_Join(empty, lines);
        Py_XDECREF(lines);
        Py_XDECREF(empty);
        Py_XDECREF(none);
    }
    if (P_PyErr_Occurred()) P_PyErr_Clear();
    const char *t = text ? P_PyUnicode_AsUTF8AndSize(text, NULL) : NULL;
    if (P_PyErr_Occurred()) P_PyErr_Clear();
    wc_fail(err, "%s: %s", what, t ? t : "a Python exception (no traceback)");
    Py_XDECREF(text);
    Py_XDECREF(traceback);
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(tb);
    return -1;
}

/* The result of a CoreBlock call: None (or any false value) is success; a str is the message
 * of a refusal; NULL an exception. 0, or -1 with the message. */
static int outcome(PyObject *r, wc_error *err, const char *what)
{
    if (!r) return python_error(err, what);
    int failed = P_PyObject_IsTrue(r);
    int rc = 0;
    if (failed < 0) {
        rc = python_error(err, what);
    } else if (failed) {
        PyObject *s = P_PyObject_Str(r);
        const char *t = s ? P_PyUnicode_AsUTF8AndSize(s, NULL) : NULL;
        rc = wc_fail(err, "%s", t ? t : "(a failure whose message is not text)");
        if (P_PyErr_Occurred()) P_PyErr_Clear();
        Py_XDECREF(s);
    }
    Py_DECREF(r);
    return rc;
}

/* the core's outputs into y */
static int read_outputs(py_block *k, wc_error *err)
{
    if (P_PyList_Size(k->outputs) != (Py_ssize_t)k->base.n_out)
        return wc_fail(err, "the Python block has %zd outputs, this FMU %d (built from other "
                       "sources?)", P_PyList_Size(k->outputs), k->base.n_out);
    for (int i = 0; i < k->base.n_out; i++)
        k->base.y[i] = P_PyFloat_AsDouble(P_PyList_GetItem(k->outputs, i));
    if (P_PyErr_Occurred()) return python_error(err, "reading the outputs");
    return 0;
}

/* the inputs as a new list */
static PyObject *input_list(const py_block *k)
{
    PyObject *u = P_PyList_New(k->base.n_in);
    for (int i = 0; u && i < k->base.n_in; i++)
        P_PyList_SetItem(u, i, P_PyFloat_FromDouble(k->base.u[i]));
    return u;
}

/* the parameters as a dict by FMU variable name */
static PyObject *parameter_dict(const wc_params *p)
{
    PyObject *d = P_PyDict_New();
    for (size_t i = 0; d && i < wc_params_count(p); i++) {
        char type;
        double real;
        int integer;
        const char *string;
        const char *name = wc_params_entry(p, i, &type, &real, &integer, &string);
        PyObject *v = type == 'R' ? P_PyFloat_FromDouble(real)
                    : type == 'I' ? P_PyLong_FromLong(integer)
                    : P_PyUnicode_FromString(string ? string : "");
        if (!v || P_PyDict_SetItemString(d, name, v) < 0) {
            Py_XDECREF(v);
            CLEAR(d);
            break;
        }
        Py_DECREF(v);
    }
    return d;
}

/* The module of the core's CoreBlock (and core_block), with the resources folder on sys.path
 * for the import only (a module already imported, by another instance, is reused). */
static PyObject *core_module(const char *resources, const char *module_name)
{
    PyObject *sys = P_PyImport_ImportModule("sys");
    PyObject *path = sys ? P_PyObject_GetAttrString(sys, "path") : NULL;
    PyObject *folder = P_PyUnicode_FromString(resources);
    PyObject *module = NULL;
    int added = 0;
    if (path && folder) {
        int present = P_PySequence_Contains(path, folder);
        if (present == 0) added = P_PyList_Insert(path, 0, folder) == 0;
        if (present >= 0) module = P_PyImport_ImportModule(module_name);
    }
    if (added) {   /* keep the exception of the import, if any, across the removal */
        PyObject *type = NULL, *value = NULL, *tb = NULL;
        P_PyErr_Fetch(&type, &value, &tb);
        PyObject *r = P_PyObject_CallMethod(path, "remove", "(O)", folder);
        if (!r) P_PyErr_Clear();
        Py_XDECREF(r);
        P_PyErr_Restore(type, value, tb);
    }
    Py_XDECREF(folder);
    Py_XDECREF(path);
    Py_XDECREF(sys);
    return module;
}

static void destroy(wc_block *b)
{
    py_block *k = (py_block *)b;
    if (P_Py_IsInitialized && P_Py_IsInitialized()) {   /* else every object is gone already */
        PyGILState_STATE gil = P_PyGILState_Ensure();
        CLEAR(k->step);
        CLEAR(k->outputs);
        CLEAR(k->core);
        P_PyGILState_Release(gil);
    }
    free(k->state);
    free(k);
}

static wc_block *create_hosted(const wc_params *p, const wc_host *host, wc_error *err)
{
    if (!host->resources) {
        wc_fail(err, "no resourceLocation (a file: URI): the model lives in the FMU's resources "
                "folder");
        return NULL;
    }
    const char *problem = load_python(host);
    if (problem) {
        wc_fail(err, "%s", problem);
        return NULL;
    }
    PyGILState_STATE gil = P_PyGILState_Ensure();
    PyObject *module = core_module(host->resources, host->python_module);
    PyObject *make = module ? P_PyObject_GetAttrString(module, "core_block") : NULL;
    PyObject *kind = P_PyUnicode_FromString(host->kind);
    PyObject *res = P_PyUnicode_FromString(host->resources);
    PyObject *values = parameter_dict(p);
    PyObject *core = make && kind && res && values     /* a CoreBlock, or why there is none */
        ? P_PyObject_CallFunctionObjArgs(make, kind, res, values, NULL) : NULL;
    Py_XDECREF(module);
    Py_XDECREF(make);
    Py_XDECREF(kind);
    Py_XDECREF(res);
    Py_XDECREF(values);
    py_block *k = NULL;
    PyObject *sizes = NULL;     /* [inputs, outputs] */
    if (!core) {
        python_error(err, "the Python block could not be made");
        goto fail;
    }
    PyObject *sized = P_PyObject_GetAttrString(core, "sizes");
    if (!sized) {               /* not a CoreBlock: the message of why the parameters make none */
        P_PyErr_Clear();
        PyObject *s = P_PyObject_Str(core);
        const char *t = s ? P_PyUnicode_AsUTF8AndSize(s, NULL) : NULL;
        wc_fail(err, "%s", t ? t : "the Python block could not be made");
        if (P_PyErr_Occurred()) P_PyErr_Clear();
        Py_XDECREF(s);
        goto fail;
    }
    Py_DECREF(sized);
    sizes = P_PyObject_CallMethod(core, "sizes", NULL);
    if (!sizes) {
        python_error(err, "the Python block's sizes");
        goto fail;
    }
    int ni = (int)P_PyFloat_AsDouble(P_PyList_GetItem(sizes, 0));
    int no = (int)P_PyFloat_AsDouble(P_PyList_GetItem(sizes, 1));
    if (P_PyErr_Occurred()) {
        python_error(err, "the Python block's sizes");
        goto fail;
    }
    k = calloc(1, sizeof(py_block) + (size_t)(ni + no + 1) * sizeof(double));
    if (!k) {
        wc_fail(err, "out of memory");
        goto fail;
    }
    k->base.type = &wc_python_type;
    k->base.n_in = ni;
    k->base.n_out = no;
    k->base.u = (double *)(k + 1);
    k->base.y = k->base.u + ni;
    k->core = core;
    core = NULL;
    k->step = P_PyObject_GetAttrString(k->core, "step");
    k->outputs = k->step ? P_PyObject_GetAttrString(k->core, "outputs") : NULL;
    if (!k->outputs) {
        python_error(err, "the Python block");
        goto fail;
    }
    PyObject *u0 = P_PyObject_GetAttrString(k->core, "input_start");
    for (int i = 0; u0 && i < ni; i++) k->base.u[i] = P_PyFloat_AsDouble(P_PyList_GetItem(u0, i));
    Py_XDECREF(u0);
    if (P_PyErr_Occurred()) {
        python_error(err, "the Python block's start values");
        goto fail;
    }
    if (read_outputs(k, err)) goto fail;
    Py_XDECREF(sizes);
    P_PyGILState_Release(gil);
    return &k->base;
fail:
    Py_XDECREF(core);
    Py_XDECREF(sizes);
    P_PyGILState_Release(gil);
    if (k) destroy(&k->base);
    return NULL;
}

static wc_block *create(const wc_params *p, wc_error *err)
{
    (void)p;
    wc_fail(err, "the Python block needs the instance (create_hosted)");
    return NULL;
}

static void reset(wc_block *b)
{
    py_block *k = (py_block *)b;
    PyGILState_STATE gil = P_PyGILState_Ensure();
    wc_error ignored;
    if (outcome(P_PyObject_CallMethod(k->core, "reset", NULL), &ignored, "reset") == 0)
        read_outputs(k, &ignored);
    if (P_PyErr_Occurred()) P_PyErr_Clear();
    P_PyGILState_Release(gil);
}

/* core.<method>(x[, y]) (x and y are released here; NULL x: it could not be made), then the
 * outputs: 0, or -1 with the message. The hot path, step, passes its bound method. */
static int call_then_outputs(py_block *k, const char *method, PyObject *bound, PyObject *x,
                             PyObject *y, wc_error *err)
{
    PyObject *f = bound ? bound : P_PyObject_GetAttrString(k->core, method);
    int rc = outcome(f && x ? P_PyObject_CallFunctionObjArgs(f, x, y, NULL) : NULL, err, method);
    if (!bound) Py_XDECREF(f);
    Py_XDECREF(x);
    if (y) Py_DECREF(y);
    if (!rc) rc = read_outputs(k, err);
    return rc;
}

static int initialize(wc_block *b, wc_error *err)
{
    py_block *k = (py_block *)b;
    PyGILState_STATE gil = P_PyGILState_Ensure();
    int rc = call_then_outputs(k, "initialize", NULL, input_list(k), NULL, err);
    P_PyGILState_Release(gil);
    return rc;
}

static int step(wc_block *b, double h, wc_error *err)
{
    py_block *k = (py_block *)b;
    PyGILState_STATE gil = P_PyGILState_Ensure();
    PyObject *hh = P_PyFloat_FromDouble(h), *u = input_list(k);
    int rc = u ? call_then_outputs(k, "step", k->step, hh, u, err)
               : (Py_XDECREF(hh), python_error(err, "step"));
    P_PyGILState_Release(gil);
    return rc;
}

/* The state is the JSON text of the core's Block.get_state, made once per state_size call and
 * copied out by get_state (the shell always calls them in that order). */
static size_t state_size(const wc_block *b)
{
    py_block *k = (py_block *)b;
    PyGILState_STATE gil = P_PyGILState_Ensure();
    PyObject *s = P_PyObject_CallMethod(k->core, "get_state", NULL);
    Py_ssize_t n = 0;
    const char *t = s ? P_PyUnicode_AsUTF8AndSize(s, &n) : NULL;
    free(k->state);
    k->state = NULL;
    k->state_n = 0;
    if (t && (k->state = malloc((size_t)n + 1))) {
        memcpy(k->state, t, (size_t)n + 1);
        k->state_n = (size_t)n;
    }
    if (P_PyErr_Occurred()) P_PyErr_Clear();
    Py_XDECREF(s);
    P_PyGILState_Release(gil);
    return k->state_n;
}

static void get_state(const wc_block *b, void *buf)
{
    const py_block *k = (const py_block *)b;
    if (k->state) memcpy(buf, k->state, k->state_n);
}

static int set_state(wc_block *b, const void *buf, wc_error *err)
{
    py_block *k = (py_block *)b;
    PyGILState_STATE gil = P_PyGILState_Ensure();
    /* the shell hands the JSON text of the state, NUL-terminated (state_is_json) */
    int rc = call_then_outputs(k, "set_state", NULL,
                               P_PyUnicode_FromString((const char *)buf), NULL, err);
    P_PyGILState_Release(gil);
    return rc;
}

const wc_block_type wc_python_type = {
    .kind = "python", .timing = "", .create = create, .destroy = destroy, .reset = reset,
    .initialize = initialize, .step = step, .state_size = state_size, .get_state = get_state,
    .set_state = set_state, .create_hosted = create_hosted, .state_is_json = 1,
};
