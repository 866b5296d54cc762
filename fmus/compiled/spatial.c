/* C port of plant/spatial.py (SpatialRobot) over libmujoco's C API (see spatial.h).
 *
 * Build: -DWC_MUJOCO -I<mujoco>/include, link -L<dir> -l:libmujoco.so.<version>
 * -Wl,-rpath,<dir> (the library the Python package carries: the same code as the Python's, so
 * the same bits). Without WC_MUJOCO this file compiles to a loader that refuses.
 *
 * The calls of each method, as plant/spatial.py's docstring states them ("set qpos = q" copies
 * the n doubles into qpos[0..n); nothing else is written to mjData):
 *
 *   load                m = mj_loadModel(path); m->opt.gravity = (0, 0, -g0);
 *                       m->dof_armature = armature (if given); m0 = mj_copyModel(NULL, m),
 *                       m0->opt.gravity = 0; d, dg = mj_makeData(m), d0 = mj_makeData(m0);
 *                       mj_kinematics(m, dg); mj_comPos(m, dg); mj_comVel(m, dg) (dg.qvel = 0
 *                       for ever: dg.cvel = dg.cdof_dot = 0)
 *   forward_dynamics    d.qpos = q, d.qvel = qd, d.qfrc_applied = tau; mj_fwdPosition(m, d);
 *                       mj_fwdVelocity(m, d); mj_fwdAcceleration(m, d); -> d.qacc_smooth
 *   forward_kinematics  d.qpos = q; mj_kinematics(m, d); -> the tip's xpos, xmat
 *   kinematics          d.qpos = q; mj_kinematics(m, d); mj_comPos(m, d);
 *                       mj_jacSite(m, d, jacp, jacr, site) (a body tip: mj_jacBody)
 *   pose_and_twist      d.qpos = q, d.qvel = qd; mj_kinematics(m, d); mj_comPos(m, d);
 *                       mj_comVel(m, d); mj_objectVelocity(m, d, mjOBJ_SITE (a body tip:
 *                       mjOBJ_XBODY), id, res, 0); twist = res[3:6] + res[0:3]
 *   gravity             dg.qpos = q; mj_kinematics(m, dg); mj_comPos(m, dg); mj_rne(m, dg, 0, g)
 *   gravity_and_pose    gravity's calls; the pose of dg
 *   gravity_jacobian    per joint k (in the order given): gravity(q+), gravity(q-), q+-[k] =
 *                       q[k] +- h; (g+[j] - g-[j]) / (2 h)
 *
 * with the same results from fewer calls (see "the stages" below): a stage whose inputs in
 * that mjData (qpos, qvel: their bits) are unchanged since it ran is not run again (the plant's
 * outputs and its next step's first forward dynamics are at one state; C#1's Jacobian may be
 * at the configuration of its last gravity, in dg); a forward dynamics makes, of MuJoCo's three
 * stages, the calls that reach qacc_smooth (no tendon, no flex). MuJoCo's profiling timer
 * (mjcb_time; the Python bindings set it) is off during this file's calls.
 */
#include "spatial.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef WC_MUJOCO

struct wc_spatial {
    int unused;
};

wc_spatial *wc_spatial_load(const char *path, const char *tip, double g0,
                            const double *armature, int n_armature, int max_joints,
                            wc_error *err)
{
    (void)tip, (void)g0, (void)armature, (void)n_armature, (void)max_joints;
    wc_fail(err, "robot model file '%s': this binary was built without MuJoCo, which a spatial "
            "robot needs (build fmus/compiled/spatial.c with -DWC_MUJOCO and MuJoCo's headers "
            "and library)", path ? path : "");
    return NULL;
}

