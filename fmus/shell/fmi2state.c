/* The FMU state of a compiled FMU as JSON, in the layout of fmus/python_fmu.py BlockShell.get_state:
 *
 *   {"block": [...], "inputs": [...], "parameters": [...], "t": "0x1p-4", "running": true}
 *
 * "block" is the block's state (its bytes, read as doubles; the entries of a group declared
 * integer written as JSON integers) and "inputs" the inputs: the floating-point entries,
 * which the master may treat as a vector (cosim.component.state_floats)
 * and write back perturbed through Python's json (hence a reader for any JSON spacing and for
 * NaN/Infinity). What is fixed for a run is not written as a float: Real parameters and the
 * time as C99 hexadecimal strings (exact), Integer parameters as integers, String ones as
 * strings. Doubles are written with 17 significant digits: they read back bit for bit. */
#include "wc_fmu.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- writing ----------------------------------------------------------------------------- */

typedef struct {
    char *text;
    size_t n, cap;
    int failed;
} buffer;

static void put(buffer *b, const char *s, size_t n)
{
    if (b->failed) return;
    if (b->n + n + 1 > b->cap) {
        size_t cap = b->cap ? b->cap : 256;
        while (cap < b->n + n + 1) cap *= 2;
        char *grown = realloc(b->text, cap);
        if (!grown) {
            b->failed = 1;
            return;
        }
        b->text = grown;
        b->cap = cap;
    }
    memcpy(b->text + b->n, s, n);
    b->n += n;
    b->text[b->n] = '\0';
}

static void puts_(buffer *b, const char *s) { put(b, s, strlen(s)); }

static void put_double(buffer *b, double x)
{
    char s[40];
    if (isnan(x)) snprintf(s, sizeof s, "NaN");
    else if (isinf(x)) snprintf(s, sizeof s, x > 0 ? "Infinity" : "-Infinity");
    else {
        snprintf(s, sizeof s, "%.17g", x);
        if (!strpbrk(s, ".e")) strcat(s, ".0");   /* a float to JSON readers, not an int */
    }
    puts_(b, s);
}

static void put_string(buffer *b, const char *s)
{
    puts_(b, "\"");
    for (; s && *s; s++) {
        char esc[8];
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\') {
            esc[0] = '\\';
            esc[1] = (char)c;
            put(b, esc, 2);
        } else if (c < 0x20) {
            snprintf(esc, sizeof esc, "\\u%04x", c);
            puts_(b, esc);
        } else {
            put(b, (const char *)&c, 1);
        }
    }
    puts_(b, "\"");
}

static void put_doubles(buffer *b, const double *x, size_t n)
{
    puts_(b, "[");
    for (size_t i = 0; i < n; i++) {
        if (i) puts_(b, ", ");
        put_double(b, x[i]);
    }
    puts_(b, "]");
}

char *wc_state_to_json(const wc_state *s, const wc_variable *vars, size_t *size)
{
    buffer b = {0};
    char hex[40];
    puts_(&b, "{\"block\": ");
    if (s->block_json) {
        puts_(&b, s->block_json);   /* a block whose state is one JSON value */
    } else {
        /* group by group: an integer group's whole entries as JSON integers */
        puts_(&b, "[");
        size_t i = 0;
        for (int g = 0; g < s->n_groups; g++)
            for (int j = 0; j < s->group_size[g] && i < s->n_block; j++, i++) {
                double x = s->block[i];
                if (i) puts_(&b, ", ");
                if (s->group_int[g] && fabs(x) <= 9007199254740992.0 && x == (double)(long long)x) {
                    snprintf(hex, sizeof hex, "%lld", (long long)x);
                    puts_(&b, hex);
                } else {
                    put_double(&b, x);
                }
            }
        for (; i < s->n_block; i++) {
            if (i) puts_(&b, ", ");
            put_double(&b, s->block[i]);
        }
        puts_(&b, "]");
    }
    puts_(&b, ", \"inputs\": ");
    put_doubles(&b, s->inputs, s->n_inputs);
    puts_(&b, ", \"parameters\": [");
    for (size_t vr = 0; vr < s->n_params; vr++) {
        if (vr) puts_(&b, ", ");
        if (vars[vr].type == 'R') {
            snprintf(hex, sizeof hex, "%a", s->params.reals[vr]);
            put_string(&b, hex);
        } else if (vars[vr].type == 'I') {
            snprintf(hex, sizeof hex, "%d", s->params.ints[vr]);
            puts_(&b, hex);
        } else {
            put_string(&b, s->params.strings[vr]);
        }
    }
    snprintf(hex, sizeof hex, "%a", s->t);
    puts_(&b, "], \"t\": ");
    put_string(&b, hex);
    puts_(&b, s->running ? ", \"running\": true}" : ", \"running\": false}");
    if (b.failed) {
        free(b.text);
        return NULL;
    }
    *size = b.n;
    return b.text;
}

/* ---- reading ----------------------------------------------------------------------------- */

typedef struct {
    const char *p, *end, *start;
    wc_error *err;
} reader;

