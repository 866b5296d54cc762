/* C port of the shared rules of fmus/block.py (see block.h). */
#include "block.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "parameters.h"

int wc_initialize_nothing(wc_block *b, wc_error *err)
{
    (void)b;
    (void)err;
    return 0;
}

void wc_destroy_free(wc_block *b) { free(b); }

void wc_joint_names(const char *prefix, const int *joints, int n, wc_name *out)
{
    for (int i = 0; i < n; i++) snprintf(out[i], WC_NAME_MAX, "%s[%d]", prefix, joints[i] + 1);
}

int wc_check_inputs(const char *kind, int n, const double *u, const wc_name *names,
                    wc_error *err)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(u[i]))      /* the value by its name: nan, inf or -inf */
            return wc_fail(err, "%s: input %s = %s is not finite", kind, names[i],
                           isnan(u[i]) ? "nan" : u[i] > 0 ? "inf" : "-inf");
    return 0;
}

int wc_samples_per_step(double h, double dt, const char *who, long long *n, wc_error *err)
{
    double k, ratio;
    if (!wc_whole_multiple(h, dt, &k, &ratio) || k < 1)
        return wc_fail(err, "%s is sampled every dt = %g s: a communication step of %g s is "
                       "not a whole number of samples (%.6g)", who, dt, h, ratio);
    *n = (long long)k;
    return 0;
}

void wc_sampled_init(wc_sampled *s, double dt)
{
    s->dt = dt;
    s->h = NAN;
    s->n = 1;
}

int wc_sampled_check(wc_sampled *s, const char *kind, double h, int n_in, const double *u,
                     const wc_name *names, long long *n, wc_error *err)
{
    if (wc_check_inputs(kind, n_in, u, names, err)) return -1;
    if (h != s->h) {            /* the step rarely changes: check it once */
        if (wc_samples_per_step(h, s->dt, kind, &s->n, err)) return -1;
        s->h = h;
    }
    *n = s->n;
    return 0;
}

int wc_need_real(const wc_params *p, const char *kind, const char *name, double *out,
                 wc_error *err)
{
    if (wc_param_real(p, name, out) == 0) return 0;
    return wc_fail(err, "%s: parameter %s (a real) is missing", kind, name);
}

int wc_need_int(const wc_params *p, const char *kind, const char *name, int *out,
                wc_error *err)
{
    if (wc_param_int(p, name, out) == 0) return 0;
    return wc_fail(err, "%s: parameter %s (an integer) is missing", kind, name);
}

int wc_need_vector(const wc_params *p, const char *kind, const char *name, int n, double *out,
                   wc_error *err)
{
    int got = wc_param_vector(p, name, out, n);
    if (got == n) return 0;
    return wc_fail(err, "%s: parameter %s has %d values (%s[1]...), expected %d", kind, name,
                   got, name, n);
}

const char *wc_need_string(const wc_params *p, const char *kind, const char *name,
                           wc_error *err)
{
    const char *s = wc_param_string(p, name);
    if (!s) wc_fail(err, "%s: parameter %s (a string) is missing", kind, name);
    return s;
}

int wc_need_joints(const wc_params *p, const char *kind, const char *name, int n, double *out,
                   wc_error *err)
{
    double x, v[WC_MAX_LINKS + 1];
    if (wc_param_real(p, name, &x) == 0) {
        for (int i = 0; i < n; i++) out[i] = x;
        return 0;
    }
    int got = wc_param_vector(p, name, v, WC_MAX_LINKS + 1);
    if (got == n) {
        memcpy(out, v, sizeof(double) * (size_t)n);
        return 0;
    }
    if (got == 0)
        return wc_fail(err, "%s: parameter %s (a real, or %s[1]... one per C#2 joint) is missing",
                       kind, name, name);
    return wc_fail(err, "%s: parameter %s has %d values (%s[1]...), expected %d (one per C#2 "
                   "joint)", kind, name, got, name, n);
}

int wc_is_spatial(const wc_params *p)
{
    const char *robot = wc_param_string(p, "robot");
    return robot && robot[0];
}

/* an absolute path (POSIX, or Windows: a drive or a backslash) */
static int absolute(const char *path)
{
    return path[0] == '/' || path[0] == '\\'
           || (isalpha((unsigned char)path[0]) && path[1] == ':');
}