void wc_spatial_free(wc_spatial *s) { free(s); }
int wc_spatial_n(const wc_spatial *s) { (void)s; return 0; }
const char *wc_spatial_joint_name(const wc_spatial *s, int j) { (void)s, (void)j; return ""; }
const char *wc_spatial_joint_type(const wc_spatial *s, int j) { (void)s, (void)j; return ""; }
const char *wc_spatial_problem(const wc_spatial *s) { (void)s; return NULL; }
void wc_spatial_clear(wc_spatial *s) { (void)s; }
void wc_spatial_forward_kinematics(wc_spatial *s, const double *q, double pose[12])
{
    (void)s, (void)q, (void)pose;
}
void wc_spatial_kinematics(wc_spatial *s, const double *q, double pose[12], double *J)
{
    (void)s, (void)q, (void)pose, (void)J;
}
void wc_spatial_pose_and_twist(wc_spatial *s, const double *q, const double *qd,
                               double pose[12], double twist[6])
{
    (void)s, (void)q, (void)qd, (void)pose, (void)twist;
}
void wc_spatial_gravity(wc_spatial *s, const double *q, double *g) { (void)s, (void)q, (void)g; }
void wc_spatial_gravity_and_pose(wc_spatial *s, const double *q, double *g, double pose[12])
{
    (void)s, (void)q, (void)g, (void)pose;
}
void wc_spatial_gravity_jacobian(wc_spatial *s, const double *q, const int *joints, int nj,
                                 double *H)
{
    (void)s, (void)q, (void)joints, (void)nj, (void)H;
}
void wc_spatial_forward_dynamics(wc_spatial *s, const double *q, const double *qd,
                                 const double *tau, double *qdd)
{
    (void)s, (void)q, (void)qd, (void)tau, (void)qdd;
}

#else   /* WC_MUJOCO */

#include <ctype.h>
#include <math.h>
#include <setjmp.h>
#include <sys/stat.h>

#include <mujoco/mujoco.h>

#define MESSAGE 1024

/* what of an mjData's stages is valid for its qpos (and qvel): MuJoCo's results are a function
 * of their inputs alone, so a stage whose inputs are unchanged (the same bits) is not run again */
enum { POS_NONE, POS_KINEMATICS, POS_COM, POS_INERTIA };    /* + mj_comPos; + mj_makeM, factorM */
enum { VEL_NONE, VEL_COM, VEL_BIAS };                      /* mj_comVel; + mj_passive, mj_rne */

typedef struct {
    int pos, vel;
} stages;

struct wc_spatial {
    mjModel *m, *m0;
    mjData *d, *dg, *d0;
    stages sd, sg;      /* of d and dg */
    int n;
    int subset;         /* forward dynamics by its contributing calls (no tendon, no flex) */
    int site;           /* the tip is a site (else a body) */
    int id;             /* its id */
    /* MuJoCo's complaints during this robot's calls: the first since the last clear */
    int warned, broken;
    char problem[MESSAGE];
    jmp_buf jump;       /* where an error returns to (the call it interrupted) */
};

/* ---- MuJoCo's warnings and errors ------------------------------------------------------
 *
 * MuJoCo reports through two process-wide hooks, mju_user_warning and mju_user_error (its
 * defaults print, append to MUJOCO_LOG.TXT in the working directory, and for an error end the
 * process). This file sets them to the handlers below only for the duration of its own calls
 * (ENTER ... LEAVE), and puts back what was there before: a library of this file may be
 * unloaded while MuJoCo stays loaded (an FMU freed by its host, which shares one libmujoco with
 * the host's own MuJoCo by its soname), so no hook may point into it once its call is over. A
 * message raised during a call (the thread's `current` robot) is recorded by that robot, and an
 * error returns (longjmp) to the start of the call it interrupted; any other message (another
 * thread's) goes on to the hook that was there before, or, when there was none, to MuJoCo's own
 * default (the hook cleared for that one message). Threads calling MuJoCo at once through two
 * such libraries may still see a message routed to the other's hooks for that call. The
 * profiling timer mjcb_time is cleared the same way for the call (its readings, about 20 a
 * forward dynamics, fill mjData.timer only) and put back after, unless set again meanwhile. */

static _Thread_local wc_spatial *current;
static _Thread_local int forwarding;         /* a cycle of hooks would come back here */
static _Thread_local void (*previous_warning)(const char *);
static _Thread_local void (*previous_error)(const char *);
static _Thread_local mjfTime previous_timer;

static void record(wc_spatial *s, const char *what, const char *msg)
{
    if (!s->warned && !s->broken)
        snprintf(s->problem, sizeof s->problem, "MuJoCo%s: %s", what, msg);
    s->warned = 1;
}

static void on_warning(const char *msg)
{
    wc_spatial *s = current;
    if (s) {
        record(s, "", msg);
        return;
    }
    if (previous_warning && !forwarding) {
        forwarding = 1;
        previous_warning(msg);
        forwarding = 0;
    } else {
        void (*mine)(const char *) = mju_user_warning;
        mju_user_warning = NULL;        /* MuJoCo's default, as if we were not here */
        mju_warning("%s", msg);
        mju_user_warning = mine;
    }
}

