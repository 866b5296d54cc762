/* wavecosim's FMI 2.0 co-simulation shell: the linux64 binary of every wavecosim FMU.
 *
 * The model is Python (fmus/shell.py over plant/ and controllers/, carried in the FMU's
 * resources folder). This file only speaks FMI: it runs the calls in the host's Python (or an
 * embedded one), keeps the FMI state machine, checks every value reference, and maps failures to
 * the statuses FMI defines:
 *
 *   - an exception raised in Python, a step the block refuses (not a whole number of sample
 *     periods, a non-finite input) or a bad parameter at fmi2ExitInitializationMode returns
 *     fmi2Error, with the message (and the traceback of an exception) sent to the logger;
 *     the instance is then in FMI's error state: only getters, fmi2SetFMUstate, fmi2Terminate,
 *     fmi2Reset and fmi2FreeInstance are accepted, until fmi2SetFMUstate or fmi2Reset;
 *   - fmi2Fatal is never returned: one failing instance never makes the others unusable.
 *
 * Python is reached through function pointers looked up at the first fmi2Instantiate, never
 * through link-time symbols (the link uses -Wl,--no-undefined to prove it): in a Python host
 * (fmpy, libcosimpy, fmpy.ssp) the host's interpreter is used; in any other host a libpython is
 * loaded ($WAVECOSIM_LIBPYTHON, else the one the FMU was built with) and an interpreter
 * configured from that library is started by embed.c, which reports every failure instead of
 * ending the process. This file uses only functions of the stable ABI of Python 3.11, so in a
 * Python host the binary serves any later Python 3 too.
 *
 * The hot calls of a step in step mode (fmi2SetReal of inputs, fmi2DoStep, fmi2GetReal) read and
 * write the shell's value list directly: one Python call per step, no per-call lists.
 *
 * Build (fmus/build.py does it): gcc -shared -fPIC -O2 -fvisibility=hidden -Wl,--no-undefined
 *   -I<python include> -DWAVECOSIM_MODULE=... -DWAVECOSIM_CLASS=... -DWAVECOSIM_GUID=...
 *   -DWAVECOSIM_LIBPYTHON=... -o <modelIdentifier>.so fmi2shell.c embed.c -ldl -lpthread
 */

/* no PY_SSIZE_T_CLEAN: it renames Py_BuildValue and PyObject_CallMethod, and no "#" format
 * is used here */
#define _GNU_SOURCE   /* dladdr */
#define Py_LIMITED_API 0x030B0000
#include <Python.h>

#include <dlfcn.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "embed.h"
#include "fmi2_types.h"

#if !defined(WAVECOSIM_MODULE) || !defined(WAVECOSIM_CLASS) || !defined(WAVECOSIM_GUID)
#error "define WAVECOSIM_MODULE, WAVECOSIM_CLASS and WAVECOSIM_GUID (fmus/build.py does)"
#endif
#ifndef WAVECOSIM_LIBPYTHON
#define WAVECOSIM_LIBPYTHON ""
#endif

/* ---- the Python C API, through pointers ------------------------------------------------- */

#define PY_API(X)                                                                               \
    X(Py_IsInitialized) X(PyEval_SaveThread) X(PyGILState_Ensure)                                \
    X(PyGILState_Release) X(Py_IncRef) X(Py_DecRef) X(Py_BuildValue) X(PyImport_ImportModule)   \
    X(PyObject_GetAttrString) X(PyObject_Call)                         \
    X(PyObject_CallFunctionObjArgs) X(PyObject_CallMethod) X(PyObject_IsTrue) X(PyObject_Str)   \
    X(PyUnicode_FromString) X(PyUnicode_AsUTF8AndSize) X(PyUnicode_Join) X(PyFloat_FromDouble) \
    X(PyFloat_AsDouble) X(PyLong_FromLong) X(PyLong_AsLong) X(PyBool_FromLong) X(PyList_New)    \
    X(PyList_Size) X(PyList_GetItem) X(PyList_SetItem) X(PyList_Insert) X(PyList_SetSlice)     \
    X(PyDict_New) X(PyDict_SetItemString) X(PyTuple_New) X(PyBytes_FromStringAndSize)           \
    X(PyBytes_AsString) X(PyBytes_Size) X(PyErr_Occurred) X(PyErr_Fetch)                        \
    X(PyErr_NormalizeException) X(PyErr_Clear) X(PyErr_Restore) X(PySequence_Contains)

#define PY_TYPEDEF(name) typedef __typeof__(&name) T_##name;
PY_API(PY_TYPEDEF)
#define PY_POINTER(name) static T_##name P_##name;
PY_API(PY_POINTER)

