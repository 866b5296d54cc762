/* C port of plant/robot.py's interface: the robot model every part of the loop uses (the plant,
 * C#1, C#2, law (3)), either the planar arm (arm.h, task (x, y, phi)) or a spatial robot
 * (spatial.h, MuJoCo; task the tip's pose in SE(3)).
 *
 * One tagged model; each function dispatches to the implementation's method of the same name
 * (the planar arm's are the Python's PlanarArm methods, the spatial robot's SpatialRobot's).
 * Sizes: n joints; a task vector (J's rows, a twist, a wrench, a task error) of m = 3 (planar)
 * or 6 (spatial); a pose of p = 3 (x, y, phi) or 12 (position, rotation matrix row by row).
 * J is m rows of n doubles, row-major (row k at J + k n).
 */
#ifndef WC_ROBOT_H
#define WC_ROBOT_H

#include "arm.h"
#include "environment.h"
#include "spatial.h"

/* the largest task vector and pose */
#define WC_MAX_TASK 6
#define WC_MAX_POSE 12

enum { WC_ROBOT_PLANAR, WC_ROBOT_SPATIAL };

typedef struct {
    int kind;           /* WC_ROBOT_PLANAR or WC_ROBOT_SPATIAL */
    int n, m, p;        /* joints, task size, pose size */
    wc_arm arm;         /* the planar arm */
    wc_spatial *spatial;    /* the spatial robot (owned: wc_robot_model_free) */
} wc_robot_model;

/* PlanarArm(l, m, g0) with n links */
int wc_robot_model_planar(wc_robot_model *r, int n, const double *l, const double *m,
                          double g0, wc_error *err);
/* SpatialRobot from the MJB file `path` (see wc_spatial_load); n_armature 0: the file's */
int wc_robot_model_spatial(wc_robot_model *r, const char *path, const char *tip, double g0,
                           const double *armature, int n_armature, wc_error *err);
void wc_robot_model_free(wc_robot_model *r);

/* joint_names[j]: "joint j+1" (planar) or the model's name */
const char *wc_robot_joint_name(const wc_robot_model *r, int j, char *buf, int size);

/* the first MuJoCo complaint since the last clear (spatial robots; NULL: none) */
const char *wc_robot_problem(const wc_robot_model *r);
void wc_robot_clear(const wc_robot_model *r);
/* -1 with "<kind>: <the complaint>" when there is one, else 0 */
int wc_robot_check(const wc_robot_model *r, const char *kind, wc_error *err);

void wc_robot_forward_kinematics(const wc_robot_model *r, const double *q, double *pose);
void wc_robot_kinematics(const wc_robot_model *r, const double *q, double *pose, double *J);
/* plant/tip_wrench.py pose_and_twist: (f(q), J(q) qd) (a spatial robot answers itself) */
void wc_robot_pose_and_twist(const wc_robot_model *r, const double *q, const double *qd,
                             double *pose, double *twist);
void wc_robot_gravity(const wc_robot_model *r, const double *q, double *g);
void wc_robot_gravity_and_pose(const wc_robot_model *r, const double *q, double *g,
                               double *pose);
/* d g_j / d q_k for j, k in joints (nj of them): H[r nj + c] */
void wc_robot_gravity_jacobian(const wc_robot_model *r, const double *q, const int *joints,
                               int nj, double *H);
void wc_robot_forward_dynamics(const wc_robot_model *r, const double *q, const double *qd,
                               const double *tau, double *qdd);
/* rk4_step: wc_rk4 over forward_dynamics with tau held; in place allowed */
void wc_robot_rk4_step(const wc_robot_model *r, const double *q, const double *qd,
                       const double *tau, double dt, double *qn, double *vn);

/* plant/tip_wrench.py rk4_step_with_wrench: one RK4 step (rk4_step's stages) with tau and the
 * wrench `held` (m values) held, the environment `env` (NULL: none) evaluated at every stage
 * at the stage's pose and twist J(q) qd; J^T F taken at each stage's configuration; in place
 * allowed */
void wc_rk4_step_with_wrench(const wc_robot_model *r, const double *q, const double *qd,
                             const double *tau, const double *held, const wc_environment *env,
                             double dt, double *qn, double *vn);

#endif