static void on_error(const char *msg)
{
    wc_spatial *s = current;
    if (s) {
        record(s, " error", msg);
        s->broken = 1;
        longjmp(s->jump, 1);
    }
    if (previous_error && !forwarding) {
        forwarding = 1;
        previous_error(msg);
        forwarding = 0;
    } else {
        mju_user_error = NULL;          /* MuJoCo's default: it ends the process */
        mju_error("%s", msg);
    }
}

/* the hooks on for robot s's calls, and back as they were */
static void hook(wc_spatial *s)
{
    previous_warning = mju_user_warning == on_warning ? NULL : mju_user_warning;
    previous_error = mju_user_error == on_error ? NULL : mju_user_error;
    mju_user_warning = on_warning;
    mju_user_error = on_error;
    if (mjcb_time) {                    /* (a nested call finds it off: keeps what is kept) */
        previous_timer = mjcb_time;
        mjcb_time = NULL;
    }
    current = s;
}

static void unhook(void)
{
    current = NULL;
    if (!mjcb_time) mjcb_time = previous_timer;
    previous_timer = NULL;
    if (mju_user_warning == on_warning) mju_user_warning = previous_warning;
    if (mju_user_error == on_error) mju_user_error = previous_error;
}

/* every function below that calls MuJoCo: ENTER first (a broken robot returns at once; an
 * error during the calls comes back here, puts the hooks back and returns), LEAVE before
 * returning */
#define ENTER(s)                                                                           \
    do {                                                                                   \
        if ((s)->broken) return;                                                           \
        hook(s);                                                                           \
        if (setjmp((s)->jump)) {                                                           \
            unhook();                                                                      \
            return;                                                                        \
        }                                                                                  \
    } while (0)
#define LEAVE() unhook()

/* ---- names, as the Python prints them ------------------------------------------------- */

/* repr() of a string (the shell's rule: '...' unless it holds ' and no ") */
static void quoted(const char *s, char *out, size_t size)
{
    snprintf(out, size, strchr(s, '\'') && !strchr(s, '"') ? "\"%s\"" : "'%s'", s);
}

static const char *basename_of(const char *path)
{
    const char *slash = strrchr(path, '/');
#ifdef _WIN32
    const char *back = strrchr(path, '\\');
    if (back && (!slash || back > slash)) slash = back;
#endif
    return slash ? slash + 1 : path;
}

/* difflib.SequenceMatcher(None, a, b): the matching characters (the longest block, earliest
 * in a, then in b; then the same on each side) */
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

static int contains_lowered(const char *big, const char *small)
{
    char x[256], y[256];
    size_t i;
    for (i = 0; big[i] && i + 1 < sizeof x; i++) x[i] = (char)tolower((unsigned char)big[i]);
    x[i] = '\0';
    for (i = 0; small[i] && i + 1 < sizeof y; i++) y[i] = (char)tolower((unsigned char)small[i]);
    y[i] = '\0';
    return strstr(x, y) != NULL;
}

/* parameters.closest(word, choices): up to 3 picks (indices into choices), their count */
static int closest(const char *word, const char *const *choices, int n_choices, int pick[3])
{
    int n = 0;
    double score[3];
    for (int i = 0; i < n_choices; i++) {
        double r = ratio(choices[i], word);
        if (r < 0.5) continue;
        /* heapq.nlargest(3, (ratio, choice)): the best, ties by the larger string */
        int at = n < 3 ? n++ : 3;
        while (at > 0 && (score[at - 1] < r
                          || (score[at - 1] == r && strcmp(choices[pick[at - 1]], choices[i]) < 0))) {
            if (at < 3) {
                score[at] = score[at - 1];
                pick[at] = pick[at - 1];
            }
            at--;
        }
        if (at < 3) {
            score[at] = r;
            pick[at] = i;
        }
    }
    if (n) return n;
    for (int i = 0; i < n_choices && n < 3; i++)
        if (contains_lowered(choices[i], word) || contains_lowered(word, choices[i])) pick[n++] = i;
    return n;
}