/* From here on, every Python API name means the pointer. */
#define Py_IsInitialized P_Py_IsInitialized
#define PyEval_SaveThread P_PyEval_SaveThread
#define PyGILState_Ensure P_PyGILState_Ensure
#define PyGILState_Release P_PyGILState_Release
#define Py_BuildValue P_Py_BuildValue
#define PyImport_ImportModule P_PyImport_ImportModule
#define PyObject_GetAttrString P_PyObject_GetAttrString
#define PyObject_Call P_PyObject_Call
#define PyObject_CallFunctionObjArgs P_PyObject_CallFunctionObjArgs
#define PyObject_CallMethod P_PyObject_CallMethod
#define PyObject_IsTrue P_PyObject_IsTrue
#define PyObject_Str P_PyObject_Str
#define PyUnicode_FromString P_PyUnicode_FromString
#define PyUnicode_AsUTF8AndSize P_PyUnicode_AsUTF8AndSize
#define PyUnicode_Join P_PyUnicode_Join
#define PyFloat_FromDouble P_PyFloat_FromDouble
#define PyFloat_AsDouble P_PyFloat_AsDouble
#define PyLong_FromLong P_PyLong_FromLong
#define PyLong_AsLong P_PyLong_AsLong
#define PyBool_FromLong P_PyBool_FromLong
#define PyList_New P_PyList_New
#define PyList_Size P_PyList_Size
#define PyList_GetItem P_PyList_GetItem
#define PyList_SetItem P_PyList_SetItem
#define PyList_Insert P_PyList_Insert
#define PyList_SetSlice P_PyList_SetSlice
#define PyDict_New P_PyDict_New
#define PyDict_SetItemString P_PyDict_SetItemString
#define PyTuple_New P_PyTuple_New
#define PyBytes_FromStringAndSize P_PyBytes_FromStringAndSize
#define PyBytes_AsString P_PyBytes_AsString
#define PyBytes_Size P_PyBytes_Size
#define PyErr_Occurred P_PyErr_Occurred
#define PyErr_Fetch P_PyErr_Fetch
#define PyErr_NormalizeException P_PyErr_NormalizeException
#define PyErr_Clear P_PyErr_Clear
#define PyErr_Restore P_PyErr_Restore
#define PySequence_Contains P_PySequence_Contains
/* the header's reference counting macros call private symbols: use the stable functions */
#undef Py_INCREF
#undef Py_DECREF
#undef Py_XDECREF
#define Py_INCREF(o) P_Py_IncRef((PyObject *)(o))
#define Py_DECREF(o) P_Py_DecRef((PyObject *)(o))
#define Py_XDECREF(o) P_Py_DecRef((PyObject *)(o))
#define CLEAR(o) do { Py_XDECREF(o); (o) = NULL; } while (0)

static pthread_mutex_t python_lock = PTHREAD_MUTEX_INITIALIZER;
static int python_ready = 0;
static char python_failure[2048];   /* why Python could not be had: every later call says it */

/* The log of the fmi2Instantiate that loads Python: warnings go to its caller's logger. */
typedef struct {
    const fmi2CallbackFunctions *functions;
    const char *name;
} Warner;

static void warn_instantiate(void *env, const char *text) {
    const Warner *w = (const Warner *)env;
    if (w->functions->logger)
        w->functions->logger(w->functions->componentEnvironment, w->name, fmi2Warning,
                             "logStatusWarning", "fmi2Instantiate: %s", text);
}

/* A libpython to load in a host without Python: $WAVECOSIM_LIBPYTHON if set (and then only
 * that one: a wrong choice is an error, not a reason to take another Python), else the one the
 * FMU was built with, else the same version by its soname, else libpython3.so. Returns the
 * handle, or NULL with `message` saying what was tried. */
