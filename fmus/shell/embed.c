/* The embedded interpreter of wavecosim's FMI shell: started only in a host without Python.
 *
 * Python's default path configuration derives the standard library from PATH (the first
 * `python3` there) and PYTHONHOME, not from the libpython actually loaded; mixing one Python's
 * library with another's standard library fails at best and crashes the host at worst, and
 * Py_Initialize ends the process on failure. So the interpreter is configured here from the
 * library itself:
 *
 *   - its home is the installation the loaded libpython belongs to (found from its path, the
 *     standard library `lib/pythonX.Y/os.py` checked there before anything runs, for the same
 *     X.Y as the library's own version);
 *   - the configuration is isolated: no environment variable, no user site, no signal
 *     handlers installed in the host; PYTHONHOME is honoured only when it names that same home,
 *     PYTHONPATH only for entries that are not part of another Python installation; what is
 *     ignored is said in a warning;
 *   - Py_InitializeFromConfig reports failure instead of ending the process: every failure is
 *     a message for the FMU's log and fmi2Instantiate returns NULL.
 *
 * PyConfig is not part of the stable ABI, so this file is compiled against the full headers of
 * the Python the FMU was built with, and an embedded interpreter must be of that minor version
 * (a Python host may run any Python >= 3.11: it needs none of this). The Python functions are
 * reached through dlsym on the library, never through link-time symbols.
 */

#define _GNU_SOURCE
#include <Python.h>

#include <dirent.h>
#include <dlfcn.h>
#include <limits.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "embed.h"

#define EMBED_API(X)                                                                            \
    X(Py_GetVersion) X(PyConfig_InitIsolatedConfig) X(PyConfig_SetBytesString)                 \
    X(Py_InitializeFromConfig) X(PyConfig_Clear) X(PyStatus_Exception) X(PyStatus_IsExit)

#define EMBED_TYPEDEF(name) typedef __typeof__(&name) E_##name;
EMBED_API(EMBED_TYPEDEF)