static const char *type_name(int type)
{
    switch (type) {
    case mjJNT_FREE: return "free";
    case mjJNT_BALL: return "ball";
    case mjJNT_SLIDE: return "slide";
    case mjJNT_HINGE: return "hinge";
    default: return "unknown";
    }
}

static const char *name_of(const mjModel *m, int type, int id)
{
    const char *s = mj_id2name(m, type, id);
    return s ? s : "";
}

/* ---- loading ------------------------------------------------------------------------- */

/* SpatialRobot._check_joints */
static int check_joints(const mjModel *m, int max_joints, wc_error *err)
{
    char label[300], body[300];
    if (m->njnt == 0) return wc_fail(err, "the robot model has no joints");
    for (int j = 0; j < m->njnt; j++) {
        int kind = m->jnt_type[j];
        if (kind != mjJNT_HINGE && kind != mjJNT_SLIDE) {
            const char *name = name_of(m, mjOBJ_JOINT, j);
            const char *owner = name_of(m, mjOBJ_BODY, m->jnt_bodyid[j]);
            if (*name) quoted(name, label, sizeof label);
            else snprintf(label, sizeof label, "#%d (unnamed)", j);
            body[0] = '\0';
            if (*owner) {
                char q[280];
                quoted(owner, q, sizeof q);
                snprintf(body, sizeof body, " of body %s", q);
            }
            return wc_fail(err, "joint %s%s is a %s joint: SpatialRobot takes 1-DOF joints only "
                           "(hinge, slide)", label, body, type_name(kind));
        }
    }
    if (m->nq != m->njnt || m->nv != m->njnt)
        return wc_fail(err, "the robot model has nq = %d, nv = %d for %d joints: expected one "
                       "position and one velocity per joint", (int)m->nq, (int)m->nv,
                       (int)m->njnt);
    for (int j = 0; j < m->njnt; j++)
        if (m->jnt_qposadr[j] != j || m->jnt_dofadr[j] != j || m->dof_jntid[j] != j) {
            quoted(name_of(m, mjOBJ_JOINT, j), label, sizeof label);
            return wc_fail(err, "joint %s is not at position and velocity index %d", label, j);
        }
    if (m->njnt > max_joints)
        return wc_fail(err, "the robot model has %d joints; the native model takes 1 to %d",
                       (int)m->njnt, max_joints);
    return 0;
}

/* the tip: a site, else a body (not the world); the Python's refusal otherwise */
static int find_tip(wc_spatial *s, const char *path, const char *tip, wc_error *err)
{
    const mjModel *m = s->m;
    int sid = mj_name2id(m, mjOBJ_SITE, tip), bid = mj_name2id(m, mjOBJ_BODY, tip);
    if (sid >= 0 || bid > 0) {
        s->site = sid >= 0;
        s->id = sid >= 0 ? sid : bid;
        return 0;
    }
    /* the frames: the named bodies (model order, without the world), then the named sites */
    int count = 0;
    const char **frames = malloc(sizeof(char *) * (size_t)(m->nbody + m->nsite + 1));
    if (!frames) return wc_fail(err, "out of memory");
    for (int b = 1; b < m->nbody; b++)
        if (*name_of(m, mjOBJ_BODY, b)) frames[count++] = name_of(m, mjOBJ_BODY, b);
    for (int i = 0; i < m->nsite; i++)
        if (*name_of(m, mjOBJ_SITE, i)) frames[count++] = name_of(m, mjOBJ_SITE, i);
    int pick[3], near = closest(tip, frames, count, pick);
    char hint[1024] = "", list[4096] = "", q[300];
    size_t used = 0;
    for (int i = 0; i < near && used < sizeof hint; i++)
        used += (size_t)snprintf(hint + used, sizeof hint - used, "%s%s",
                                 i ? ", " : "; closest: ", frames[pick[i]]);
    used = 0;
    for (int i = 0; i < count && used < sizeof list; i++)
        used += (size_t)snprintf(list + used, sizeof list - used, "%s%s", i ? ", " : "",
                                 frames[i]);
    quoted(tip, q, sizeof q);
    wc_fail(err, "tip frame %s not found in %s%s (frames: %s)", q, basename_of(path), hint,
            list);
    free(frames);
    return -1;
}

/* the file's stem (Path.stem): its name without the last suffix */
static void stem_of(const char *path, char *out, size_t size)
{
    snprintf(out, size, "%s", basename_of(path));
    char *dot = strrchr(out, '.');
    if (dot && dot != out) *dot = '\0';
}