int wc_read_robot(const wc_params *p, const char *kind, const char *resources, int use,
                  wc_robot *r, wc_robot_model *model, wc_error *err)
{
    memset(model, 0, sizeof *model);
    r->spatial = wc_is_spatial(p);
    if (!r->spatial) {
        if (wc_need_int(p, kind, "n_links", &r->n, err)) return -1;
        if (r->n < 1 || r->n > WC_MAX_LINKS)
            return wc_fail(err, "%s: the arm has %d links; the native model takes 1 to %d", kind,
                           r->n, WC_MAX_LINKS);
        if (wc_need_vector(p, kind, "l", r->n, r->l, err)
            || wc_need_vector(p, kind, "m", r->n, r->m, err)
            || wc_need_real(p, kind, "g0", &r->g0, err)
            || wc_need_vector(p, kind, "q0", r->n, r->q0, err)
            || wc_need_real(p, kind, "dt", &r->dt, err)
            || wc_robot_model_planar(model, r->n, r->l, r->m, r->g0, err))
            return -1;
        return 0;
    }
    const char *robot = wc_param_string(p, "robot"), *tip = wc_param_string(p, "tip");
    double armature[WC_MAX_LINKS + 1];
    int n_armature = 0;
    if (wc_need_real(p, kind, "g0", &r->g0, err)) return -1;
    if (use == WC_ROBOT_FOR_PLANT)   /* the plant's (none: the file's) */
        n_armature = wc_param_vector(p, "armature", armature, WC_MAX_LINKS + 1);
    char path[4096];
    if (resources && *resources && !absolute(robot)) {
        size_t k = strlen(resources);
        snprintf(path, sizeof path, "%s%s%s", resources,
                 k && (resources[k - 1] == '/' || resources[k - 1] == '\\') ? "" : "/", robot);
    } else {
        snprintf(path, sizeof path, "%s", robot);
    }
    if (wc_robot_model_spatial(model, path, tip ? tip : "tip", r->g0, armature, n_armature,
                               err))
        return -1;
    r->n = model->n;
    if (wc_need_vector(p, kind, "q0", r->n, r->q0, err)
        || wc_need_real(p, kind, "dt", &r->dt, err))
        goto fail;
    r->has_D_q = 0;
    if (use != WC_ROBOT_FOR_PLANT) {    /* the controllers' local joint damping */
        double D_q[WC_MAX_LINKS + 1];
        int got = wc_param_vector(p, "D_q", D_q, WC_MAX_LINKS + 1);
        if (got && got != r->n) {
            wc_fail(err, "%s: parameter D_q has %d values (D_q[1]...), expected %d", kind, got,
                    r->n);
            goto fail;
        }
        r->has_D_q = got > 0;
        memcpy(r->D_q, D_q, sizeof(double) * (size_t)got);
    }
    return 0;
fail:
    wc_robot_model_free(model);
    return -1;
}

int wc_local_damping(const wc_robot *r, const int *joints, int n, double *out)
{
    int any = 0;
    if (!r->has_D_q) return 0;
    for (int i = 0; i < n; i++) {
        out[i] = r->D_q[joints[i]];
        if (out[i] != 0.0) any = 1;
    }
    return any;
}

int wc_read_joints(const wc_params *p, const char *kind, int n, int *c1, int *n1, int *c2,
                   int *n2, wc_error *err)
{
    int joints[WC_MAX_LINKS + 1];
    int count = wc_param_ints(p, "c2_joints", joints, WC_MAX_LINKS + 1);
    if (count < 1) return wc_fail(err, "%s: parameter c2_joints[1] (an integer) is missing", kind);
    return wc_joint_indices(joints, count, n, c1, n1, c2, n2, err);
}

int wc_read_c2_side(const wc_params *p, const char *kind, const char *resources,
                    wc_c2_side *c, wc_error *err)
{
    wc_robot *r = &c->robot;
    if (wc_read_robot(p, kind, resources, WC_ROBOT_FOR_C2_SIDE, r, &c->model, err)) return -1;
    if (wc_read_joints(p, kind, r->n, c->c1, &c->n1, c->c2, &c->n2, err)
        || wc_need_real(p, kind, "T_d", &c->T_d, err)
        || wc_need_joints(p, kind, "b", c->n2, c->b, err)
        || wc_need_joints(p, kind, "K", c->n2, c->K, err)
        || wc_need_joints(p, kind, "B", c->n2, c->B, err)) {
        wc_robot_model_free(&c->model);
        return -1;
    }
    wc_robot_clear(&c->model);
    wc_consistent_start(&c->model, r->q0, c->c1, c->n1, c->c2, c->n2, c->b, c->K, c->T_d,
                        r->dt, &c->start);
    if (wc_robot_check(&c->model, kind, err)) {
        wc_robot_model_free(&c->model);
        return -1;
    }
    c->has_Dq = wc_local_damping(r, c->c2, c->n2, c->Dq);
    c->shape = (wc_shape){.n = r->n, .n1 = c->n1, .n2 = c->n2, .m = c->model.m,
                          .p = c->model.p};
    return 0;
}