static void *open_libpython(char *message, size_t size, const char **chosen) {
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
static const char *load_python(const fmi2CallbackFunctions *functions, const char *name) {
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
    if (!Py_IsInitialized()) {   /* a host without a running Python: embed one */
        Dl_info info;
        const char *path = dladdr((void *)P_Py_IsInitialized, &info) && info.dli_fname
                               ? info.dli_fname : chosen;
        Warner w = {functions, name};
        result = wavecosim_embed(lib, path, python_failure, sizeof python_failure,
                                 warn_instantiate, &w);
        if (result) goto done;
        PyEval_SaveThread();     /* the GIL is taken per call, from whatever thread calls */
    }
    python_ready = 1;
done:
    pthread_mutex_unlock(&python_lock);
    return result;
}

/* ---- the instance ------------------------------------------------------------------------ */

typedef enum { INSTANTIATED, INIT_MODE, STEP_MODE, TERMINATED, ERROR_STATE } Mode;
static const char *const mode_names[] = {"instantiated", "initialization mode", "step mode",
                                         "terminated", "error state (after a failed call)"};

static const char *const log_categories[] = {"logStatusWarning", "logStatusDiscard",
                                             "logStatusError", "logStatusFatal", "logAll"};
#define N_CATEGORIES (sizeof log_categories / sizeof *log_categories)

typedef struct {
    fmi2CallbackFunctions cb;   /* a copy: the caller's struct need not outlive the instance */
    char *name;
    char *resources;            /* the resources folder, as a path */
    int visible, logging_on;
    int category_on[N_CATEGORIES];
    int all_categories;         /* no fmi2SetDebugLogging category list given */
    Mode mode;
    size_t n_vars;
    char *types;                /* per value reference: R(eal) I(nteger) B(oolean) S(tring) */
    char *causality;            /* per value reference: p(arameter) i(nput) o(utput), ... */
    char **names;               /* per value reference: the variable name */
    PyObject *cls, *slave, *shell, *values, *log_queue, *step, *strings;
} Instance;

typedef struct {
    PyObject *state;            /* what the slave's _get_fmu_state returned */
    PyObject *bytes;            /* its serialization, once asked for */
} State;

static void *allocate(const Instance *m, size_t n) { return m->cb.allocateMemory(n, 1); }

static char *copy_string(const fmi2CallbackFunctions *cb, const char *s) {
    char *out = (char *)cb->allocateMemory(strlen(s) + 1, 1);
    if (out) strcpy(out, s);
    return out;
}

static int category_index(const char *category) {
    for (size_t i = 0; i < N_CATEGORIES; i++)
        if (strcmp(category, log_categories[i]) == 0) return (int)i;
    return -1;
}

static const char *status_category(fmi2Status status) {
    switch (status) {
    case fmi2Warning: return "logStatusWarning";
    case fmi2Discard: return "logStatusDiscard";
    case fmi2Error: return "logStatusError";
    case fmi2Fatal: return "logStatusFatal";
    default: return "logAll";
    }
}

/* Errors always reach the logger (the host must learn why a call failed); other messages only
 * with logging on and their category enabled. */
static void emit(const Instance *m, fmi2Status status, const char *category, const char *text) {
    if (!m->cb.logger) return;
    if (status < fmi2Error) {
        if (!m->logging_on) return;
        int k = category_index(category);
        if (!m->all_categories && !m->category_on[N_CATEGORIES - 1] && (k < 0 || !m->category_on[k]))
            return;
    }
    m->cb.logger(m->cb.componentEnvironment, m->name, status, category, "%s", text);
}

static void logf_(const Instance *m, fmi2Status status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void logf_(const Instance *m, fmi2Status status, const char *fmt, ...) {
    char text[2048];
    va_list args;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    emit(m, status, status_category(status), text);
}

/* Hand the messages the Python side queued (pythonfmu's Fmi2Slave.log) to the logger. */
static void flush_log(Instance *m) {
    if (!m->log_queue) return;
    Py_ssize_t n = PyList_Size(m->log_queue);
    if (n <= 0) {
        if (n < 0) PyErr_Clear();
        return;
    }
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *item = PyList_GetItem(m->log_queue, i);   /* borrowed */
        PyObject *status = item ? PyObject_GetAttrString(item, "status") : NULL;
        PyObject *category = item ? PyObject_GetAttrString(item, "category") : NULL;
        PyObject *msg = item ? PyObject_GetAttrString(item, "msg") : NULL;
        PyObject *text = msg ? PyObject_Str(msg) : NULL;
        long s = status ? PyLong_AsLong(status) : fmi2Error;
        const char *cat = category ? PyUnicode_AsUTF8AndSize(category, NULL) : NULL;
        const char *t = text ? PyUnicode_AsUTF8AndSize(text, NULL) : NULL;
        if (PyErr_Occurred()) PyErr_Clear();
        if (s < fmi2OK || s > fmi2Fatal) s = fmi2Error;
        emit(m, (fmi2Status)s, cat ? cat : status_category((fmi2Status)s),
             t ? t : "(a log message that is not text)");
        Py_XDECREF(status);
        Py_XDECREF(category);
        Py_XDECREF(msg);
        Py_XDECREF(text);
    }
    if (PyList_SetSlice(m->log_queue, 0, n, NULL) < 0) PyErr_Clear();
}

/* Log the pending Python exception, with its traceback, as the failure of `what`. */
static fmi2Status python_error(Instance *m, const char *what) {
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    PyErr_Fetch(&type, &value, &tb);
    PyErr_NormalizeException(&type, &value, &tb);
    PyObject *text = NULL;
    PyObject *traceback = PyImport_ImportModule("traceback");
    if (traceback && type) {
        PyObject *none = Py_BuildValue("");
        PyObject *lines = PyObject_CallMethod(traceback, "format_exception", "OOO", type,
                                              value ? value : none, tb ? tb : none);
        PyObject *empty = PyUnicode_FromString("");
        if (lines && empty) text = PyUnicode_Join(empty, lines);
        Py_XDECREF(lines);
        Py_XDECREF(empty);
        Py_XDECREF(none);
    }
    if (PyErr_Occurred()) PyErr_Clear();
    const char *t = text ? PyUnicode_AsUTF8AndSize(text, NULL) : NULL;
    if (PyErr_Occurred()) PyErr_Clear();
    flush_log(m);
    if (!t) t = "a Python exception (no traceback)";
    size_t size = strlen(what) + strlen(t) + 16;   /* a traceback is not cut short */
    char *message = (char *)allocate(m, size);
    if (message) {
        snprintf(message, size, "%s failed: %s", what, t);
        emit(m, fmi2Error, "logStatusError", message);
        m->cb.freeMemory(message);
    }
    Py_XDECREF(text);
    Py_XDECREF(traceback);
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(tb);
    if (m->mode != INSTANTIATED) m->mode = ERROR_STATE;
    return fmi2Error;
}

/* Refuse a call the current mode does not allow (allowed: bit set per Mode). */
static int refused(Instance *m, const char *what, unsigned allowed) {
    if (allowed & (1u << m->mode)) return 0;
    logf_(m, fmi2Error, "%s is not allowed in %s", what, mode_names[m->mode]);
    return 1;
}
#define ANY ((1u << INSTANTIATED) | (1u << INIT_MODE) | (1u << STEP_MODE) | (1u << TERMINATED) | (1u << ERROR_STATE))
#define BIT(mode) (1u << (mode))

/* Check value references: in range, of the type, and (for setters) settable now. */
static int bad_references(Instance *m, const char *what, const fmi2ValueReference vr[], size_t n,
                          char type, int setting) {
    static const char *const type_names[] = {"a Real", "an Integer", "a Boolean", "a String"};
    const char *tname = type == 'R' ? type_names[0] : type == 'I' ? type_names[1]
                      : type == 'B' ? type_names[2] : type_names[3];
    if (n > 0 && !vr) {
        logf_(m, fmi2Error, "%s: no value reference array for %zu values", what, n);
        return 1;
    }
    for (size_t k = 0; k < n; k++) {
        fmi2ValueReference r = vr[k];
        if (r >= m->n_vars) {
            logf_(m, fmi2Error, "%s: value reference %u does not exist (this FMU has 0..%zu)",
                  what, r, m->n_vars - 1);
            return 1;
        }
        if (m->types[r] != type) {
            logf_(m, fmi2Error, "%s: variable %s (value reference %u) is not %s", what,
                  m->names[r], r, tname);
            return 1;
        }
        if (setting) {
            char c = m->causality[r];
            const char *why = NULL;
            if (c == 'p') {
                if (m->mode != INSTANTIATED && m->mode != INIT_MODE)
                    why = "it is a fixed parameter and initialization is over";
            } else if (c != 'i') {
                why = c == 'o' ? "it is an output" : "only inputs and parameters can be set";
            }
            if (why) {
                logf_(m, fmi2Error, "%s: variable %s (value reference %u) cannot be set: %s",
                      what, m->names[r], r, why);
                return 1;
            }
        }
    }
    return 0;
}

static PyObject *vr_list(const fmi2ValueReference vr[], size_t n) {
    PyObject *list = PyList_New((Py_ssize_t)n);
    for (size_t k = 0; list && k < n; k++)
        PyList_SetItem(list, (Py_ssize_t)k, PyLong_FromLong((long)vr[k]));
    return list;
}

/* ---- set-up and tear-down ---------------------------------------------------------------- */

/* The slave class, importing the FMU's script with the resources folder on sys.path only for
 * the import (a module already imported, by another instance, is reused). */
static PyObject *slave_class(const char *resources) {
    PyObject *sys = PyImport_ImportModule("sys");
    PyObject *path = sys ? PyObject_GetAttrString(sys, "path") : NULL;
    PyObject *folder = PyUnicode_FromString(resources);
    PyObject *module = NULL, *cls = NULL;
    int added = 0;
    if (path && folder) {
        int present = PySequence_Contains(path, folder);
        if (present == 0) added = PyList_Insert(path, 0, folder) == 0;
        if (present >= 0) module = PyImport_ImportModule(WAVECOSIM_MODULE);
    }
    if (added) {   /* keep the exception of the import, if any, across the removal */
        PyObject *type = NULL, *value = NULL, *tb = NULL;
        PyErr_Fetch(&type, &value, &tb);
        PyObject *r = PyObject_CallMethod(path, "remove", "(O)", folder);
        if (!r) PyErr_Clear();
        Py_XDECREF(r);
        PyErr_Restore(type, value, tb);
    }
    if (module) cls = PyObject_GetAttrString(module, WAVECOSIM_CLASS);
    Py_XDECREF(module);
    Py_XDECREF(folder);
    Py_XDECREF(path);
    Py_XDECREF(sys);
    return cls;
}

static void drop_slave(Instance *m) {
    CLEAR(m->step);
    CLEAR(m->log_queue);
    CLEAR(m->values);
    CLEAR(m->shell);
    CLEAR(m->slave);
    CLEAR(m->strings);
}

static char *attr_text(PyObject *obj, const char *name, const fmi2CallbackFunctions *cb) {
    PyObject *v = PyObject_GetAttrString(obj, name);
    const char *t = v ? PyUnicode_AsUTF8AndSize(v, NULL) : NULL;
    char *out = t ? copy_string(cb, t) : NULL;
    Py_XDECREF(v);
    return out;
}

/* A fresh Python model instance (at fmi2Instantiate and fmi2Reset); 0 on success. */
static int new_slave(Instance *m) {
    drop_slave(m);
    PyObject *args = PyTuple_New(0), *kwargs = PyDict_New();
    PyObject *name = PyUnicode_FromString(m->name), *res = PyUnicode_FromString(m->resources);
    PyObject *visible = PyBool_FromLong(m->visible), *logging = PyBool_FromLong(m->logging_on);
    if (args && kwargs && name && res && visible && logging &&
        PyDict_SetItemString(kwargs, "instance_name", name) == 0 &&
        PyDict_SetItemString(kwargs, "resources", res) == 0 &&
        PyDict_SetItemString(kwargs, "visible", visible) == 0 &&
        PyDict_SetItemString(kwargs, "logging_on", logging) == 0)
        m->slave = PyObject_Call(m->cls, args, kwargs);
    Py_XDECREF(args);
    Py_XDECREF(kwargs);
    Py_XDECREF(name);
    Py_XDECREF(res);
    Py_XDECREF(visible);
    Py_XDECREF(logging);
    if (!m->slave) return -1;
    m->log_queue = PyObject_GetAttrString(m->slave, "log_queue");
    m->shell = m->log_queue ? PyObject_GetAttrString(m->slave, "shell") : NULL;
    m->values = m->shell ? PyObject_GetAttrString(m->shell, "values") : NULL;
    m->step = m->values ? PyObject_GetAttrString(m->shell, "fmi_step") : NULL;
    if (!m->step) return -1;
    if (!m->types) {   /* the variables are fixed when the FMU is built: read them once */
        m->types = attr_text(m->shell, "fmi_types", &m->cb);
        m->causality = attr_text(m->shell, "fmi_causalities", &m->cb);
        PyObject *names = PyObject_GetAttrString(m->shell, "fmi_names");
        if (!m->types || !m->causality || !names) { Py_XDECREF(names); return -1; }
        m->n_vars = strlen(m->types);
        if (strlen(m->causality) != m->n_vars || PyList_Size(names) != (Py_ssize_t)m->n_vars) {
            Py_DECREF(names);
            logf_(m, fmi2Error, "the model's variable tables disagree (%zu types, %zu causalities)",
                  m->n_vars, strlen(m->causality));
            return -2;
        }
        m->names = (char **)allocate(m, m->n_vars * sizeof(char *));
        for (size_t i = 0; m->names && i < m->n_vars; i++) {
            const char *t = PyUnicode_AsUTF8AndSize(PyList_GetItem(names, (Py_ssize_t)i), NULL);
            m->names[i] = copy_string(&m->cb, t ? t : "?");
        }
        Py_DECREF(names);
        if (PyErr_Occurred()) return -1;
    }
    if (PyList_Size(m->values) != (Py_ssize_t)m->n_vars) {
        logf_(m, fmi2Error, "the model's value list has %zd entries, expected %zu",
              PyList_Size(m->values), m->n_vars);
        return -2;
    }
    return 0;
}

static void free_instance(Instance *m) {
    fmi2CallbackFreeMemory release = m->cb.freeMemory;
    if (m->names)
        for (size_t i = 0; i < m->n_vars; i++) release(m->names[i]);
    release(m->names);
    release(m->types);
    release(m->causality);
    release(m->resources);
    release(m->name);
    release(m);
}

/* "file:///a/b%20c/" -> "/a/b c" (also file:/a and file://localhost/a). */
static char *uri_to_path(const fmi2CallbackFunctions *cb, const char *uri) {
    const char *p = uri;
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
    else return NULL;
    char *out = (char *)cb->allocateMemory(strlen(p) + 1, 1);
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

/* ---- FMI 2.0: common functions ----------------------------------------------------------- */

FMI2_EXPORT const char *fmi2GetTypesPlatform(void) { return "default"; }
FMI2_EXPORT const char *fmi2GetVersion(void) { return "2.0"; }

FMI2_EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                           const fmi2String categories[]) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    int wanted[N_CATEGORIES] = {0};
    for (size_t i = 0; i < n; i++) {
        int k = categories && categories[i] ? category_index(categories[i]) : -1;
        if (k < 0) {
            logf_(m, fmi2Error, "fmi2SetDebugLogging: unknown log category '%s' (this FMU has "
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
                                          fmi2Boolean visible, fmi2Boolean loggingOn) {
    if (!functions || !functions->allocateMemory || !functions->freeMemory) return NULL;
    const char *name = instanceName ? instanceName : "";
#define FAIL(...)                                                                               \
    do {                                                                                        \
        char text_[4096];                                                                      \
        snprintf(text_, sizeof text_, __VA_ARGS__);                                             \
        if (functions->logger)                                                                  \
            functions->logger(functions->componentEnvironment, name, fmi2Error,                 \
                              "logStatusError", "%s", text_);                                   \
    } while (0)
    if (fmuType != fmi2CoSimulation) {
        FAIL("fmi2Instantiate: " WAVECOSIM_CLASS " is a co-simulation FMU only (fmuType = %d)",
             (int)fmuType);
        return NULL;
    }
    if (!guid || strcmp(guid, WAVECOSIM_GUID) != 0) {
        FAIL("fmi2Instantiate: GUID %s does not match this binary's " WAVECOSIM_GUID
             " (modelDescription.xml and binary from different builds?)", guid ? guid : "(null)");
        return NULL;
    }
    if (!resourceLocation) {
        FAIL("fmi2Instantiate: no resourceLocation: the model lives in the FMU's resources folder");
        return NULL;
    }
    const char *problem = load_python(functions, name);
    if (problem) {
        FAIL("fmi2Instantiate: %s", problem);
        return NULL;
    }
    Instance *m = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    if (!m) return NULL;
    memcpy((void *)&m->cb, functions, sizeof(fmi2CallbackFunctions));
    m->name = copy_string(functions, name);
    m->resources = uri_to_path(functions, resourceLocation);
    m->visible = visible ? 1 : 0;
    m->logging_on = loggingOn ? 1 : 0;
    m->all_categories = 1;
    m->mode = INSTANTIATED;
    if (!m->name || !m->resources) {
        FAIL("fmi2Instantiate: resourceLocation '%s' is not a file: URI", resourceLocation);
        free_instance(m);
        return NULL;
    }
    PyGILState_STATE gil = PyGILState_Ensure();
    m->cls = slave_class(m->resources);
    int rc = m->cls ? new_slave(m) : -1;
    if (rc != 0) {
        if (rc == -1) python_error(m, "fmi2Instantiate");
        flush_log(m);
        drop_slave(m);
        CLEAR(m->cls);
        PyGILState_Release(gil);
        free_instance(m);
        return NULL;
    }
    flush_log(m);
    PyGILState_Release(gil);
    return m;
#undef FAIL
}

FMI2_EXPORT void fmi2FreeInstance(fmi2Component c) {
    Instance *m = (Instance *)c;
    if (!m) return;
    if (Py_IsInitialized()) {   /* else the interpreter, and every object, is gone already */
        PyGILState_STATE gil = PyGILState_Ensure();
        drop_slave(m);
        CLEAR(m->cls);
        PyGILState_Release(gil);
    }
    free_instance(m);
}

/* No model to call: a failed fmi2Reset dropped it (only fmi2Reset again or fmi2FreeInstance
 * help), or the host's Python has shut down. */
static int unusable(Instance *m, const char *what) {
    if (!Py_IsInitialized()) {
        logf_(m, fmi2Error, "%s: the Python interpreter has been shut down", what);
        return 1;
    }
    if (!m->slave && strcmp(what, "fmi2Reset") != 0) {
        logf_(m, fmi2Error, "%s: the instance has no model after a failed fmi2Reset", what);
        return 1;
    }
    return 0;
}

/* The pattern of every call into Python below: take the GIL, call, forward the log, release. */
#define ENTER(what, allowed)                                                                    \
    Instance *m = (Instance *)c;                                                                \
    if (!m) return fmi2Error;                                                                   \
    if (refused(m, what, allowed) || unusable(m, what)) return fmi2Error;                       \
    PyGILState_STATE gil = PyGILState_Ensure();                                                 \
    fmi2Status status = fmi2OK;                                                                 \
    const char *what_ = what
#define LEAVE()                                                                                 \
    flush_log(m);                                                                               \
    PyGILState_Release(gil);                                                                    \
    return status

/* Call a method of the slave with the given arguments (steals them); fmi2Error on exception. */
static fmi2Status call(Instance *m, PyObject *target, const char *method, const char *what,
                       PyObject *a, PyObject *b, PyObject *d) {
    PyObject *f = PyObject_GetAttrString(target, method);
    PyObject *r = NULL;
    if (f) r = PyObject_CallFunctionObjArgs(f, a, b, d, NULL);
    Py_XDECREF(f);
    Py_XDECREF(a);
    Py_XDECREF(b);
    Py_XDECREF(d);
    if (!r) return python_error(m, what);
    Py_DECREF(r);
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ENTER("fmi2SetupExperiment", BIT(INSTANTIATED));
    status = call(m, m->slave, "setup_experiment", what_, PyFloat_FromDouble(startTime),
                  stopTimeDefined ? PyFloat_FromDouble(stopTime) : Py_BuildValue(""),
                  toleranceDefined ? PyFloat_FromDouble(tolerance) : Py_BuildValue(""));
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER("fmi2EnterInitializationMode", BIT(INSTANTIATED));
    status = call(m, m->slave, "enter_initialization_mode", what_, NULL, NULL, NULL);
    if (status == fmi2OK) m->mode = INIT_MODE;
    LEAVE();
}

/* A status the Python side returned (0 ok ... 3 error); fmi2Error on anything else. */
static fmi2Status returned_status(Instance *m, PyObject *r, const char *what) {
    if (!r) return python_error(m, what);
    long s = PyLong_AsLong(r);
    Py_DECREF(r);
    if (PyErr_Occurred()) return python_error(m, what);
    if (s < fmi2OK || s > fmi2Error) {
        logf_(m, fmi2Error, "%s: the model returned status %ld", what, s);
        s = fmi2Error;
    }
    if (s == fmi2Error) m->mode = ERROR_STATE;
    return (fmi2Status)s;
}

FMI2_EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER("fmi2ExitInitializationMode", BIT(INIT_MODE));
    status = returned_status(m, PyObject_CallMethod(m->shell, "fmi_exit_initialization", NULL),
                             what_);
    if (status <= fmi2Warning) m->mode = STEP_MODE;
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER("fmi2Terminate", BIT(INIT_MODE) | BIT(STEP_MODE) | BIT(ERROR_STATE));
    status = call(m, m->slave, "terminate", what_, NULL, NULL, NULL);
    m->mode = TERMINATED;
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2Reset(fmi2Component c) {
    ENTER("fmi2Reset", ANY);
    int rc = new_slave(m);
    status = rc == 0 ? fmi2OK : rc == -1 ? python_error(m, what_) : fmi2Error;
    m->mode = status == fmi2OK ? INSTANTIATED : ERROR_STATE;
    LEAVE();
}

/* ---- getting and setting variables ------------------------------------------------------- */

#define GETTABLE ANY
#define SETTABLE (BIT(INSTANTIATED) | BIT(INIT_MODE) | BIT(STEP_MODE))

/* Get or set through a Python method of `target` (the shell's get_real/set_real, the slave's
 * get_integer/...), with lists built and read by `type`: R(eal), I(nteger), B(oolean), S(tring).
 * The value references are checked first. */
static fmi2Status get_via_python(Instance *m, const char *what, PyObject *target,
                                 const char *method, char type, const fmi2ValueReference vr[],
                                 size_t n, void *out) {
    if (bad_references(m, what, vr, n, type, 0)) return fmi2Error;
    PyObject *r = PyObject_CallMethod(target, method, "(N)", vr_list(vr, n));
    if (!r) return python_error(m, what);
    if (type == 'S') {   /* the strings must live until the next call: keep the list */
        CLEAR(m->strings);
        m->strings = r;
    }
    for (size_t k = 0; k < n; k++) {
        PyObject *item = PyList_GetItem(r, (Py_ssize_t)k);
        if (!item) break;
        if (type == 'R') ((fmi2Real *)out)[k] = PyFloat_AsDouble(item);
        else if (type == 'S') ((fmi2String *)out)[k] = PyUnicode_AsUTF8AndSize(item, NULL);
        else if (type == 'B') ((fmi2Boolean *)out)[k] = PyObject_IsTrue(item) > 0;
        else ((fmi2Integer *)out)[k] = (fmi2Integer)PyLong_AsLong(item);
    }
    if (type != 'S') Py_DECREF(r);
    return PyErr_Occurred() ? python_error(m, what) : fmi2OK;
}

static fmi2Status set_via_python(Instance *m, const char *what, PyObject *target,
                                 const char *method, char type, const fmi2ValueReference vr[],
                                 size_t n, const void *in) {
    if (bad_references(m, what, vr, n, type, 1)) return fmi2Error;
    PyObject *values = PyList_New((Py_ssize_t)n);
    for (size_t k = 0; values && k < n; k++) {
        PyObject *v;
        if (type == 'R') {
            v = PyFloat_FromDouble(((const fmi2Real *)in)[k]);
        } else if (type == 'S') {
            const char *s = ((const fmi2String *)in)[k];
            v = PyUnicode_FromString(s ? s : "");
        } else if (type == 'B') {
            v = PyBool_FromLong(((const fmi2Boolean *)in)[k]);
        } else {
            v = PyLong_FromLong(((const fmi2Integer *)in)[k]);
        }
        PyList_SetItem(values, (Py_ssize_t)k, v);
    }
    PyObject *r = PyObject_CallMethod(target, method, "NN", vr_list(vr, n), values);
    if (!r) return python_error(m, what);
    Py_DECREF(r);
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[]) {
    ENTER("fmi2GetReal", GETTABLE);
    if (m->mode == INSTANTIATED || m->mode == INIT_MODE) {
        /* the shell works out outputs from the parameters and inputs set so far */
        status = get_via_python(m, what_, m->shell, "get_real", 'R', vr, nvr, value);
    } else if (bad_references(m, what_, vr, nvr, 'R', 0)) {
        status = fmi2Error;
    } else {   /* straight from the list */
        for (size_t k = 0; k < nvr; k++)
            value[k] = PyFloat_AsDouble(PyList_GetItem(m->values, (Py_ssize_t)vr[k]));
        if (PyErr_Occurred()) status = python_error(m, what_);
    }
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[]) {
    ENTER("fmi2SetReal", SETTABLE);
    if (m->mode != STEP_MODE) {
        status = set_via_python(m, what_, m->shell, "set_real", 'R', vr, nvr, value);
    } else if (bad_references(m, what_, vr, nvr, 'R', 1)) {
        status = fmi2Error;
    } else {   /* inputs only (checked above): straight into the list */
        for (size_t k = 0; k < nvr && status == fmi2OK; k++)
            if (PyList_SetItem(m->values, (Py_ssize_t)vr[k], PyFloat_FromDouble(value[k])) < 0)
                status = python_error(m, what_);
    }
    LEAVE();
}

/* Integer, Boolean and String variables are parameters: through the slave's own methods. */

FMI2_EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Integer value[]) {
    ENTER("fmi2GetInteger", GETTABLE);
    status = get_via_python(m, what_, m->slave, "get_integer", 'I', vr, nvr, value);
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Boolean value[]) {
    ENTER("fmi2GetBoolean", GETTABLE);
    status = get_via_python(m, what_, m->slave, "get_boolean", 'B', vr, nvr, value);
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[]) {
    ENTER("fmi2GetString", GETTABLE);
    status = get_via_python(m, what_, m->slave, "get_string", 'S', vr, nvr, value);
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Integer value[]) {
    ENTER("fmi2SetInteger", SETTABLE);
    status = set_via_python(m, what_, m->slave, "set_integer", 'I', vr, nvr, value);
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[]) {
    ENTER("fmi2SetBoolean", SETTABLE);
    status = set_via_python(m, what_, m->slave, "set_boolean", 'B', vr, nvr, value);
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[]) {
    ENTER("fmi2SetString", SETTABLE);
    status = set_via_python(m, what_, m->slave, "set_string", 'S', vr, nvr, value);
    LEAVE();
}

/* ---- FMU state ----------------------------------------------------------------------------- */

/* Put `state` (a new reference) in the host's handle: overwrite the state it holds, or make one. */
static fmi2Status store_state(Instance *m, fmi2FMUstate *FMUstate, PyObject *state) {
    State *s = (State *)*FMUstate;
    if (s) {
        CLEAR(s->state);
        CLEAR(s->bytes);
    } else {
        s = (State *)allocate(m, sizeof(State));
        if (!s) {
            Py_DECREF(state);
            return fmi2Error;
        }
        *FMUstate = s;
    }
    s->state = state;
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER("fmi2GetFMUstate", ANY);
    PyObject *state = FMUstate ? PyObject_CallMethod(m->slave, "_get_fmu_state", NULL) : NULL;
    if (!FMUstate) {
        logf_(m, fmi2Error, "fmi2GetFMUstate: no place for the state (FMUstate is NULL)");
        status = fmi2Error;
    } else if (!state) {
        status = python_error(m, what_);
    } else {
        status = store_state(m, FMUstate, state);
    }
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ENTER("fmi2SetFMUstate", ANY);
    State *s = (State *)FMUstate;
    if (!s || !s->state) {
        logf_(m, fmi2Error, "fmi2SetFMUstate: no state given");
        status = fmi2Error;
    } else {
        Py_INCREF(s->state);
        Mode before = m->mode;
        m->mode = STEP_MODE;   /* not an error while the state is restored */
        status = call(m, m->slave, "_set_fmu_state", what_, s->state, NULL, NULL);
        if (status == fmi2OK) {   /* FMI: a restored state leaves the error state */
            PyObject *running = PyObject_GetAttrString(m->shell, "running");
            int r = running ? PyObject_IsTrue(running) : -1;
            Py_XDECREF(running);
            if (r < 0) status = python_error(m, what_);
            else m->mode = r ? STEP_MODE : (before == INSTANTIATED ? INSTANTIATED : INIT_MODE);
        }
    }
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    if (!FMUstate || !*FMUstate) return fmi2OK;
    State *s = (State *)*FMUstate;
    if (Py_IsInitialized()) {
        PyGILState_STATE gil = PyGILState_Ensure();
        CLEAR(s->state);
        CLEAR(s->bytes);
        PyGILState_Release(gil);
    }
    m->cb.freeMemory(s);
    *FMUstate = NULL;
    return fmi2OK;
}

static fmi2Status serialized(Instance *m, State *s, const char *what) {
    if (!s || !s->state) {
        logf_(m, fmi2Error, "%s: no state given", what);
        return fmi2Error;
    }
    if (s->bytes) return fmi2OK;
    s->bytes = PyObject_CallMethod(m->slave, "_fmu_state_to_bytes", "(O)", s->state);
    return s->bytes ? fmi2OK : python_error(m, what);
}

FMI2_EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate,
                                                  size_t *size) {
    ENTER("fmi2SerializedFMUstateSize", ANY);
    status = serialized(m, (State *)FMUstate, what_);
    if (status == fmi2OK) *size = (size_t)PyBytes_Size(((State *)FMUstate)->bytes);
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                             fmi2Byte serializedState[], size_t size) {
    ENTER("fmi2SerializeFMUstate", ANY);
    status = serialized(m, (State *)FMUstate, what_);
    if (status == fmi2OK) {
        PyObject *bytes = ((State *)FMUstate)->bytes;
        size_t n = (size_t)PyBytes_Size(bytes);
        if (n != size) {
            logf_(m, fmi2Error, "fmi2SerializeFMUstate: buffer of %zu bytes, the state has %zu "
                  "(ask fmi2SerializedFMUstateSize)", size, n);
            status = fmi2Error;
        } else {
            memcpy(serializedState, PyBytes_AsString(bytes), n);
        }
    }
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                               size_t size, fmi2FMUstate *FMUstate) {
    ENTER("fmi2DeSerializeFMUstate", ANY);
    if (!FMUstate || (size > 0 && !serializedState)) {
        logf_(m, fmi2Error, "fmi2DeSerializeFMUstate: no %s given",
              FMUstate ? "serialized state" : "place for the state");
        status = fmi2Error;
        LEAVE();
    }
    PyObject *bytes = PyBytes_FromStringAndSize(serializedState, (Py_ssize_t)size);
    PyObject *state = bytes ? PyObject_CallMethod(m->slave, "_fmu_state_from_bytes", "(O)", bytes)
                            : NULL;
    Py_XDECREF(bytes);
    if (!state) {
        status = python_error(m, what_);
    } else {
        status = store_state(m, FMUstate, state);
    }
    LEAVE();
}

/* ---- what this FMU does not do (its capability flags say so) --------------------------- */

static fmi2Status unsupported(fmi2Component c, const char *what, const char *flag) {
    Instance *m = (Instance *)c;
    if (m) logf_(m, fmi2Error, "%s is not supported (%s)", what, flag);
    return fmi2Error;
}

FMI2_EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[],
                                                    size_t nu, const fmi2ValueReference z[],
                                                    size_t nz, const fmi2Real du[], fmi2Real dz[]) {
    (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz;
    return unsupported(c, "fmi2GetDirectionalDerivative", "providesDirectionalDerivative = false");
}

FMI2_EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                   size_t nvr, const fmi2Integer order[],
                                                   const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives", "canInterpolateInputs = false");
}