/* mj_loadModel; -1 when it fails (its complaint recorded) */
static int load_file(wc_spatial *s, const char *path)
{
    hook(s);
    if (setjmp(s->jump)) {              /* a MuJoCo error */
        unhook();
        return -1;
    }
    s->m = mj_loadModel(path, NULL);
    LEAVE();
    return s->m ? 0 : -1;
}

/* the gravity-free copy (Coriolis and centrifugal torques), three mjData, and dg's kinematics
 * with qvel = 0 (dg.cvel = dg.cdof_dot = 0 for ever); -1 when anything fails */
static int make_data(wc_spatial *s)
{
    hook(s);
    if (setjmp(s->jump)) {
        unhook();
        return -1;
    }
    s->m0 = mj_copyModel(NULL, s->m);
    if (s->m0) {
        s->m0->opt.gravity[0] = 0.0;
        s->m0->opt.gravity[1] = 0.0;
        s->m0->opt.gravity[2] = 0.0;
    }
    s->d = mj_makeData(s->m);
    s->dg = mj_makeData(s->m);
    s->d0 = s->m0 ? mj_makeData(s->m0) : NULL;
    if (s->d && s->dg && s->d0) {
        mj_kinematics(s->m, s->dg);
        mj_comPos(s->m, s->dg);
        mj_comVel(s->m, s->dg);
        s->sg.pos = POS_COM;            /* for dg's qpos (qpos0) */
    }
    LEAVE();
    return s->m0 && s->d && s->dg && s->d0 && !s->warned ? 0 : -1;
}

wc_spatial *wc_spatial_load(const char *path, const char *tip, double g0,
                            const double *armature, int n_armature, int max_joints,
                            wc_error *err)
{
    char q[2048];
    if (!tip || !*tip) {
        quoted(tip ? tip : "", q, sizeof q);
        wc_fail(err, "tip frame %s: expected the name of a site or body", q);
        return NULL;
    }
    struct stat st;
    quoted(path ? path : "", q, sizeof q);
    if (!path || stat(path, &st) != 0 || !S_ISREG(st.st_mode)) {
        wc_fail(err, "robot model file %s not found", q);
        return NULL;
    }
    wc_spatial *s = calloc(1, sizeof *s);
    if (!s) {
        wc_fail(err, "out of memory");
        return NULL;
    }
    if (load_file(s, path)) {
        const char *why = s->warned ? s->problem : "MuJoCo: not a MuJoCo model";
        wc_fail(err, "robot model file %s could not be read: %s (the compiled flavour loads "
                "MuJoCo's binary model, an MJB file: SpatialRobot.save_model writes it)", q,
                strchr(why, ':') + 2);
        wc_spatial_free(s);
        return NULL;
    }
    mjModel *m = s->m;
    if (check_joints(m, max_joints, err)) {
        wc_spatial_free(s);
        return NULL;
    }
    int n = s->n = (int)m->njnt;
    s->subset = m->ntendon == 0 && m->nflex == 0;
    m->opt.gravity[0] = 0.0;            /* SpatialRobot: (0, 0, -g0) whatever the file says */
    m->opt.gravity[1] = 0.0;
    m->opt.gravity[2] = -g0;
    if (n_armature > 0) {
        if (n_armature != n) {
            char name[512], nq[600];
            stem_of(path, name, sizeof name);
            quoted(name, nq, sizeof nq);
            wc_fail(err, "armature has %d values but the robot %s has %d joints", n_armature,
                    nq, n);
            wc_spatial_free(s);
            return NULL;
        }
        for (int j = 0; j < n; j++) m->dof_armature[j] = armature[j];
    }
    if (find_tip(s, path, tip, err)) {
        wc_spatial_free(s);
        return NULL;
    }
    if (make_data(s)) {
        wc_fail(err, "robot model file %s: %s", q, s->warned ? s->problem : "out of memory");
        wc_spatial_free(s);
        return NULL;
    }
    return s;
}

void wc_spatial_free(wc_spatial *s)
{
    if (!s) return;
    if (s->d0) mj_deleteData(s->d0);
    if (s->dg) mj_deleteData(s->dg);
    if (s->d) mj_deleteData(s->d);
    if (s->m0) mj_deleteModel(s->m0);
    if (s->m) mj_deleteModel(s->m);
    free(s);
}

