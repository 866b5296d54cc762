/* The parameter checks of fmus/block.py resolve() and parameters.py Parameter.validate, over
 * the declarations fmus/cbuild.py generates from the Parameter objects: the same order, the
 * same ranges and the same messages ("block parameter 'b' (wave impedance) = -1 Nms/rad: out
 * of range, expected 0 < b <= 1e+06"). */
#include "environment.h"
#include "parameters.h"
#include "wc_fmu.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

/* Parameter._fmt of the given value: "%g" for a real, "(a, b)" for a vector, 'text', 5 */
static void format_value(const wc_declared *d, const wc_values *v, char *out, size_t size)
{
    if (d->kind == 'c' || d->kind == 't') {
        const char *s = v->strings[d->first_vr] ? v->strings[d->first_vr] : "";
        snprintf(out, size, strchr(s, '\'') && !strchr(s, '"') ? "\"%s\"" : "'%s'", s);
    } else if (d->kind == 'i') {
        snprintf(out, size, "%d", v->ints[d->first_vr]);
    } else if (d->kind == 'v') {
        size_t used = (size_t)snprintf(out, size, "(");
        for (int i = 0; i < d->size && used < size; i++)
            used += (size_t)snprintf(out + used, size - used, "%s%g", i ? ", " : "",
                                     v->reals[d->first_vr + i]);
        if (used < size) snprintf(out + used, size - used, ")");
    } else {
        snprintf(out, size, "%g", v->reals[d->first_vr]);
    }
}

static int fail(const wc_declared *d, const wc_values *v, const char *why, wc_error *err)
{
    char value[512];
    format_value(d, v, value, sizeof value);
    int unit = d->unit[0] && d->kind != 'c' && d->kind != 't';
    return wc_fail(err, "%s%sparameter '%s' (%s) = %s%s%s: %s", d->owner, d->owner[0] ? " " : "",
                   d->name, d->doc, value, unit ? " " : "", unit ? d->unit : "", why);
}

/* Parameter._check_real */
static int check_real(const wc_declared *d, double x, const wc_values *v, wc_error *err)
{
    char why[600];
    if (!isfinite(x)) {
        snprintf(why, sizeof why, "expected a finite number (%s)", d->range_text);
        return fail(d, v, why, err);
    }
    if ((d->has_low && (x < d->low || (d->low_open && x == d->low)))
        || (d->has_high && (x > d->high || (d->high_open && x == d->high)))) {
        snprintf(why, sizeof why, "out of range, expected %s", d->range_text);
        return fail(d, v, why, err);
    }
    return 0;
}

static int check_one(const wc_declared *d, const wc_values *v, wc_error *err)
{
    if (d->kind == 't') return 0;   /* any text (a file name, '' for none): an FMU string is one */
    if (d->kind == 'c') {
        const char *s = v->strings[d->first_vr] ? v->strings[d->first_vr] : "";
        for (int i = 0; i < d->n_choices; i++)
            if (strcmp(s, d->choices[i]) == 0) return 0;
        char hint[300], why[600];
        wc_closest_hint(s, d->choices, d->n_choices, hint, sizeof hint);
        snprintf(why, sizeof why, "expected %s%s", d->range_text, hint);
        return fail(d, v, why, err);
    }
    if (d->kind == 'i') return check_real(d, (double)v->ints[d->first_vr], v, err);
    for (int i = 0; i < d->size; i++)
        if (check_real(d, v->reals[d->first_vr + i], v, err)) return -1;
    return 0;
}

static const wc_declared *find(const wc_declared *decl, int n, const char *name)
{
    for (int i = 0; i < n; i++)
        if (strcmp(decl[i].name, name) == 0) return &decl[i];
    return NULL;
}

