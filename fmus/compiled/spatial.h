/* C port of plant/spatial.py (SpatialRobot): a robot of 1-DOF joints from a MuJoCo MJB file
 * (the compiled, edited model SpatialRobot.save_model writes), task = the pose of the frame
 * `tip` in SE(3).
 *
 * Each function makes exactly the mj_* calls plant/spatial.py's docstring states for the
 * method of the same name, on the same mjData (d, dg, d0), with the Python's arithmetic around
 * them in the Python's order, so that the results equal the Python's bit for bit (the same
 * libmujoco; -ffp-contract=off). Vectors are n doubles; a pose is 12 (the tip position, then
 * its rotation matrix row by row); J is 6 rows of n, row-major ([jacp; jacr]); a twist is
 * (v; omega).
 *
 * Built with WC_MUJOCO defined (and MuJoCo's headers and library: see spatial.c); without it
 * every load refuses, naming what is missing, and nothing of MuJoCo is referenced (the planar
 * FMUs are built so).
 *
 * MuJoCo's warnings and errors during this file's calls are recorded by the robot whose call
 * raised them (MuJoCo's own handler would print them and write MUJOCO_LOG.TXT into the working
 * directory; its error handler would end the process): wc_spatial_problem returns the first
 * one since wc_spatial_clear, and a block's step then fails with it. After an error the robot
 * is broken for good (its calls return at once).
 */
#ifndef WC_SPATIAL_H
#define WC_SPATIAL_H

#include "wc_block.h"

typedef struct wc_spatial wc_spatial;

/* the step of gravity_jacobian's central differences (GRAVITY_JACOBIAN_STEP) */
#define WC_GRAVITY_JACOBIAN_STEP 1e-5

/* SpatialRobot(mjb, tip, g0, armature): load the MJB file `path`, then gravity (0, 0, -g0)
 * and, when n_armature > 0, dof_armature = armature (refused unless n_armature is the robot's
 * joint count); m0 the copy with no gravity, three mjData and dg's kinematics, as the
 * Python's construction. The refusals are the Python's words (the file named by its own
 * name). max_joints: the most joints the caller can hold. NULL with the message. */
wc_spatial *wc_spatial_load(const char *path, const char *tip, double g0,
                            const double *armature, int n_armature, int max_joints,
                            wc_error *err);
void wc_spatial_free(wc_spatial *s);

int wc_spatial_n(const wc_spatial *s);
const char *wc_spatial_joint_name(const wc_spatial *s, int j);
/* "hinge" or "slide" */
const char *wc_spatial_joint_type(const wc_spatial *s, int j);

/* the first MuJoCo warning or error since the last clear (NULL: none); clear forgets a
 * warning, never an error */
const char *wc_spatial_problem(const wc_spatial *s);
void wc_spatial_clear(wc_spatial *s);

void wc_spatial_forward_kinematics(wc_spatial *s, const double *q, double pose[12]);
void wc_spatial_kinematics(wc_spatial *s, const double *q, double pose[12], double *J);
void wc_spatial_pose_and_twist(wc_spatial *s, const double *q, const double *qd,
                               double pose[12], double twist[6]);
void wc_spatial_gravity(wc_spatial *s, const double *q, double *g);
void wc_spatial_gravity_and_pose(wc_spatial *s, const double *q, double *g, double pose[12]);
/* d g_j / d q_k for j, k in joints (0-based, nj of them): H[r * nj + c] = d g_joints[r] /
 * d q_joints[c] */
void wc_spatial_gravity_jacobian(wc_spatial *s, const double *q, const int *joints, int nj,
                                 double *H);
void wc_spatial_forward_dynamics(wc_spatial *s, const double *q, const double *qd,
                                 const double *tau, double *qdd);

#endif