static void skip(reader *r)
{
    while (r->p < r->end && (*r->p == ' ' || *r->p == '\n' || *r->p == '\t' || *r->p == '\r'))
        r->p++;
}

static int expect(reader *r, char c)
{
    skip(r);
    if (r->p < r->end && *r->p == c) {
        r->p++;
        return 0;
    }
    return wc_fail(r->err, "not a state of a wavecosim FMU (expected '%c' at byte %ld)", c,
                   (long)(r->p - r->start));
}

static int word(reader *r, const char *w)
{
    size_t n = strlen(w);
    if ((size_t)(r->end - r->p) >= n && memcmp(r->p, w, n) == 0) {
        r->p += n;
        return 1;
    }
    return 0;
}

/* four hexadecimal digits (the buffer need not end in a NUL) */
static int hex4(const char *p, unsigned *code)
{
    *code = 0;
    for (int i = 0; i < 4; i++) {
        char c = p[i];
        int d = c >= '0' && c <= '9' ? c - '0' : c >= 'a' && c <= 'f' ? c - 'a' + 10
              : c >= 'A' && c <= 'F' ? c - 'A' + 10 : -1;
        if (d < 0) return 0;
        *code = *code * 16 + (unsigned)d;
    }
    return 1;
}

/* a JSON string into out (ASCII escapes and \uXXXX below 0x800), NUL-terminated */
static int read_string(reader *r, char *out, size_t size)
{
    if (expect(r, '"')) return -1;
    size_t n = 0;
    while (r->p < r->end && *r->p != '"') {
        char c = *r->p++;
        if (c == '\\' && r->p < r->end) {
            char e = *r->p++;
            unsigned code = 0;
            if (e == 'u' && r->end - r->p >= 4 && hex4(r->p, &code)) {
                r->p += 4;
                if (code < 0x80) {
                    c = (char)code;
                } else {
                    if (n + 2 < size) {
                        out[n++] = (char)(0xC0 | (code >> 6));
                        out[n++] = (char)(0x80 | (code & 0x3F));
                    }
                    continue;
                }
            } else {
                c = e == 'n' ? '\n' : e == 't' ? '\t' : e == 'r' ? '\r' : e == 'b' ? '\b'
                  : e == 'f' ? '\f' : e;
            }
        }
        if (n + 1 < size) out[n++] = c;
    }
    out[n] = '\0';
    return expect(r, '"');
}

static int read_number(reader *r, double *x)
{
    skip(r);
    if (word(r, "NaN")) *x = NAN;
    else if (word(r, "Infinity")) *x = INFINITY;
    else if (word(r, "-Infinity")) *x = -INFINITY;
    else {
        char tmp[64];
        size_t n = 0;
        while (r->p + n < r->end && n + 1 < sizeof tmp && r->p[n]
               && strchr("+-0123456789.eE", r->p[n])) {
            tmp[n] = r->p[n];
            n++;
        }
        tmp[n] = '\0';
        char *stop;
        *x = strtod(tmp, &stop);
        if (!n || *stop) {
            int shown = r->end - r->p < 20 ? (int)(r->end - r->p) : 20;   /* no NUL at the end */
            return wc_fail(r->err, "not a state of a wavecosim FMU (a number expected, found "
                           "'%.*s')", shown, r->p);
        }
        r->p += n;
    }
    return 0;
}

/* an array of numbers; *out malloc'ed */
static int read_doubles(reader *r, double **out, size_t *n)
{
    size_t cap = 16;
    *n = 0;
    *out = malloc(cap * sizeof(double));
    if (!*out || expect(r, '[')) return -1;
    skip(r);
    if (r->p < r->end && *r->p == ']') {
        r->p++;
        return 0;
    }
    for (;;) {
        if (*n == cap) {
            double *grown = realloc(*out, (cap *= 2) * sizeof(double));
            if (!grown) return wc_fail(r->err, "out of memory reading a state");
            *out = grown;
        }
        if (read_number(r, &(*out)[(*n)++])) return -1;
        skip(r);
        if (r->p < r->end && *r->p == ',') {
            r->p++;
            continue;
        }
        return expect(r, ']');
    }
}

/* the parameter values, by value reference; s->n_params_found is how many there were (the
 * caller compares it with the FMU's) */
static int read_parameters(reader *r, const wc_variable *vars, size_t n_params, wc_state *s)
{
    if (expect(r, '[')) return -1;
    size_t k = 0;
    char text[1024];
    skip(r);
    if (r->p < r->end && *r->p == ']') {
        r->p++;
        s->n_params_found = 0;
        return 0;
    }
    for (;; k++) {
        skip(r);
        char type = k < n_params ? vars[k].type : '?';
        if (r->p < r->end && *r->p == '"') {
            if (read_string(r, text, sizeof text)) return -1;
            if (type == 'R') {
                char *stop;
                s->params.reals[k] = strtod(text, &stop);
                if (*stop || !*text)
                    return wc_fail(r->err, "not a state of a wavecosim FMU (parameter %s = '%s' "
                                   "is not a hexadecimal float)", vars[k].name, text);
            } else if (type == 'S') {
                free(s->params.strings[k]);
                s->params.strings[k] = strdup(text);
            } else if (type == 'I') {
                return wc_fail(r->err, "not a state of a wavecosim FMU (parameter %s = '%s' is "
                               "not an integer)", vars[k].name, text);
            }
        } else {
            double x;
            if (read_number(r, &x)) return -1;
            if (type == 'I') s->params.ints[k] = (int)x;
            else if (type != '?')
                return wc_fail(r->err, "not a state of a wavecosim FMU (parameter %s is a "
                               "number, expected a string)", vars[k].name);
        }
        skip(r);
        if (r->p < r->end && *r->p == ',') {
            r->p++;
            continue;
        }
        s->n_params_found = k + 1;
        return expect(r, ']');
    }
}