int wc_spatial_n(const wc_spatial *s) { return s->n; }

const char *wc_spatial_joint_name(const wc_spatial *s, int j)
{
    return name_of(s->m, mjOBJ_JOINT, j);
}

const char *wc_spatial_joint_type(const wc_spatial *s, int j)
{
    return type_name(s->m->jnt_type[j]);
}

const char *wc_spatial_problem(const wc_spatial *s)
{
    return s->warned || s->broken ? s->problem : NULL;
}

void wc_spatial_clear(wc_spatial *s)
{
    if (!s->broken) s->warned = 0;
}

/* ---- the methods ----------------------------------------------------------------------- */

#define COPY(dst, src, n) memcpy((dst), (src), sizeof(double) * (size_t)(n))

/* the tip's pose in `data`: position, then the rotation matrix row by row */
static void pose_of(const wc_spatial *s, const mjData *data, double pose[12])
{
    if (s->site) {
        COPY(pose, data->site_xpos + 3 * s->id, 3);
        COPY(pose + 3, data->site_xmat + 9 * s->id, 9);
    } else {
        COPY(pose, data->xpos + 3 * s->id, 3);
        COPY(pose + 3, data->xmat + 9 * s->id, 9);
    }
}

/* ---- the stages, each run once for the state it is valid for ----------------------------
 *
 * "set qpos = q" copies q into qpos only when its bits differ, and then forgets every stage of
 * that mjData; "set qvel" forgets the velocity stages. Each method then runs the stages it
 * needs that are not valid yet, in MuJoCo's order. The results are those of running every call
 * each time (each stage's outputs are a function of qpos, qvel and the stages before, which
 * nothing else writes). forward_dynamics runs, of mj_fwdPosition, mj_fwdVelocity and
 * mj_fwdAcceleration, the calls that contribute to qacc_smooth with contacts, constraints,
 * actuators, tendons and flexes off (mj_kinematics, mj_comPos, mj_makeM, mj_factorM; mj_comVel,
 * mj_passive, mj_rne into qfrc_bias; mj_fwdAcceleration): the same bits (the tests compare them
 * with MuJoCo's own three stages at random states). */

static void set_qpos(const wc_spatial *s, mjData *data, stages *st, const double *q)
{
    size_t size = sizeof(double) * (size_t)s->n;
    if (st->pos != POS_NONE && memcmp(data->qpos, q, size) == 0) return;
    memcpy(data->qpos, q, size);
    st->pos = POS_NONE;
    st->vel = VEL_NONE;
}

static void set_qvel(const wc_spatial *s, mjData *data, stages *st, const double *qd)
{
    size_t size = sizeof(double) * (size_t)s->n;
    if (st->vel != VEL_NONE && memcmp(data->qvel, qd, size) == 0) return;
    memcpy(data->qvel, qd, size);
    st->vel = VEL_NONE;
}

static void position(const wc_spatial *s, mjData *data, stages *st, int level)
{
    const mjModel *m = s->m;
    if (st->pos < POS_KINEMATICS && level >= POS_KINEMATICS) mj_kinematics(m, data);
    if (st->pos < POS_COM && level >= POS_COM) {
        mj_comPos(m, data);
        st->vel = VEL_NONE;
    }
    if (st->pos < POS_INERTIA && level >= POS_INERTIA) {
        mj_makeM(m, data);
        mj_factorM(m, data);
    }
    if (level > st->pos) st->pos = level;
}

/* d's velocity stages (its position stages at POS_COM at least) */
static void velocity(wc_spatial *s, int level)
{
    const mjModel *m = s->m;
    mjData *d = s->d;
    stages *st = &s->sd;
    if (st->vel < VEL_COM && level >= VEL_COM) mj_comVel(m, d);
    if (st->vel < VEL_BIAS && level >= VEL_BIAS) {
        mj_passive(m, d);
        mj_rne(m, d, 0, d->qfrc_bias);
    }
    if (level > st->vel) st->vel = level;
}

/* d, or dg when it holds q with its position stages up to `level` (a position-only result is
 * the same from either: the same model, the same qpos) */