int wc_check_parameters(const wc_model *model, const wc_values *v, wc_error *err)
{
    const wc_declared *decl = model->declared;
    const double *cross_defaults = model->cross_defaults;
    int n_decl = model->n_declared;
    /* resolve(): 'l' first (as the plant's), then the whole catalogue in its order */
    const wc_declared *l = find(decl, n_decl, "l");
    if (l && check_one(l, v, err)) return -1;
    for (int i = 0; i < n_decl; i++)
        if (&decl[i] != l && check_one(&decl[i], v, err)) return -1;
    /* delay_samples(T_d, dt) (controllers/parameters.py), with the defaults of what the
     * block does not take */
    const wc_declared *Td = find(decl, n_decl, "T_d"), *dt = find(decl, n_decl, "dt");
    double T = Td ? v->reals[Td->first_vr] : cross_defaults[0];
    double h = dt ? v->reals[dt->first_vr] : cross_defaults[1];
    long long N;
    if (wc_delay_samples(T, h, &N, err)) return -1;
    /* plant/environment.py unit_length(wall_normal): math.hypot(*normal) of all its
     * components (2 for the planar arm, 3 for a spatial robot), the message with each */
    const wc_declared *n = find(decl, n_decl, "wall_normal");
    int dim = n ? n->size : model->wall_dim;
    double normal[3] = {0.0, 0.0, 0.0};
    if (dim < 1 || dim > 3) return wc_fail(err, "wall_normal has %d components", dim);
    for (int i = 0; i < dim; i++)
        normal[i] = n ? v->reals[n->first_vr + i] : cross_defaults[2 + i];
    if (wc_unit_length(dim, normal, err) < 0) return -1;
    return 0;
}

/* ---- difflib.SequenceMatcher(None, a, b).ratio() for short strings (no junk) ------------ */

/* matches in a[alo:ahi], b[blo:bhi]: the longest block (earliest in a, then in b), then the
 * same on each side, as get_matching_blocks does */
static int matches(const char *a, int alo, int ahi, const char *b, int blo, int bhi)
{
    int best_i = alo, best_j = blo, best = 0;
    for (int i = alo; i < ahi; i++)
        for (int j = blo; j < bhi; j++) {
            int k = 0;
            while (i + k < ahi && j + k < bhi && a[i + k] == b[j + k]) k++;
            if (k > best) {
                best = k;
                best_i = i;
                best_j = j;
            }
        }
    if (!best) return 0;
    return best + matches(a, alo, best_i, b, blo, best_j)
           + matches(a, best_i + best, ahi, b, best_j + best, bhi);
}

static double ratio(const char *a, const char *b)
{
    int la = (int)strlen(a), lb = (int)strlen(b);
    return la + lb ? 2.0 * matches(a, 0, la, b, 0, lb) / (la + lb) : 1.0;
}

static void lowered(const char *s, char *out, size_t size)
{
    size_t i = 0;
    for (; s[i] && i + 1 < size; i++) out[i] = (char)tolower((unsigned char)s[i]);
    out[i] = '\0';
}

void wc_closest_hint(const char *word, const char *const *choices, int n_choices, char *out,
                     size_t size)
{
    enum { N = 3, MAX = 64 };
    int pick[N], n = 0;
    double score[N];
    char w[256];
    snprintf(w, sizeof w, "%s", word);     /* long words: the first 255 characters */
    /* get_close_matches(n=3, cutoff=0.5): the best scores, ties by the larger string */
    for (int i = 0; i < n_choices && i < MAX; i++) {
        double r = ratio(choices[i], w);
        if (r < 0.5) continue;
        int at = n < N ? n++ : N;
        while (at > 0 && (score[at - 1] < r
                          || (score[at - 1] == r && strcmp(choices[pick[at - 1]], choices[i]) < 0))) {
            if (at < N) {
                score[at] = score[at - 1];
                pick[at] = pick[at - 1];
            }
            at--;
        }
        if (at < N) {
            score[at] = r;
            pick[at] = i;
        }
    }
    if (!n) {   /* closest(): else the choices that contain the word or are contained in it */
        char lw[256], lc[256];
        lowered(w, lw, sizeof lw);
        for (int i = 0; i < n_choices && n < N; i++) {
            lowered(choices[i], lc, sizeof lc);
            if (strstr(lc, lw) || strstr(lw, lc)) pick[n++] = i;
        }
    }
    out[0] = '\0';
    if (!n) return;
    size_t used = (size_t)snprintf(out, size, " (did you mean ");
    for (int i = 0; i < n && used < size; i++)
        used += (size_t)snprintf(out + used, size - used, "%s'%s'", i ? ", " : "",
                                 choices[pick[i]]);
    if (used < size) snprintf(out + used, size - used, "?)");
}