/* past one JSON value (any type), 0; -1 if the text ends inside it */
static int skip_value(reader *r)
{
    skip(r);
    int depth = 0, in_string = 0;
    while (r->p < r->end) {
        char c = *r->p++;
        if (in_string) {
            if (c == '\\' && r->p < r->end) r->p++;
            else if (c == '"') in_string = 0;
            if (!in_string && depth == 0) return 0;
            continue;
        }
        if (c == '"') in_string = 1;
        else if (c == '[' || c == '{') depth++;
        else if (c == ']' || c == '}') {
            if (depth == 0) {       /* the end of what holds a plain value */
                r->p--;
                return 0;
            }
            if (--depth == 0) return 0;
        } else if (depth == 0 && (c == ',' || c == ' ' || c == '\n' || c == '\t' || c == '\r')) {
            r->p--;
            return 0;
        }
    }
    return depth == 0 && !in_string ? 0 : -1;
}

int wc_state_from_json(const char *text, size_t size, const wc_variable *vars, size_t n_params,
                       wc_state *s, wc_error *err)
{
    reader r = {text, text + size, text, err};
    int seen = 0;
    memset(s, 0, sizeof *s);
    s->n_params = n_params;
    s->params.reals = calloc(n_params + 1, sizeof(double));
    s->params.ints = calloc(n_params + 1, sizeof(int));
    s->params.strings = calloc(n_params + 1, sizeof(char *));
    if (!s->params.reals || !s->params.ints || !s->params.strings)
        return wc_fail(err, "out of memory reading a state");
    if (expect(&r, '{')) return -1;
    for (;;) {
        char key[32];
        if (read_string(&r, key, sizeof key) || expect(&r, ':')) return -1;
        int rc;
        if (strcmp(key, "block") == 0) {
            /* the value's text as it is (for a block whose state is JSON), and as doubles when
             * it is an array of numbers (the compiled blocks) */
            skip(&r);
            const char *from = r.p;
            if (skip_value(&r)) return wc_fail(err, "not a state of a wavecosim FMU (its block "
                                               "entry is cut short)");
            s->block_json = malloc((size_t)(r.p - from) + 1);
            if (!s->block_json) return wc_fail(err, "out of memory reading a state");
            memcpy(s->block_json, from, (size_t)(r.p - from));
            s->block_json[r.p - from] = '\0';
            reader numbers = {from, r.p, text, err};
            wc_error ignored;
            numbers.err = &ignored;
            s->block_is_doubles = read_doubles(&numbers, &s->block, &s->n_block) == 0;
            rc = 0;
            seen |= 1;
        } else if (strcmp(key, "inputs") == 0) {
            rc = read_doubles(&r, &s->inputs, &s->n_inputs);
            seen |= 2;
        } else if (strcmp(key, "parameters") == 0) {
            rc = read_parameters(&r, vars, n_params, s);
            seen |= 4;
        } else if (strcmp(key, "t") == 0) {
            char t[64], *stop;
            rc = read_string(&r, t, sizeof t);
            s->t = strtod(t, &stop);
            if (!rc && (*stop || !*t)) rc = wc_fail(err, "not a state of a wavecosim FMU (t = "
                                                    "'%s')", t);
            seen |= 8;
        } else if (strcmp(key, "running") == 0) {
            skip(&r);
            rc = word(&r, "true") ? (s->running = 1, 0) : word(&r, "false") ? (s->running = 0, 0)
                 : wc_fail(err, "not a state of a wavecosim FMU (running is not true or false)");
            seen |= 16;
        } else {
            rc = wc_fail(err, "not a state of a wavecosim FMU (unknown entry '%s')", key);
        }
        if (rc) return -1;
        skip(&r);
        if (r.p < r.end && *r.p == ',') {
            r.p++;
            continue;
        }
        if (expect(&r, '}')) return -1;
        break;
    }
    if (seen != 31)
        return wc_fail(err, "not a state of a wavecosim FMU (it lacks block, inputs, "
                       "parameters, t or running)");
    return 0;
}

void wc_state_clear(wc_state *s)
{
    free(s->block);
    free(s->block_json);
    free(s->inputs);
    if (s->params.strings)
        for (size_t k = 0; k < s->n_params; k++) free(s->params.strings[k]);
    free(s->params.reals);
    free(s->params.ints);
    free(s->params.strings);
    memset(s, 0, sizeof *s);
}