static int is_file(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

static int is_dir(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

/* Cut `path` at its last '/' (in place): "/a/b/c" -> "/a/b"; "/a" -> "/". */
static void parent(char *path) {
    char *slash = strrchr(path, '/');
    if (slash == path) slash[1] = '\0';
    else if (slash) *slash = '\0';
}

/* Does `prefix` hold a standard library lib/pythonX.Y (os.py in it)? */
static int has_stdlib(const char *prefix, const char *xy) {
    char path[PATH_MAX + 64];
    snprintf(path, sizeof path, "%s/lib/python%s/os.py", prefix, xy);
    return is_file(path);
}

/* Does `prefix` hold the standard library of any Python 3 (lib/python3.*\/os.py)? A `lib`
 * that is a link does not count: on a merged-/usr system /lib is /usr/lib, and / is no
 * installation. */
static int has_any_stdlib(const char *prefix) {
    char lib[PATH_MAX + 8];
    struct stat st;
    snprintf(lib, sizeof lib, "%s%slib", prefix, strcmp(prefix, "/") ? "/" : "");
    if (lstat(lib, &st) != 0 || !S_ISDIR(st.st_mode)) return 0;
    DIR *d = opendir(lib);
    if (!d) return 0;
    int found = 0;
    for (struct dirent *e; !found && (e = readdir(d));) {
        char path[PATH_MAX + 300];
        if (strncmp(e->d_name, "python3.", 8) != 0) continue;
        snprintf(path, sizeof path, "%s/%s/os.py", lib, e->d_name);
        found = is_file(path);
    }
    closedir(d);
    return found;
}

/* The installation `path` is part of: the nearest folder at or above it that holds a
 * standard library, in `out`; 0 when it is part of none. */
static int installation_of(const char *path, char *out) {
    char p[PATH_MAX];
    if (!realpath(path, p)) return 0;
    for (;;) {
        if (has_any_stdlib(p)) {
            strcpy(out, p);
            return 1;
        }
        if (strcmp(p, "/") == 0) return 0;
        parent(p);
    }
}

/* The home of the libpython at `lib_path`: the nearest folder above it with lib/pythonX.Y. */
static int home_of(const char *lib_path, const char *xy, char *home) {
    char p[PATH_MAX];
    if (!realpath(lib_path, p)) return 0;
    for (int up = 0; up < 4 && strcmp(p, "/") != 0; up++) {
        parent(p);
        if (has_stdlib(p, xy)) {
            strcpy(home, p);
            return 1;
        }
    }
    return 0;
}

static void say(void (*warn)(void *, const char *), void *env, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void say(void (*warn)(void *, const char *), void *env, const char *fmt, ...) {
    char text[4096];
    va_list args;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    warn(env, text);
}

/* PYTHONPATH without the entries that are part of another Python installation than `home`
 * (those are named in a warning). Returns a malloc'd string, possibly empty. */
static char *own_pythonpath(const char *home, void (*warn)(void *, const char *), void *env) {
    const char *given = getenv("PYTHONPATH");
    size_t size = given ? strlen(given) + 1 : 1;
    char *kept = calloc(1, size), *dropped = calloc(1, size);
    char *copy = given ? strdup(given) : NULL;
    if (!kept || !dropped || (given && !copy)) {
        free(kept), free(dropped), free(copy);
        return NULL;
    }
    for (char *save = NULL, *entry = copy ? strtok_r(copy, ":", &save) : NULL; entry;
         entry = strtok_r(NULL, ":", &save)) {
        char owner[PATH_MAX];
        int foreign = installation_of(entry, owner) && strcmp(owner, home) != 0;
        char *to = foreign ? dropped : kept;
        if (*to) strcat(to, ":");
        strcat(to, entry);
    }
    if (*dropped)
        say(warn, env, "PYTHONPATH entries ignored by the embedded Python: %s (part of another "
            "Python installation than the libpython loaded, whose home is %s)", dropped, home);
    free(dropped);
    free(copy);
    return kept;
}

const char *wavecosim_embed(void *lib, const char *lib_path, char *message, size_t size,
                            void (*warn)(void *, const char *), void *env) {
#define EMBED_LOAD(name)                                                                        \
    E_##name p_##name = (E_##name)dlsym(lib, #name);                                            \
    if (!p_##name) {                                                                            \
        snprintf(message, size, "the libpython %s lacks %s (Python >= 3.11 needed)", lib_path, \
                 #name);                                                                        \
        return message;                                                                         \
    }
    EMBED_API(EMBED_LOAD)
    int major = 0, minor = 0;
    const char *version = p_Py_GetVersion();
    if (sscanf(version, "%d.%d", &major, &minor) != 2 || major != PY_MAJOR_VERSION ||
        minor != PY_MINOR_VERSION) {
        snprintf(message, size, "the libpython loaded, %s, is Python %d.%d; this FMU was built "
                 "with Python %d.%d, and an embedded interpreter must be of that version (its "
                 "configuration differs between versions): set WAVECOSIM_LIBPYTHON to a "
                 "libpython%d.%d, or run the FMU in a host that provides Python",
                 lib_path, major, minor, PY_MAJOR_VERSION, PY_MINOR_VERSION, PY_MAJOR_VERSION,
                 PY_MINOR_VERSION);
        return message;
    }
    char xy[16], home[PATH_MAX];
    snprintf(xy, sizeof xy, "%d.%d", major, minor);
    if (!home_of(lib_path, xy, home)) {
        snprintf(message, size, "no standard library of Python %s found for the libpython %s "
                 "(looked for lib/python%s/os.py in the folders above it)", xy, lib_path, xy);
        return message;
    }
    const char *given_home = getenv("PYTHONHOME");
    if (given_home && *given_home) {
        char prefix[PATH_MAX], real[PATH_MAX];
        snprintf(prefix, sizeof prefix, "%s", given_home);
        prefix[strcspn(prefix, ":")] = '\0';   /* PYTHONHOME=prefix[:exec_prefix] */
        if (!realpath(prefix, real) || strcmp(real, home) != 0)
            say(warn, env, "PYTHONHOME = '%s' ignored by the embedded Python: it is not the home "
                "of the libpython loaded (%s, home %s)%s", given_home, lib_path, home,
                is_dir(prefix) ? "" : "; it is not even a folder");
    }
    char *pythonpath = own_pythonpath(home, warn, env);
    if (!pythonpath) {
        snprintf(message, size, "out of memory while configuring the embedded Python");
        return message;
    }

    PyConfig config;
    p_PyConfig_InitIsolatedConfig(&config);   /* no environment, no user site */
    config.install_signal_handlers = 0;         /* the host's signals stay the host's */
    config.pathconfig_warnings = 0;             /* failures come back as a status, not stderr */
    config.parse_argv = 0;
    PyStatus status = p_PyConfig_SetBytesString(&config, &config.home, home);
    if (!p_PyStatus_Exception(status) && *pythonpath)
        status = p_PyConfig_SetBytesString(&config, &config.pythonpath_env, pythonpath);
    free(pythonpath);
    if (!p_PyStatus_Exception(status)) status = p_Py_InitializeFromConfig(&config);
    p_PyConfig_Clear(&config);
    if (p_PyStatus_Exception(status)) {
        snprintf(message, size, "the embedded Python (%s, home %s) did not start: %s%s%s", lib_path,
                 home, status.func ? status.func : "", status.func ? ": " : "",
                 p_PyStatus_IsExit(status) ? "it asked to exit" :
                 (status.err_msg ? status.err_msg : "unknown error"));
        return message;
    }
    return NULL;
}
