/* Parameter values of one block instance, by name (see wc_block.h). A small linear table: a
 * block has at most a few dozen parameters and reads them once, at create. */
#include "wc_block.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { WC_REAL, WC_INT, WC_STRING };

typedef struct {
    char *name;
    int type;
    double real;
    int integer;
    char *string;
} wc_entry;

struct wc_params {
    wc_entry *entries;
    size_t n, cap;
};

wc_params *wc_params_new(void) { return calloc(1, sizeof(wc_params)); }

void wc_params_free(wc_params *p)
{
    if (!p) return;
    for (size_t i = 0; i < p->n; i++) {
        free(p->entries[i].name);
        free(p->entries[i].string);
    }
    free(p->entries);
    free(p);
}

static wc_entry *find(const wc_params *p, const char *name)
{
    for (size_t i = 0; i < p->n; i++)
        if (strcmp(p->entries[i].name, name) == 0) return &p->entries[i];
    return NULL;
}

static wc_entry *slot(wc_params *p, const char *name)
{
    wc_entry *e = find(p, name);
    if (e) {
        free(e->string);
        e->string = NULL;
        return e;
    }
    if (p->n == p->cap) {
        size_t cap = p->cap ? 2 * p->cap : 32;
        wc_entry *grown = realloc(p->entries, cap * sizeof(wc_entry));
        if (!grown) return NULL;
        p->entries = grown;
        p->cap = cap;
    }
    e = &p->entries[p->n];
    memset(e, 0, sizeof *e);
    e->name = strdup(name);
    if (!e->name) return NULL;
    p->n++;
    return e;
}

int wc_params_set_real(wc_params *p, const char *name, double value)
{
    wc_entry *e = slot(p, name);
    if (!e) return -1;
    e->type = WC_REAL;
    e->real = value;
    return 0;
}

int wc_params_set_int(wc_params *p, const char *name, int value)
{
    wc_entry *e = slot(p, name);
    if (!e) return -1;
    e->type = WC_INT;
    e->integer = value;
    return 0;
}

int wc_params_set_string(wc_params *p, const char *name, const char *value)
{
    wc_entry *e = slot(p, name);
    if (!e) return -1;
    e->type = WC_STRING;
    e->string = strdup(value ? value : "");
    return e->string ? 0 : -1;
}

int wc_param_real(const wc_params *p, const char *name, double *out)
{
    const wc_entry *e = find(p, name);
    if (!e || e->type != WC_REAL) return -1;
    *out = e->real;
    return 0;
}

int wc_param_int(const wc_params *p, const char *name, int *out)
{
    const wc_entry *e = find(p, name);
    if (!e || e->type != WC_INT) return -1;
    *out = e->integer;
    return 0;
}

const char *wc_param_string(const wc_params *p, const char *name)
{
    const wc_entry *e = find(p, name);
    return e && e->type == WC_STRING ? e->string : NULL;
}

int wc_param_vector(const wc_params *p, const char *name, double *out, int max)
{
    char key[256];
    int i;
    for (i = 0; i < max; i++) {
        snprintf(key, sizeof key, "%s[%d]", name, i + 1);
        if (wc_param_real(p, key, &out[i]) != 0) break;
    }
    return i;
}

int wc_param_ints(const wc_params *p, const char *name, int *out, int max)
{
    char key[256];
    int i;
    for (i = 0; i < max; i++) {
        snprintf(key, sizeof key, "%s[%d]", name, i + 1);
        if (wc_param_int(p, key, &out[i]) != 0) break;
    }
    return i;
}

int wc_fail(wc_error *err, const char *fmt, ...)
{
    if (err) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err->text, sizeof err->text, fmt, ap);
        va_end(ap);
    }
    return -1;
}

size_t wc_params_count(const wc_params *p) { return p->n; }

const char *wc_params_entry(const wc_params *p, size_t i, char *type, double *real, int *integer,
                            const char **string)
{
    if (i >= p->n) return NULL;
    const wc_entry *e = &p->entries[i];
    *type = e->type == WC_REAL ? 'R' : e->type == WC_INT ? 'I' : 'S';
    *real = e->real;
    *integer = e->integer;
    *string = e->string;
    return e->name;
}
