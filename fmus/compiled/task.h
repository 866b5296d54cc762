/* C port of controllers/task.py: the stepped target and the task error (SPEC sections 6, 11).
 * inverse_kinematics is not ported (no block uses it). A pose has p = 3 entries (the planar
 * arm's x, y, phi) or 12 (a spatial robot's position and rotation matrix, row by row); the
 * error and the step have m = 3 or 6. */
#ifndef WC_TASK_H
#define WC_TASK_H

/* target_pose: r_d = f(q0) + r_step (planar); a spatial pose moved by r_step[0..2] and turned
 * by the rotation vector r_step[3..5] in the world frame, R_d = Exp(r_step[3:]) R(q0) */
void wc_target_pose(int p, const double *pose0, const double *r_step, double *r_d);
/* task_error: r_d - pose (planar); (p_d - p; vex((R_d R^T - R R_d^T)/2)) (spatial) */
void wc_task_error(int p, const double *r_d, const double *pose, double *e);

#endif
