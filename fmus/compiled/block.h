/* C port of the rules of fmus/block.py every block shares: Block.check_inputs, samples_per_step
 * and SampledBlock's step rule (h = n dt), plus reading a block's parameters from wc_params
 * (the shell has checked their ranges; a missing one is an error naming it). */
#ifndef WC_BLOCK_RULES_H
#define WC_BLOCK_RULES_H

#include "arm.h"
#include "robot.h"
#include "start.h"
#include "wc_block.h"
#include "wc_layout.h"

/* longest signal name ("qv_dot[12]", "e_fig.phi") */
#define WC_NAME_MAX 24

typedef char wc_name[WC_NAME_MAX];

/* Block.initialize's default: nothing (the inputs now hold their initial values) */
int wc_initialize_nothing(wc_block *b, wc_error *err);
/* the destroy of a block allocated in one piece */
void wc_destroy_free(wc_block *b);

/* joint_names(prefix, joints): "prefix[j+1]" for 0-based joints */
void wc_joint_names(const char *prefix, const int *joints, int n, wc_name *out);

/* Block.check_inputs: -1 naming the first non-finite input ("c1: input v_v[1] = nan is not
 * finite") */
int wc_check_inputs(const char *kind, int n, const double *u, const wc_name *names,
                    wc_error *err);

/* samples_per_step(h, dt, who): the whole number of samples of dt in h (>= 1), or -1 with a
 * message naming who, dt, h and h/dt (also for a NaN or infinite h: no whole number) */
int wc_samples_per_step(double h, double dt, const char *who, long long *n, wc_error *err);

/* SampledBlock: a discrete controller; a step of h = n dt runs n samples with the inputs held */
typedef struct {
    double dt;
    double h;           /* the step size last checked (SampledBlock._h), NaN before */
    long long n;        /* its number of samples (SampledBlock._n) */
} wc_sampled;

void wc_sampled_init(wc_sampled *s, double dt);
/* SampledBlock.step's checks: inputs, then h (checked once per new h); *n samples to run */
int wc_sampled_check(wc_sampled *s, const char *kind, double h, int n_in, const double *u,
                     const wc_name *names, long long *n, wc_error *err);

/* parameters by FMU variable name: 0, or -1 with "<kind>: parameter <name> is missing" (or
 * "has k values, expected n") */
int wc_need_real(const wc_params *p, const char *kind, const char *name, double *out,
                 wc_error *err);
int wc_need_int(const wc_params *p, const char *kind, const char *name, int *out,
                wc_error *err);
int wc_need_vector(const wc_params *p, const char *kind, const char *name, int n, double *out,
                   wc_error *err);
const char *wc_need_string(const wc_params *p, const char *kind, const char *name,
                           wc_error *err);

/* a "joints" parameter (b, K, B, M_v: Parameter kind "joints"): one real `name` for every one
 * of the n joints, or one per joint, name[1..n]; out gets n values (parameters.per_joint) */
int wc_need_joints(const wc_params *p, const char *kind, const char *name, int n, double *out,
                   wc_error *err);

/* The robot's parameters every block with a robot takes (fmus/block.py ROBOT and
 * block_parameters), and its model (plant/robot.py robot_model):
 *   - the planar arm (no string parameter `robot`, or ""): n_links, l[1..n], m[1..n], g0;
 *   - a spatial robot: `robot` (the path of its MJB file, SpatialRobot.save_model's; a
 *     relative path is taken in `resources` when given), `tip` (default "tip"), g0, the plant's
 *     armature[1..n] (none: the file's), the controllers' D_q[1..n] (none: no local damping);
 *     n is the model's;
 * then q0[1..n] and dt. For a controller, l and m are its model of the robot. */
typedef struct {
    int n, spatial;
    double l[WC_MAX_LINKS], m[WC_MAX_LINKS], g0, q0[WC_MAX_LINKS], dt;
    int has_D_q;                  /* D_q given (a spatial robot's controllers) */
    double D_q[WC_MAX_LINKS];
} wc_robot;

enum { WC_ROBOT_FOR_PLANT, WC_ROBOT_FOR_CONTROLLER, WC_ROBOT_FOR_C2_SIDE };

/* reads the robot and builds its model (free it with wc_robot_model_free, also when a later
 * step of the create fails); `use` says which of armature and D_q the block takes */
int wc_read_robot(const wc_params *p, const char *kind, const char *resources, int use,
                  wc_robot *r, wc_robot_model *model, wc_error *err);

/* whether the parameters choose a spatial robot (plant/robot.py is_spatial: `robot` given and
 * not empty) */
int wc_is_spatial(const wc_params *p);

/* D_q of the joints `joints` (n of them) into out; 0 when there is none (no D_q, or all of
 * these zero: fmus/blocks.py _local_damping's None) */
int wc_local_damping(const wc_robot *r, const int *joints, int n, double *out);

/* c2_joints[1..] and joint_indices: C#1's and C#2's 0-based joints of an n-joint robot */
int wc_read_joints(const wc_params *p, const char *kind, int n, int *c1, int *n1, int *c2,
                   int *n2, wc_error *err);

/* What a block on C#2's side of the channel (C#2, the wave port) reads at create, as
 * fmus/blocks.py _c2_side: the robot (its model), the joints, T_d, b, K, B (one per C#2
 * joint), the consistent start of q0 (a PD of stiffness K), the shape, and C#2's local joint
 * damping (has_Dq: not None) */
typedef struct {
    wc_robot robot;
    wc_robot_model model;
    int c1[WC_MAX_LINKS], c2[WC_MAX_LINKS], n1, n2;
    wc_shape shape;
    wc_start start;
    double T_d, b[WC_MAX_LINKS], K[WC_MAX_LINKS], B[WC_MAX_LINKS];
    int has_Dq;
    double Dq[WC_MAX_LINKS];
} wc_c2_side;

/* 0, or -1 with the message (the model then freed) */
int wc_read_c2_side(const wc_params *p, const char *kind, const char *resources,
                    wc_c2_side *c, wc_error *err);

#endif