static mjData *for_position(wc_spatial *s, const double *q, int level)
{
    if (s->sg.pos >= level && memcmp(s->dg->qpos, q, sizeof(double) * (size_t)s->n) == 0)
        return s->dg;
    set_qpos(s, s->d, &s->sd, q);
    position(s, s->d, &s->sd, level);
    return s->d;
}

void wc_spatial_forward_kinematics(wc_spatial *s, const double *q, double pose[12])
{
    ENTER(s);
    pose_of(s, for_position(s, q, POS_KINEMATICS), pose);
    LEAVE();
}

void wc_spatial_kinematics(wc_spatial *s, const double *q, double pose[12], double *J)
{
    ENTER(s);
    const mjModel *m = s->m;
    mjData *data = for_position(s, q, POS_COM);
    if (s->site)
        mj_jacSite(m, data, J, J + 3 * s->n, s->id);
    else
        mj_jacBody(m, data, J, J + 3 * s->n, s->id);
    pose_of(s, data, pose);
    LEAVE();
}

void wc_spatial_pose_and_twist(wc_spatial *s, const double *q, const double *qd,
                               double pose[12], double twist[6])
{
    ENTER(s);
    const mjModel *m = s->m;
    mjData *d = s->d;
    mjtNum res[6];
    set_qpos(s, d, &s->sd, q);
    set_qvel(s, d, &s->sd, qd);
    position(s, d, &s->sd, POS_COM);
    velocity(s, VEL_COM);
    mj_objectVelocity(m, d, s->site ? mjOBJ_SITE : mjOBJ_XBODY, s->id, res, 0);
    pose_of(s, d, pose);
    COPY(twist, res + 3, 3);            /* MuJoCo gives the rotation first */
    COPY(twist + 3, res, 3);
    LEAVE();
}

/* dg's gravity at q (its qvel and so its cvel and cdof_dot zero for ever) */
static void gravity_at(wc_spatial *s, const double *q, double *g)
{
    set_qpos(s, s->dg, &s->sg, q);
    position(s, s->dg, &s->sg, POS_COM);
    mj_rne(s->m, s->dg, 0, g);
}

void wc_spatial_gravity(wc_spatial *s, const double *q, double *g)
{
    ENTER(s);
    gravity_at(s, q, g);
    LEAVE();
}

void wc_spatial_gravity_and_pose(wc_spatial *s, const double *q, double *g, double pose[12])
{
    ENTER(s);
    gravity_at(s, q, g);
    pose_of(s, s->dg, pose);
    LEAVE();
}

void wc_spatial_gravity_jacobian(wc_spatial *s, const double *q, const int *joints, int nj,
                                 double *H)
{
    int n = s->n;
    double h = WC_GRAVITY_JACOBIAN_STEP;
    double *qp = malloc(sizeof(double) * 4 * (size_t)n);
    if (!qp) {
        for (int i = 0; i < nj * nj; i++) H[i] = NAN;
        return;
    }
    double *qm = qp + n, *gp = qp + 2 * n, *gm = qp + 3 * n;
    for (int c = 0; c < nj; c++) {
        int k = joints[c];
        COPY(qp, q, n);
        COPY(qm, q, n);
        qp[k] = qp[k] + h;
        qm[k] = qm[k] - h;
        wc_spatial_gravity(s, qp, gp);
        wc_spatial_gravity(s, qm, gm);
        for (int r = 0; r < nj; r++) H[r * nj + c] = (gp[joints[r]] - gm[joints[r]]) / (2.0 * h);
    }
    free(qp);
}

void wc_spatial_forward_dynamics(wc_spatial *s, const double *q, const double *qd,
                                 const double *tau, double *qdd)
{
    ENTER(s);
    mjData *d = s->d;
    set_qpos(s, d, &s->sd, q);
    set_qvel(s, d, &s->sd, qd);
    COPY(d->qfrc_applied, tau, s->n);
    if (s->subset) {
        position(s, d, &s->sd, POS_INERTIA);
        velocity(s, VEL_BIAS);
    } else {                            /* MuJoCo's own stages */
        mj_fwdPosition(s->m, d);
        mj_fwdVelocity(s->m, d);
        s->sd.pos = POS_INERTIA;
        s->sd.vel = VEL_BIAS;
    }
    mj_fwdAcceleration(s->m, d);
    COPY(qdd, d->qacc_smooth, s->n);
    LEAVE();
}

#endif  /* WC_MUJOCO */
