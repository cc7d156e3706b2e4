/* flexarm C runtime: the arm-independent declarations of the controller library (status codes,
   modes, trajectory kinds, inverse-kinematics kinds and geometry). The algorithms themselves are
   in flexarm_control.c, compiled once per arm by that arm's NAME_control.c (see there). */
#ifndef FLEXARM_CONTROL_H
#define FLEXARM_CONTROL_H

#include "flexarm_real.h"

/* Status codes of the controller functions (0 = OK; the runtime's own codes are below 16). On
   any error the torque is zero and the controller state is left as it was. */
#define FLEXARM_CONTROL_OK 0
#define FLEXARM_CONTROL_ERR_NONFINITE_INPUT 17
#define FLEXARM_CONTROL_ERR_BAD_PARAMETERS 18
#define FLEXARM_CONTROL_ERR_IK_UNREACHABLE 19
#define FLEXARM_CONTROL_ERR_IK_NOT_CONVERGED 20
#define FLEXARM_CONTROL_ERR_SINGULAR_JACOBIAN 21
#define FLEXARM_CONTROL_ERR_NONFINITE_RESULT 22
#define FLEXARM_CONTROL_ERR_PLANT 23

/* Controller modes (Christoforou & Damaren 2000, sections 4-6). */
/* feedforward eq. 27 + mu-tip PD eq. 20, simplifications of eq. 50 */
#define FLEXARM_MODE_FIXED 0
/* eq. 27 + eq. 20 with J_theta(theta, q_e) and the q_ed estimator, eqs. 12-14 */
#define FLEXARM_MODE_FIXED_FULL 1
/* eqs. 44-49, eq. 50 simplifications */
#define FLEXARM_MODE_ADAPTIVE 2
/* elastic-state feedback: rigid inverse dynamics + LQR on a steady-state Kalman estimate */
#define FLEXARM_MODE_LQG 3

/* The entries of MODE_LQG's gain schedule at most. */
#define FLEXARM_LQG_MAX_ENTRIES 5

/* Trajectory kinds. */
/* rho_d: quintic in task space between two poses (eq. 52) */
#define FLEXARM_TRAJ_TASK_QUINTIC 0
/* rho_d = F_r(theta_bar), theta_bar a joint quintic (eqs. 53-54) */
#define FLEXARM_TRAJ_JOINT_QUINTIC 1

/* Kinds of rigid inverse kinematics theta = F_r^-1(rho). */
#define FLEXARM_IK_ANGLE 1 /* one joint: theta_1 = phi */
#define FLEXARM_IK_PLANAR2 2 /* two joints: the 2R triangle, closed form */
#define FLEXARM_IK_PLANAR3 3 /* three joints: the wrist point, then the 2R triangle */
#define FLEXARM_IK_NEWTON 4 /* damped least squares from the warm start */

/* The rigid chain's geometry for the planar closed forms (the model's IK data): joint 1 at
   (bx, by) in the base frame; d1 from joint 1 to joint 2 and d2 from joint 2 to joint 3 (or to
   the end effector for two joints), each in its link's frame; d3 from joint 3 to the end
   effector; l1sq = |d1|^2, l2sq = |d2|^2, two_l1l2 = 2 |d1| |d2|, a1 and a2 the angles of d1
   and d2 in their frames; the triangle's cosine may exceed +-1 by rounding up to reach_hi and
   down to reach_lo. */
typedef struct {
    flexarm_real bx, by, d1x, d1y, d2x, d2y, d3x, d3y;
    flexarm_real l1sq, l2sq, two_l1l2, a1, a2, reach_hi, reach_lo;
} flexarm_ik_planar;

#endif