FMI2_EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                    size_t nvr, const fmi2Integer order[],
                                                    fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives", "maxOutputDerivativeOrder = 0");
}

FMI2_EXPORT fmi2Status fmi2CancelStep(fmi2Component c) {
    return unsupported(c, "fmi2CancelStep", "fmi2DoStep never runs asynchronously");
}

/* ---- stepping ---------------------------------------------------------------------------- */

FMI2_EXPORT fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER("fmi2DoStep", BIT(STEP_MODE));
    PyObject *t = PyFloat_FromDouble(currentCommunicationPoint);
    PyObject *h = PyFloat_FromDouble(communicationStepSize);
    PyObject *r = t && h ? PyObject_CallFunctionObjArgs(m->step, t, h, NULL) : NULL;
    Py_XDECREF(t);
    Py_XDECREF(h);
    status = returned_status(m, r, what_);
    LEAVE();
}

/* The status queries are for asynchronous steps, which this FMU never takes. */
FMI2_EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStatus", "fmi2DoStep never returns fmi2Pending");
}

FMI2_EXPORT fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (s != fmi2LastSuccessfulTime || !value)
        return unsupported(c, "fmi2GetRealStatus other than fmi2LastSuccessfulTime", "no pending steps");
    ENTER("fmi2GetRealStatus", ANY);
    PyObject *t = PyObject_GetAttrString(m->shell, "t");
    *value = t ? PyFloat_AsDouble(t) : 0.0;
    Py_XDECREF(t);
    if (PyErr_Occurred()) status = python_error(m, what_);
    LEAVE();
}

FMI2_EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Integer *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetIntegerStatus", "no integer status kinds in FMI 2.0");
}

FMI2_EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Boolean *value) {
    Instance *m = (Instance *)c;
    if (!m) return fmi2Error;
    if (s != fmi2Terminated || !value)
        return unsupported(c, "fmi2GetBooleanStatus other than fmi2Terminated", "no pending steps");
    *value = fmi2False;   /* the model never asks to end the simulation */
    return fmi2OK;
}

FMI2_EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s,
                                           fmi2String *value) {
    (void)s; (void)value;
    return unsupported(c, "fmi2GetStringStatus", "fmi2DoStep never returns fmi2Pending");
}
