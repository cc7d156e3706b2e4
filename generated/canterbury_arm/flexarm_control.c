/* flexarm C runtime: the controllers of Christoforou & Damaren (2000) for one arm.

   The feedforward through fictitious joints (eqs. 23-27), the mu-tip PD feedback (eq. 20, with
   the simplifications of eq. 50 or in full form with the q_ed estimator of eqs. 12-14), the
   adaptive law (eqs. 44-49), the rigid inverse kinematics, the trajectories (eqs. 52-54), ideal
   sensing and the strain-gauge reconstruction (section 7.1, eq. 51).

   How it is bound to an arm: this file is compiled inside the arm's NAME_control.c, which
   defines, before including it,
     FLEXARM_ARM(name)        NAME_##name, the arm's identifiers: its model kernels
                              (NAME_model.h), its structures (NAME_control.h) and its tables,
     FLEXARM_ARM_MACRO(name)  NAME_##name in capitals: its sizes NQ, NJ, NE, NP, NB (NAME_model.h),
                              NT, NV, NPOSE, NE1, NJ3, GAUGES (NAME_control.h), SPATIAL (0: a
                              planar arm, rho = (x, y, phi); 1: a spatial arm, rho the 4 x 4 tip
                              transform and its rate the twist (v; omega)), OK (the model's
                              success code), IK (one of FLEXARM_IK_*), RUNTIME_ELASTIC (1 where
                              a runtime parameter changes K or D) and GRAVITY (1: the spec has
                              gravity),
   and the tables
     static const int NAME_task_rows[NT]                      the controlled rows of the NV task
                                                              coordinates (x, y, phi) or
                                                              (x, y, z, rx, ry, rz)
     static const flexarm_real NAME_default_Kp[NT * NT], NAME_default_Kd, NAME_default_Lambda
     static const flexarm_real NAME_default_Kn[NJ]             with NAME_DEFAULT_MU and
                                                              NAME_DEFAULT_DT, the defaults
     static const flexarm_real NAME_K_ee[NE * NE], NAME_D_ee  K_ee and D_ee (if NE > 0 and
                                                              RUNTIME_ELASTIC is 0: no runtime
                                                              parameter changes K or D)
     static const flexarm_ik_planar NAME_ik_planar             (if IK is PLANAR2 or PLANAR3)
     static const flexarm_real NAME_gauge_fit[NB][2][GAUGES]  (if NB > 0)
     static const flexarm_real NAME_gauge_twist_fit[NB][GAUGES], static const int
     NAME_gauge_families[NB][3]                               (if NB > 0 and the arm is spatial)
   Why a prefix instead of a table of function pointers: every size is a compile-time constant,
   so every array is fixed-size (no allocation, no variable-length arrays), every kernel call is
   direct (the call graph that -fstack-usage sums and static analysers follow is known), and the
   loops over the task's rows compile as they did when this code was written out per arm.
   CasADi's generated code names its runtime the same way.

   Where the arrays are: NAME_control_step's, and those of every function it calls, in the
   caller's NAME_control_work (its members, declared by NAME_control.h from generator/emit/api.py's
   WORK_STRUCTS, are named after the variables here), so that its stack frames hold scalars and
   registers only; the other functions', not on the control period's path, on the stack.

   A spatial arm's task coordinates are the position and the rotation vector: a pose error is
   (p - p_d, log(R R_d^T)) (flexarm_so3.h), its rate error the twists' difference (the first-order
   form of the rotation error's rate), and the planar rows' formulas hold row for row, eq. 50's
   blend taken along the geodesic for the orientation. Compiled on its own, without a binding,
   this file is empty. */
#include "flexarm_control.h"

#ifdef FLEXARM_ARM

#include "flexarm_linalg.h"
#include "flexarm_so3.h"
#include "flexarm_trajectory.h"

#define FX(name) FLEXARM_ARM(name)
#define FX_NQ FLEXARM_ARM_MACRO(NQ)
#define FX_NJ FLEXARM_ARM_MACRO(NJ)
#define FX_NE FLEXARM_ARM_MACRO(NE)
#define FX_NP FLEXARM_ARM_MACRO(NP)
#define FX_NB FLEXARM_ARM_MACRO(NB)
#define FX_NT FLEXARM_ARM_MACRO(NT)
#define FX_NE1 FLEXARM_ARM_MACRO(NE1)
#define FX_NJ3 FLEXARM_ARM_MACRO(NJ3)
#define FX_SHAPER FLEXARM_ARM_MACRO(SHAPER)
#define FX_LQG FLEXARM_ARM_MACRO(LQG)
#define FX_NX (2 * FX_NQ) /* the state x = (q, qd) of MODE_LQG */
#define FX_GAUGES FLEXARM_ARM_MACRO(GAUGES)
#define FX_IK FLEXARM_ARM_MACRO(IK)
#define FX_MODEL_OK FLEXARM_ARM_MACRO(OK)
#define FX_RUNTIME_ELASTIC FLEXARM_ARM_MACRO(RUNTIME_ELASTIC)
#define FX_GRAVITY FLEXARM_ARM_MACRO(GRAVITY)
#define FX_NV FLEXARM_ARM_MACRO(NV)
#define FX_NPOSE FLEXARM_ARM_MACRO(NPOSE)
#define FX_SPATIAL FLEXARM_ARM_MACRO(SPATIAL)
#define FX_TASK_ALL FLEXARM_ARM_MACRO(TASK_ALL)
#if FX_SPATIAL
#define FX_TIP_POSE FX(tip_transform)
#define FX_RIGID_TIP_POSE FX(rigid_tip_transform)
#else
#define FX_TIP_POSE FX(tip_pose)
#define FX_RIGID_TIP_POSE FX(rigid_tip_pose)
#endif

/* Defaults of NAME_control_default_params that depend on the precision. */
#ifdef FLEXARM_SINGLE
#define FX_DEFAULT_IK_TOLERANCE ((flexarm_real)1e-5)
#define FX_DEFAULT_RCOND ((flexarm_real)1e-4)
#else
#define FX_DEFAULT_IK_TOLERANCE ((flexarm_real)1e-10)
#define FX_DEFAULT_RCOND ((flexarm_real)1e-6)
#endif

static void FX(task_vector)(const flexarm_real full[FX_NV], flexarm_real out[FX_NT])
{
    int i;
    for (i = 0; i < FX_NT; ++i) {
        out[i] = full[FX(task_rows)[i]];
    }
}

#if FX_TASK_ALL
/* Every task coordinate is controlled, in order: a full NV-row matrix is its own task rows, so it
   is computed straight into the array of its task rows (which task_rows_of then leaves as it is). */
#define FX_ROWS(full, task) (task)
#else
#define FX_ROWS(full, task) (full)
#endif

/* The task rows of an NV x cols row-major matrix (nothing to do when out is full itself). */
static void FX(task_rows_of)(const flexarm_real *full, int cols, flexarm_real *out)
{
    int i, j;
    if (out == full) {
        return;
    }
    for (i = 0; i < FX_NT; ++i) {
        for (j = 0; j < cols; ++j) {
            out[i * cols + j] = full[FX(task_rows)[i] * cols + j];
        }
    }
}

static void FX(task_matrix)(const flexarm_real full[FX_NV * FX_NJ], flexarm_real out[FX_NT * FX_NJ])
{
    FX(task_rows_of)(full, FX_NJ, out);
}

/* The error of pose a against pose b in all NV task coordinates: a - b on a planar arm,
   (p_a - p_b, log(R_a R_b^T)) on a spatial one. */
void FX(pose_error)(const flexarm_real a[FX_NPOSE], const flexarm_real b[FX_NPOSE],
                    flexarm_real e[FX_NV])
{
#if FX_SPATIAL
    flexarm_transform_error(a, b, e);
#else
    int i;
    for (i = 0; i < FX_NV; ++i) {
        e[i] = a[i] - b[i];
    }
#endif
}
#if FX_SPATIAL

/* The eq. 50 error of a spatial arm, rho_mu - rho_d with rho_mu between the rigid tip (mu = 0)
   and the measured one (mu = 1): its position mu p + (1 - mu) p_r, its orientation as far along
   the geodesic from R_r to R, exp(mu log(R R_r^T)) R_r, as the planar angle mu phi + (1 - mu)
   phi_r. */
static void FX(blended_error)(flexarm_real mu, const flexarm_real measured[16],
                              const flexarm_real rigid[16], const flexarm_real desired[16],
                              flexarm_real e[6], FX(control_work) *ws)
{
    int i;
    flexarm_transform_split(measured, ws->blend_Rm, ws->blend_pm);
    flexarm_transform_split(rigid, ws->blend_Rr, ws->blend_pr);
    flexarm_so3_mul_transposed(ws->blend_Rm, ws->blend_Rr, ws->blend_D);
    flexarm_so3_log(ws->blend_D, ws->blend_w);
    for (i = 0; i < 3; ++i) {
        ws->blend_w[i] *= mu;
        ws->blend_pm[i] = mu * ws->blend_pm[i] + (1 - mu) * ws->blend_pr[i];
    }
    flexarm_so3_exp(ws->blend_w, ws->blend_D);
    flexarm_so3_mul(ws->blend_D, ws->blend_Rr, ws->blend_Rmu);
    flexarm_transform_join(ws->blend_Rmu, ws->blend_pm, ws->blend_pose);
    flexarm_transform_error(ws->blend_pose, desired, e);
}
#endif

/* An NT x NJ Jacobian f->J (the caller's) factored once (FX(jfactor), NAME_control.h) for
   x = J^+ b and z = (J^+)^T y: J^-1 when square, the right pseudo-inverse J^T (J J^T)^-1 of a
   redundant arm. */
static int FX(jfactor_init)(FX(jfactor) *f, flexarm_real rcond_min)
{
    int i;
#if FX_NT < FX_NJ
    int j, k;
    for (i = 0; i < FX_NT; ++i) {
        for (j = 0; j < FX_NT; ++j) {
            flexarm_real sum = 0;
            for (k = 0; k < FX_NJ; ++k) {
                sum += f->J[i * FX_NJ + k] * f->J[j * FX_NJ + k];
            }
            f->LU[i * FX_NT + j] = sum;
        }
    }
    /* J J^T squares the condition number */
    rcond_min = rcond_min * rcond_min;
#else
    for (i = 0; i < FX_NT * FX_NJ; ++i) {
        f->LU[i] = f->J[i];
    }
#endif
    if (flexarm_lu(FX_NT, f->LU, f->perm, rcond_min) != FLEXARM_OK) {
        return FLEXARM_CONTROL_ERR_SINGULAR_JACOBIAN;
    }
    return FLEXARM_CONTROL_OK;
}

/* x = J^+ b */
static void FX(jsolve)(const FX(jfactor) *f, const flexarm_real b[FX_NT], flexarm_real x[FX_NJ])
{
    flexarm_real work[FX_NT];
#if FX_NT < FX_NJ
    flexarm_real y[FX_NT];
    flexarm_lu_solve(FX_NT, f->LU, f->perm, b, y, work);
    flexarm_matvec_transposed(FX_NT, FX_NJ, f->J, y, x);
#else
    flexarm_lu_solve(FX_NT, f->LU, f->perm, b, x, work);
#endif
}

/* z = (J^+)^T y, i.e. J^-T y when square */
static void FX(jsolve_transposed)(const FX(jfactor) *f, const flexarm_real y[FX_NJ],
                                  flexarm_real z[FX_NT])
{
    flexarm_real work[FX_NT];
#if FX_NT < FX_NJ
    flexarm_real Jy[FX_NT];
    flexarm_matvec(FX_NT, FX_NJ, f->J, y, Jy);
    flexarm_lu_solve(FX_NT, f->LU, f->perm, Jy, z, work);
#else
    flexarm_lu_solve_transposed(FX_NT, f->LU, f->perm, y, z, work);
#endif
}

const char *FX(status_string)(int status)
{
    switch (status) {
    case FLEXARM_CONTROL_OK:
        return "success";
    case FLEXARM_ARM_MACRO(ERR_NONFINITE_INPUT):
        return "p, q, qd or tau is NaN or infinite";
    case FLEXARM_ARM_MACRO(ERR_NOT_POSITIVE_DEFINITE):
        return "the mass matrix is not positive definite (a pivot of its LDL^T <= 0)";
    case FLEXARM_ARM_MACRO(ERR_NONFINITE_RESULT):
        return "qdd came out NaN or infinite";
    case FLEXARM_ERR_NONFINITE:
        return "a runtime argument is NaN or infinite";
    case FLEXARM_ERR_SINGULAR:
        return "a matrix of the runtime is singular";
    case FLEXARM_ERR_BAD_ARGUMENT:
        return "a runtime argument is out of range (a filter cutoff, a step count)";
    case FLEXARM_CONTROL_ERR_NONFINITE_INPUT:
        return "a measurement, desired point or argument is NaN or infinite";
    case FLEXARM_CONTROL_ERR_BAD_PARAMETERS:
        return "a parameter is out of range (mode, gains, dt, IK settings, trajectory), or the "
               "full "
               "form was asked of a rigid arm";
    case FLEXARM_CONTROL_ERR_IK_UNREACHABLE:
        return "the measured tip is out of the rigid arm's reach: the closed-form inverse "
               "kinematics has no solution";
    case FLEXARM_CONTROL_ERR_IK_NOT_CONVERGED:
        return "the damped least-squares inverse kinematics did not reach ik_tolerance in "
               "ik_max_iterations";
    case FLEXARM_CONTROL_ERR_SINGULAR_JACOBIAN:
        return "J_theta at theta_t (or at the measured q) is singular: its reciprocal condition "
               "estimate is below rcond_min";
    case FLEXARM_CONTROL_ERR_NONFINITE_RESULT:
        return "a torque, estimate or desired point came out NaN or infinite";
    case FLEXARM_CONTROL_ERR_PLANT:
        return "the plant's forward dynamics failed (inside the closed loop)";
    default:
        return "unknown status code";
    }
}

void FX(control_default_params)(FX(control_params) *p)
{
    int i;
    p->mode = FLEXARM_MODE_FIXED;
    for (i = 0; i < FX_NT * FX_NT; ++i) {
        p->Kp[i] = FX(default_Kp)[i];
        p->Kd[i] = FX(default_Kd)[i];
        p->Lambda[i] = FX(default_Lambda)[i];
    }
    p->mu = FLEXARM_ARM_MACRO(DEFAULT_MU);
    for (i = 0; i < FX_NJ; ++i) {
        p->Kn[i] = FX(default_Kn)[i];
    }
    p->model = FX(params_default);
    FX(rigid_parameters)(&p->model, p->alpha0);
    for (i = 0; i < FX_NP; ++i) {
        p->Gamma[i] = 0;
        p->adapt[i] = 0;
    }
    p->dt = FLEXARM_ARM_MACRO(DEFAULT_DT);
    p->ik_tolerance = FX_DEFAULT_IK_TOLERANCE;
    p->ik_max_iterations = 50;
    p->ik_damping = (flexarm_real)1e-6;
    p->rcond_min = FX_DEFAULT_RCOND;
    p->lqg_entries = 0; /* MODE_LQG needs a schedule, which flexarm designs for a scenario */
}

int FX(control_init)(const FX(control_params) *p, FX(control_state) *s,
                     const flexarm_real theta0[FX_NJ])
{
    int i;
    if (p->mode != FLEXARM_MODE_FIXED && p->mode != FLEXARM_MODE_FIXED_FULL
        && p->mode != FLEXARM_MODE_ADAPTIVE && p->mode != FLEXARM_MODE_LQG) {
        return FLEXARM_CONTROL_ERR_BAD_PARAMETERS;
    }
    if (p->mode == FLEXARM_MODE_LQG
        && (p->lqg_entries < 1 || p->lqg_entries > FX_LQG
            || !flexarm_all_finite(p->lqg_theta, p->lqg_entries * FX_NJ)
            || !flexarm_all_finite(p->lqg_K, p->lqg_entries * FX_NJ * FX_NX)
            || !flexarm_all_finite(p->lqg_L, p->lqg_entries * FX_NX * FX_NX)
            || !flexarm_all_finite(p->lqg_A, p->lqg_entries * FX_NX * FX_NX))) {
        return FLEXARM_CONTROL_ERR_BAD_PARAMETERS;
    }
    if (!flexarm_all_finite(p->Kp, FX_NT * FX_NT) || !flexarm_all_finite(p->Kd, FX_NT * FX_NT)
        || !flexarm_all_finite(p->Lambda, FX_NT * FX_NT) || !flexarm_all_finite(p->alpha0, FX_NP)
        || !flexarm_all_finite(p->Gamma, FX_NP) || !flexarm_all_finite(p->Kn, FX_NJ)
        || !isfinite(p->mu) || !(p->dt > 0) || !isfinite(p->dt) || !(p->ik_tolerance > 0)
        || p->ik_max_iterations < 1 || !(p->ik_damping >= 0) || !(p->rcond_min >= 0)) {
        return FLEXARM_CONTROL_ERR_BAD_PARAMETERS;
    }
    for (i = 0; i < FX_NP; ++i) {
        if (p->Gamma[i] < 0 || (p->adapt[i] != 0 && p->adapt[i] != 1)) {
            return FLEXARM_CONTROL_ERR_BAD_PARAMETERS;
        }
    }
    for (i = 0; i < FX_NJ; ++i) {
        if (p->Kn[i] < 0) {
            return FLEXARM_CONTROL_ERR_BAD_PARAMETERS;
        }
    }
    if (!flexarm_all_finite(theta0, FX_NJ)) {
        return FLEXARM_CONTROL_ERR_NONFINITE_INPUT;
    }
    for (i = 0; i < FX_NP; ++i) {
        s->alpha_hat[i] = p->alpha0[i];
    }
    for (i = 0; i < FX_NJ; ++i) {
        s->theta_warm[i] = theta0[i];
        s->tau_ff[i] = 0;
        s->tau_fb[i] = 0;
    }
    for (i = 0; i < FX_NE1; ++i) {
        s->q_ed[i] = 0;
        s->q_ed_dot[i] = 0;
    }
    for (i = 0; i < FX_NT; ++i) {
        s->s_mu[i] = 0;
        s->error_mu[i] = 0;
    }
    for (i = 0; i < FX_NX; ++i) {
        s->lqg_dx[i] = 0;
    }
    s->steps = 0;
    return FLEXARM_CONTROL_OK;
}

/* NAME_inverse_kinematics; the damped least squares' arrays in *ik (the closed forms, which have
   a few scalars, take a null pointer). */
static int FX(ik_solve)(const FX(control_params) *p, const flexarm_real rho[FX_NPOSE],
                        const flexarm_real theta_warm[FX_NJ], flexarm_real theta[FX_NJ],
                        FX(ik_work) *ik)
{
#if FX_IK == FLEXARM_IK_ANGLE
    /* one joint tracking the end-effector angle: phi = theta_1 */
    (void)p;
    (void)ik;
    if (!flexarm_all_finite(rho, 3) || !flexarm_all_finite(theta_warm, 1)) {
        return FLEXARM_CONTROL_ERR_NONFINITE_INPUT;
    }
    theta[0] = rho[2];
    return FLEXARM_CONTROL_OK;
#elif FX_IK == FLEXARM_IK_NEWTON
    flexarm_real *const full = ik->full, *const err = ik->err, *const r = ik->r;
    flexarm_real *const J3 = ik->J3, *const J = ik->J, *const A = ik->A, *const y = ik->y;
    flexarm_real *const work = ik->work, *const step = ik->step;
    int *const perm = ik->perm;
    int it, i, j, k;
    if (!flexarm_all_finite(rho, FX_NPOSE) || !flexarm_all_finite(theta_warm, FX_NJ)) {
        return FLEXARM_CONTROL_ERR_NONFINITE_INPUT;
    }
    for (i = 0; i < FX_NJ; ++i) {
        theta[i] = theta_warm[i];
    }
    /* damped least squares: theta -= J^T (J J^T + lambda^2 I)^-1 (F_r(theta) - rho), the pose
       error's task rows (a spatial orientation's: log(R_r R^T), whose rate is omega) */
    for (it = 0; it <= p->ik_max_iterations; ++it) {
        flexarm_real residual = 0;
        FX_RIGID_TIP_POSE(&p->model, theta, full);
        FX(pose_error)(full, rho, err);
        for (i = 0; i < FX_NT; ++i) {
            r[i] = err[FX(task_rows)[i]];
            if (FLEXARM_FABS(r[i]) > residual) {
                residual = FLEXARM_FABS(r[i]);
            }
        }
        if (!isfinite(residual)) {
            return FLEXARM_CONTROL_ERR_IK_NOT_CONVERGED;
        }
        if (residual <= p->ik_tolerance) {
            return FLEXARM_CONTROL_OK;
        }
        if (it == p->ik_max_iterations) {
            break;
        }
        FX(rigid_jacobian)(&p->model, theta, J3);
        FX(task_matrix)(J3, J);
        for (i = 0; i < FX_NT; ++i) {
            for (j = 0; j < FX_NT; ++j) {
                flexarm_real sum = (i == j) ? p->ik_damping * p->ik_damping : 0;
                for (k = 0; k < FX_NJ; ++k) {
                    sum += J[i * FX_NJ + k] * J[j * FX_NJ + k];
                }
                A[i * FX_NT + j] = sum;
            }
        }
        if (flexarm_lu(FX_NT, A, perm, 0) != FLEXARM_OK) {
            return FLEXARM_CONTROL_ERR_SINGULAR_JACOBIAN; /* undamped, at a singular pose */
        }
        flexarm_lu_solve(FX_NT, A, perm, r, y, work);
        flexarm_matvec_transposed(FX_NT, FX_NJ, J, y, step);
        for (i = 0; i < FX_NJ; ++i) {
            theta[i] -= step[i];
        }
    }
    return FLEXARM_CONTROL_ERR_IK_NOT_CONVERGED;
#else
    /* closed form: the wrist point, then the planar 2R triangle; the branch nearest the warm start */
    const flexarm_ik_planar *g = &FX(ik_planar);
    flexarm_real tx, ty, c2, beta, best = 0, cand[FX_NJ];
    int branch, i, have = 0;
    (void)p;
    (void)ik;
    if (!flexarm_all_finite(rho, 3) || !flexarm_all_finite(theta_warm, FX_NJ)) {
        return FLEXARM_CONTROL_ERR_NONFINITE_INPUT;
    }
    for (i = 0; i < FX_NJ; ++i) {
        cand[i] = theta_warm[i];
    }
#if FX_IK == FLEXARM_IK_PLANAR3
    {
        flexarm_real cphi = FLEXARM_COS(rho[2]), sphi = FLEXARM_SIN(rho[2]);
        tx = rho[0] - (cphi * g->d3x - sphi * g->d3y) - g->bx;
        ty = rho[1] - (sphi * g->d3x + cphi * g->d3y) - g->by;
    }
#else
    tx = rho[0] - g->bx;
    ty = rho[1] - g->by;
#endif
    c2 = (tx * tx + ty * ty - g->l1sq - g->l2sq) / g->two_l1l2;
    if (c2 > g->reach_hi || c2 < g->reach_lo) {
        return FLEXARM_CONTROL_ERR_IK_UNREACHABLE;
    }
    c2 = (c2 > 1) ? 1 : (c2 < -1) ? -1 : c2;
    beta = FLEXARM_ACOS(c2);
    for (branch = 0; branch < 2; ++branch) {
        flexarm_real t1, t2, ex, ey, dist = 0, sol[FX_NJ];
        t2 = (branch == 0 ? beta : -beta) - g->a2 + g->a1;
        ex = g->d1x + FLEXARM_COS(t2) * g->d2x - FLEXARM_SIN(t2) * g->d2y;
        ey = g->d1y + FLEXARM_SIN(t2) * g->d2x + FLEXARM_COS(t2) * g->d2y;
        t1 = FLEXARM_ATAN2(ty, tx) - FLEXARM_ATAN2(ey, ex);
        sol[0] = theta_warm[0] + flexarm_wrap_angle(t1 - theta_warm[0]);
        sol[1] = theta_warm[1] + flexarm_wrap_angle(t2 - theta_warm[1]);
#if FX_IK == FLEXARM_IK_PLANAR3
        sol[2] = rho[2] - sol[0] - sol[1];
#endif
        for (i = 0; i < FX_NJ; ++i) {
            dist += (sol[i] - theta_warm[i]) * (sol[i] - theta_warm[i]);
        }
        if (!have || dist < best) {
            best = dist;
            have = 1;
            for (i = 0; i < FX_NJ; ++i) {
                cand[i] = sol[i];
            }
        }
    }
    for (i = 0; i < FX_NJ; ++i) {
        theta[i] = cand[i];
    }
    return FLEXARM_CONTROL_OK;
#endif
}

int FX(inverse_kinematics)(const FX(control_params) *p, const flexarm_real rho[FX_NPOSE],
                           const flexarm_real theta_warm[FX_NJ], flexarm_real theta[FX_NJ])
{
#if FX_IK == FLEXARM_IK_NEWTON
    FX(ik_work) ik; /* on this caller's stack; NAME_control_step uses its workspace's */
    return FX(ik_solve)(p, rho, theta_warm, theta, &ik);
#else
    return FX(ik_solve)(p, rho, theta_warm, theta, (FX(ik_work) *)0);
#endif
}

#if FX_NE > 0 || FX_NT < FX_NJ
/* M = M(q) and the LU factors of its joint block M_tt, in Mtt and perm. */
static int FX(joint_inertia_lu)(const FX(params) *model, const flexarm_real q[FX_NQ],
                                flexarm_real M[FX_NQ * FX_NQ], flexarm_real Mtt[FX_NJ * FX_NJ],
                                int perm[FX_NJ])
{
    int i, j;
    FX(mass_matrix)(model, q, M);
    for (i = 0; i < FX_NJ; ++i) {
        for (j = 0; j < FX_NJ; ++j) {
            Mtt[i * FX_NJ + j] = M[i * FX_NQ + j];
        }
    }
    return flexarm_lu(FX_NJ, Mtt, perm, 0) == FLEXARM_OK ? FLEXARM_CONTROL_OK
                                                         : FLEXARM_CONTROL_ERR_NONFINITE_RESULT;
}
#endif

#if FX_NE > 0

/* Eq. 12 without C_e: Mhat_ee q_edd + D_ee q_ed_dot + K_ee q_ed = -J_e^T J_theta^-T tau_d, by one
   backward-Euler step (stable at any sample time, unlike an explicit step against the stiff
   elastic modes), with Mhat_ee = M_ee - M_te^T M_tt^-1 M_te at the measured q (eq. 9). */
/* K_ee and D_ee (NE x NE): the arm's tables, or where a runtime parameter changes them computed
   from p->model into ws->K_ee and ws->D_ee (through ws->M, which must be free). */
static void FX(elastic_blocks)(const FX(control_params) *p, FX(control_work) *ws,
                               const flexarm_real **K_ee, const flexarm_real **D_ee)
{
#if FX_RUNTIME_ELASTIC
    int i, j;
    FX(stiffness)(&p->model, ws->M);
    for (i = 0; i < FX_NE; ++i) {
        for (j = 0; j < FX_NE; ++j) {
            ws->K_ee[i * FX_NE + j] = ws->M[(FX_NJ + i) * FX_NQ + FX_NJ + j];
        }
    }
    FX(damping)(&p->model, ws->M);
    for (i = 0; i < FX_NE; ++i) {
        for (j = 0; j < FX_NE; ++j) {
            ws->D_ee[i * FX_NE + j] = ws->M[(FX_NJ + i) * FX_NQ + FX_NJ + j];
        }
    }
    *K_ee = ws->K_ee;
    *D_ee = ws->D_ee;
#else
    (void)p;
    (void)ws;
    *K_ee = FX(K_ee);
    *D_ee = FX(D_ee);
#endif
}
/* K_ee q = ws->rhs for q (NE): the elastic coordinates that balance the generalised forces whose
   negative is in rhs (the static deflection, MODE_LQG's quasi-static one). */
static int FX(stiffness_solve)(const FX(control_params) *p, FX(control_work) *ws,
                               flexarm_real q[FX_NE])
{
    const flexarm_real *K_ee, *D_ee;
    int i;
    FX(elastic_blocks)(p, ws, &K_ee, &D_ee);
    for (i = 0; i < FX_NE * FX_NE; ++i) {
        ws->A_e[i] = K_ee[i]; /* factored in place */
    }
    if (flexarm_lu(FX_NE, ws->A_e, ws->perm_e, 0) != FLEXARM_OK) {
        return FLEXARM_CONTROL_ERR_NONFINITE_RESULT;
    }
    flexarm_lu_solve(FX_NE, ws->A_e, ws->perm_e, ws->rhs, q, ws->lu_work);
    return FLEXARM_CONTROL_OK;
}
#if FX_GRAVITY

/* The arm at joint angles theta deflected by its own weight: q = (theta, q_es) with
   K_ee q_es = -g_e(theta, 0). Its tip is the eq. 50 blend's rigid end, so that a gravity-loaded
   arm at rest has its mu-tip output at its real tip for every mu (the rigid tip F_r(theta) would
   leave (1 - mu) times the static sag as a steady error). */
static int FX(static_deflection)(const FX(control_params) *p, const flexarm_real theta[FX_NJ],
                                 flexarm_real q[FX_NQ], FX(control_work) *ws)
{
    int i;
    for (i = 0; i < FX_NQ; ++i) {
        q[i] = (i < FX_NJ) ? theta[i] : 0;
    }
    FX(gravity)(&p->model, q, ws->g);
    for (i = 0; i < FX_NE; ++i) {
        ws->rhs[i] = -ws->g[FX_NJ + i];
    }
    return FX(stiffness_solve)(p, ws, q + FX_NJ);
}

/* The fixed modes' gravity at rest made the arm's own: tau += g_theta(q_static) - (the rigid
   robot's gravity at the fictitious joints as the feedforward maps it, J^T J_t^+T g_r(theta_t),
   plus a redundant arm's null-space part). The rigid robot at theta_t holds the payload where the
   real tip is, but its links are straight where the real ones sag, and the difference of their
   weights would stay as a steady error K_p^-1 J^-T (g - g_r); the adaptive law keeps the paper's
   feedforward, whose gravity it estimates. */
static void FX(rest_gravity)(const FX(control_params) *p, const flexarm_real q_static[FX_NQ],
                             const flexarm_real theta_t[FX_NJ], const FX(jfactor) *ft,
                             const flexarm_real J[FX_NT * FX_NJ], const flexarm_real alpha[FX_NP],
                             flexarm_real tau[FX_NJ], FX(control_work) *ws)
{
    int i;
    FX(gravity)(&p->model, q_static, ws->g);
    flexarm_zero(ws->zero, FX_NJ);
    FX(rigid_regressor_product)(&p->model, theta_t, ws->zero, ws->zero, ws->zero, alpha, ws->g_r);
    FX(jsolve_transposed)(ft, ws->g_r, ws->z_g);
    flexarm_matvec_transposed(FX_NT, FX_NJ, J, ws->z_g, ws->mapped);
#if FX_NT < FX_NJ
    {
        flexarm_matvec_transposed(FX_NT, FX_NJ, ft->J, ws->z_g, ws->task_part);
        for (i = 0; i < FX_NJ; ++i) {
            ws->mapped[i] += ws->g_r[i] - ws->task_part[i];
        }
    }
#endif
    for (i = 0; i < FX_NJ; ++i) {
        tau[i] += ws->g[i] - ws->mapped[i];
    }
}
#endif

static int FX(estimator_step)(const FX(control_params) *p, const FX(control_state) *s,
                              const FX(measurement) *m, const FX(jfactor) *fj,
                              const flexarm_real Je[FX_NT * FX_NE], const flexarm_real tau_d[FX_NJ],
                              flexarm_real q_next[FX_NE], flexarm_real qd_next[FX_NE],
                              FX(control_work) *ws)
{
    const flexarm_real *K_ee, *D_ee;
    flexarm_real dt = p->dt;
    int i, j, k;
    FX(elastic_blocks)(p, ws, &K_ee, &D_ee); /* before M holds the mass matrix */
    for (i = 0; i < FX_NJ; ++i) {
        ws->q[i] = m->theta[i];
    }
    for (i = 0; i < FX_NE; ++i) {
        ws->q[FX_NJ + i] = m->q_e[i];
    }
    if (FX(joint_inertia_lu)(&p->model, ws->q, ws->M, ws->Mtt, ws->perm_t) != FLEXARM_CONTROL_OK) {
        return FLEXARM_CONTROL_ERR_NONFINITE_RESULT;
    }
    for (j = 0; j < FX_NE; ++j) {
        for (i = 0; i < FX_NJ; ++i) {
            ws->col[i] = ws->M[i * FX_NQ + FX_NJ + j];
        }
        flexarm_lu_solve(FX_NJ, ws->Mtt, ws->perm_t, ws->col, ws->col, ws->lu_work);
        for (i = 0; i < FX_NJ; ++i) {
            ws->X[i * FX_NE + j] = ws->col[i];
        }
    }
    FX(jsolve_transposed)(fj, tau_d, ws->z_e);
    flexarm_matvec_transposed(FX_NT, FX_NE, Je, ws->z_e, ws->f);
    for (i = 0; i < FX_NE; ++i) {
        flexarm_real r = 0;
        for (j = 0; j < FX_NE; ++j) {
            flexarm_real mhat = ws->M[(FX_NJ + i) * FX_NQ + FX_NJ + j];
            for (k = 0; k < FX_NJ; ++k) {
                mhat -= ws->M[k * FX_NQ + FX_NJ + i] * ws->X[k * FX_NE + j];
            }
            ws->A_e[i * FX_NE + j] =
                mhat + dt * D_ee[i * FX_NE + j] + dt * dt * K_ee[i * FX_NE + j];
            r += mhat * s->q_ed_dot[j] - dt * K_ee[i * FX_NE + j] * s->q_ed[j];
        }
        ws->rhs[i] = r - dt * ws->f[i];
    }
    if (flexarm_lu(FX_NE, ws->A_e, ws->perm_e, 0) != FLEXARM_OK) {
        return FLEXARM_CONTROL_ERR_NONFINITE_RESULT;
    }
    flexarm_lu_solve(FX_NE, ws->A_e, ws->perm_e, ws->rhs, qd_next, ws->lu_work);
    for (i = 0; i < FX_NE; ++i) {
        q_next[i] = s->q_ed[i] + dt * qd_next[i];
    }
    return (flexarm_all_finite(q_next, FX_NE) && flexarm_all_finite(qd_next, FX_NE))
               ? FLEXARM_CONTROL_OK
               : FLEXARM_CONTROL_ERR_NONFINITE_RESULT;
}
#endif

#if FX_NT < FX_NJ
/* A redundant arm's self-motion, which no task error sees, damped in the dynamically consistent
   null space of the task (Khatib 1987): tau_n = -N^T Kn N thetadot with N = I - Jbar J,
   Jbar = M^-1 J^T (J M^-1 J^T)^-1, M = M_tt(theta, 0), so that tau_n accelerates no task row and
   its symmetric part N^T Kn N is positive semidefinite: it only takes energy out. */
static int FX(self_motion_damping)(const FX(control_params) *p, const FX(measurement) *m,
                                   const flexarm_real J[FX_NT * FX_NJ], flexarm_real tau_n[FX_NJ],
                                   FX(control_work) *ws)
{
    int i, j, k;
    for (i = 0; i < FX_NQ; ++i) {
        ws->q[i] = (i < FX_NJ) ? m->theta[i] : 0;
    }
    if (FX(joint_inertia_lu)(&p->model, ws->q, ws->M, ws->Mtt, ws->perm_t) != FLEXARM_CONTROL_OK) {
        return FLEXARM_CONTROL_ERR_NONFINITE_RESULT;
    }
    for (j = 0; j < FX_NT; ++j) { /* X = M^-1 J^T */
        for (i = 0; i < FX_NJ; ++i) {
            ws->col[i] = J[j * FX_NJ + i];
        }
        flexarm_lu_solve(FX_NJ, ws->Mtt, ws->perm_t, ws->col, ws->col, ws->lu_work);
        for (i = 0; i < FX_NJ; ++i) {
            ws->X_n[i * FX_NT + j] = ws->col[i];
        }
    }
    for (i = 0; i < FX_NT; ++i) { /* A = J M^-1 J^T */
        for (j = 0; j < FX_NT; ++j) {
            flexarm_real sum = 0;
            for (k = 0; k < FX_NJ; ++k) {
                sum += J[i * FX_NJ + k] * ws->X_n[k * FX_NT + j];
            }
            ws->A_n[i * FX_NT + j] = sum;
        }
    }
    if (flexarm_lu(FX_NT, ws->A_n, ws->perm_n, p->rcond_min * p->rcond_min) != FLEXARM_OK) {
        return FLEXARM_CONTROL_ERR_SINGULAR_JACOBIAN; /* like J J^T: the condition squared */
    }
    /* N thetadot = thetadot - X A^-1 J thetadot */
    flexarm_matvec(FX_NT, FX_NJ, J, m->thetadot, ws->r_n);
    flexarm_lu_solve(FX_NT, ws->A_n, ws->perm_n, ws->r_n, ws->r_n, ws->lu_work);
    flexarm_matvec(FX_NJ, FX_NT, ws->X_n, ws->r_n, ws->y_n);
    for (i = 0; i < FX_NJ; ++i) {
        ws->w_n[i] = p->Kn[i] * (m->thetadot[i] - ws->y_n[i]);
    }
    flexarm_lu_solve(FX_NJ, ws->Mtt, ws->perm_t, ws->w_n, ws->y_n, ws->lu_work);
    flexarm_matvec(FX_NT, FX_NJ, J, ws->y_n, ws->r_n);
    flexarm_lu_solve(FX_NT, ws->A_n, ws->perm_n, ws->r_n, ws->r_n, ws->lu_work);
    flexarm_matvec_transposed(FX_NT, FX_NJ, J, ws->r_n, ws->y_n);
    for (i = 0; i < FX_NJ; ++i) {
        tau_n[i] = ws->y_n[i] - ws->w_n[i];
    }
    return FLEXARM_CONTROL_OK;
}
#endif

/* Every row of M(q) (thetaddot, 0) + C(q, qd) qd + g(q): the arm's inverse dynamics with the
   elastic coordinates not accelerating (MODE_LQG's feedforward and quasi-static deflection). */
static void FX(motion_rows)(const FX(control_params) *p, const flexarm_real q[FX_NQ],
                            const flexarm_real qd[FX_NQ], const flexarm_real thetaddot[FX_NJ],
                            flexarm_real out[FX_NQ], FX(control_work) *ws)
{
    int i, j;
    FX(mass_matrix)(&p->model, q, ws->M_d);
    FX(bias)(&p->model, q, qd, out);
#if FX_GRAVITY
    FX(gravity)(&p->model, q, ws->g_d);
    for (i = 0; i < FX_NQ; ++i) {
        out[i] = out[i] + ws->g_d[i];
    }
#endif
    for (i = 0; i < FX_NQ; ++i) {
        flexarm_real r = out[i];
        for (j = 0; j < FX_NJ; ++j) {
            r += ws->M_d[i * FX_NQ + j] * thetaddot[j];
        }
        out[i] = r;
    }
}

/* MODE_LQG, elastic-state feedback. theta_r = F_r^-1(rho_d) nearest the last one,
   thetadot_d = J^+ rhodot_d, thetaddot_d = J^+ (rhoddot_d - Jdot thetadot_d) with J = J_theta(theta_r,
   0)'s task rows; the elastic coordinates quasi-static along that motion, K_ee q_ed = -(the elastic
   rows of motion_rows at (theta_r, 0)), and the joints led by their tip offset, theta_d = theta_r -
   J^+ J_e q_ed, so that F(theta_d, q_ed) = rho_d to first order; the feedforward the joints' rows
   of motion_rows at (theta_d, q_ed); the desired state x_d = (theta_d, q_ed, thetadot_d, 0). The
   schedule's entry nearest theta_d gives K, L and A = Phi - Gamma K of the sampled model
   linearised there: dx = dx_pred + L (x_m - x_d - dx_pred) with x_m the measured (theta, q_e,
   thetadot, q_edot) (L's columns of what the sensing does not give are zero), the torque
   tau_ff - K dx, and the next prediction A dx. */
static int FX(lqg_step)(const FX(control_params) *p, FX(control_state) *s, FX(control_work) *ws,
                        const FX(measurement) *m, const FX(desired) *d, flexarm_real tau[FX_NJ])
{
    flexarm_real *const theta_r = ws->theta_t, *const theta_d = ws->theta_d;
    flexarm_real *const thetadot_d = ws->thetadot_d;
    flexarm_real *const thetaddot_d = ws->thetaddot_d, *const x_d = ws->x_d, *const dx = ws->dx;
    flexarm_real *const r = ws->innovation, *const tau_ff = ws->tau_ff, *const tau_fb = ws->tau_fb;
    flexarm_real *const rd_task = ws->rd_task, *const tmp = ws->tmp, *const Jdot = ws->Jdot_t;
    FX(jfactor) *const ft = &ws->ft;
    const flexarm_real *K, *L, *A;
    flexarm_real best = 0;
    int status, i, j, entry = 0;
#if FX_SPATIAL
    flexarm_real *const err = ws->err;
#endif
#if FX_IK == FLEXARM_IK_NEWTON
    status = FX(ik_solve)(p, d->rho, s->theta_warm, theta_r, &ws->ik);
#else
    status = FX(ik_solve)(p, d->rho, s->theta_warm, theta_r, (FX(ik_work) *)0);
#endif
    if (status != FLEXARM_CONTROL_OK) {
        return status;
    }
    FX(rigid_jacobian)(&p->model, theta_r, FX_ROWS(ws->J3, ft->J));
    FX(task_matrix)(FX_ROWS(ws->J3, ft->J), ft->J);
    if ((status = FX(jfactor_init)(ft, p->rcond_min)) != FLEXARM_CONTROL_OK) {
        return status;
    }
    FX(task_vector)(d->rhodot, rd_task);
    FX(jsolve)(ft, rd_task, thetadot_d);
    FX(rigid_jacobian_dot)(&p->model, theta_r, thetadot_d, FX_ROWS(ws->Jdot3, Jdot));
    FX(task_matrix)(FX_ROWS(ws->Jdot3, Jdot), Jdot);
    FX(task_vector)(d->rhoddot, rd_task);
    flexarm_matvec(FX_NT, FX_NJ, Jdot, thetadot_d, tmp);
    for (i = 0; i < FX_NT; ++i) {
        tmp[i] = rd_task[i] - tmp[i];
    }
    FX(jsolve)(ft, tmp, thetaddot_d);
    for (i = 0; i < FX_NQ; ++i) {
        ws->q_d[i] = (i < FX_NJ) ? theta_r[i] : 0;
        ws->qd[i] = (i < FX_NJ) ? thetadot_d[i] : 0;
    }
#if FX_NE > 0
    {
        /* the deflection the motion and the weight bend the links to, quasi-statically */
        FX(motion_rows)(p, ws->q_d, ws->qd, thetaddot_d, ws->h_d, ws);
        for (i = 0; i < FX_NE; ++i) {
            ws->rhs[i] = -ws->h_d[FX_NJ + i];
        }
        if ((status = FX(stiffness_solve)(p, ws, ws->q_ed)) != FLEXARM_CONTROL_OK) {
            return status;
        }
        /* the joints lead by its tip offset, so that F(theta_d, q_ed) = rho_d to first order */
        FX(jacobians)(&p->model, ws->q_d, ws->Jt_d, ws->Je_d);
        FX(task_rows_of)(ws->Je_d, FX_NE, ws->Je);
        flexarm_matvec(FX_NT, FX_NE, ws->Je, ws->q_ed, tmp);
        FX(jsolve)(ft, tmp, ws->lead);
        for (i = 0; i < FX_NJ; ++i) {
            theta_d[i] = theta_r[i] - ws->lead[i];
            ws->q_d[i] = theta_d[i];
        }
        for (i = 0; i < FX_NE; ++i) {
            ws->q_d[FX_NJ + i] = ws->q_ed[i];
        }
    }
#else
    for (i = 0; i < FX_NJ; ++i) {
        theta_d[i] = theta_r[i];
    }
#endif
    FX(motion_rows)(p, ws->q_d, ws->qd, thetaddot_d, ws->h_d, ws);
    for (i = 0; i < FX_NJ; ++i) {
        tau_ff[i] = ws->h_d[i];
    }
    for (i = 0; i < FX_NQ; ++i) {
        x_d[i] = ws->q_d[i];
        x_d[FX_NQ + i] = ws->qd[i];
    }
    for (j = 0; j < p->lqg_entries; ++j) { /* the entry nearest theta_d */
        flexarm_real dist = 0;
        for (i = 0; i < FX_NJ; ++i) {
            flexarm_real delta = theta_d[i] - p->lqg_theta[j * FX_NJ + i];
            dist += delta * delta;
        }
        if (j == 0 || dist < best) {
            best = dist;
            entry = j;
        }
    }
    K = p->lqg_K + entry * FX_NJ * FX_NX;
    L = p->lqg_L + entry * FX_NX * FX_NX;
    A = p->lqg_A + entry * FX_NX * FX_NX;
    for (i = 0; i < FX_NQ; ++i) { /* x_m - x_d - dx_pred */
        flexarm_real y = (i < FX_NJ) ? m->theta[i] : m->q_e[i - FX_NJ];
        flexarm_real yd = (i < FX_NJ) ? m->thetadot[i] : m->q_edot[i - FX_NJ];
        r[i] = y - x_d[i] - s->lqg_dx[i];
        r[FX_NQ + i] = yd - x_d[FX_NQ + i] - s->lqg_dx[FX_NQ + i];
    }
    flexarm_matvec(FX_NX, FX_NX, L, r, dx);
    for (i = 0; i < FX_NX; ++i) {
        dx[i] += s->lqg_dx[i];
    }
    flexarm_matvec(FX_NJ, FX_NX, K, dx, tau_fb);
    for (i = 0; i < FX_NJ; ++i) {
        tau_fb[i] = -tau_fb[i];
    }
    if (!flexarm_all_finite(tau_ff, FX_NJ) || !flexarm_all_finite(tau_fb, FX_NJ)
        || !flexarm_all_finite(dx, FX_NX)) {
        return FLEXARM_CONTROL_ERR_NONFINITE_RESULT;
    }
    /* commit: the next prediction, the torques, and the tip's errors for the log */
    flexarm_matvec(FX_NX, FX_NX, A, dx, s->lqg_dx);
#if FX_SPATIAL
    FX(pose_error)(m->rho, d->rho, err);
#endif
    for (i = 0; i < FX_NT; ++i) {
        int row = FX(task_rows)[i];
#if FX_SPATIAL
        s->error_mu[i] = err[row];
#else
        s->error_mu[i] = m->rho[row] - d->rho[row];
#endif
        s->s_mu[i] = m->rhodot[row] - d->rhodot[row];
    }
    for (i = 0; i < FX_NJ; ++i) {
        tau[i] = tau_ff[i] + tau_fb[i];
        s->tau_ff[i] = tau_ff[i];
        s->tau_fb[i] = tau_fb[i];
        s->theta_warm[i] = theta_r[i];
    }
    s->steps += 1;
    return FLEXARM_CONTROL_OK;
}

int FX(control_step)(const FX(control_params) *p, FX(control_state) *s, FX(control_work) *ws,
                     flexarm_real t, const FX(measurement) *m, const FX(desired) *d,
                     flexarm_real tau[FX_NJ])
{
    /* every array in the caller's workspace (the names of its members) */
    flexarm_real *const theta_t = ws->theta_t, *const thetadot_t = ws->thetadot_t;
    flexarm_real *const Jdot_t = ws->Jdot_t, *const rhodot_t = ws->rhodot_t;
    const flexarm_real *J; /* the J_theta of tau = J_theta^T [...]: fj's, or ws->J */
    flexarm_real *const e = ws->e, *const edot = ws->edot, *const fb = ws->fb, *const z = ws->z;
    flexarm_real *const rd_task = ws->rd_task, *const rdd_task = ws->rdd_task, *const tmp = ws->tmp;
    flexarm_real *const u = ws->u, *const v = ws->v, *const a = ws->a, *const tau_ff = ws->tau_ff;
    flexarm_real *const tau_fb = ws->tau_fb, *const alpha = ws->alpha;
    flexarm_real *const alpha_next = ws->alpha_next, *const Y = ws->Y, *const w = ws->w49;
    flexarm_real *const smu = ws->smu;
#if FX_NT < FX_NJ
    flexarm_real *const task_part = ws->task_part;
#endif
#if FX_SPATIAL
    flexarm_real *const err = ws->err; /* the pose error in every task coordinate */
#endif
#if FX_GRAVITY && FX_NE > 0
    flexarm_real *const q_static = ws->q_static; /* the arm at the measured joints, sagging */
#endif
#if FX_NE > 0
    flexarm_real *const Je = ws->Je, *const q_next = ws->q_next, *const qd_next = ws->qd_next;
    FX(jfactor) *const fj = &ws->fj;
#endif
    FX(jfactor) *const ft = &ws->ft;
    int status, i, j;
    int full = p->mode == FLEXARM_MODE_FIXED_FULL, adaptive = p->mode == FLEXARM_MODE_ADAPTIVE;
    (void)t;
    for (i = 0; i < FX_NJ; ++i) {
        tau[i] = 0;
    }
    if (!flexarm_all_finite(m->theta, FX_NJ) || !flexarm_all_finite(m->thetadot, FX_NJ)
        || !flexarm_all_finite(m->rho, FX_NPOSE) || !flexarm_all_finite(m->rhodot, FX_NV)
        || !flexarm_all_finite(d->rho, FX_NPOSE) || !flexarm_all_finite(d->rhodot, FX_NV)
        || !flexarm_all_finite(d->rhoddot, FX_NV)
        || (full && (!flexarm_all_finite(m->q_e, FX_NE1) || !flexarm_all_finite(m->q_edot, FX_NE1)))
        || (p->mode == FLEXARM_MODE_LQG
            && (!flexarm_all_finite(m->q_e, FX_NE1) || !flexarm_all_finite(m->q_edot, FX_NE1)))) {
        return FLEXARM_CONTROL_ERR_NONFINITE_INPUT;
    }
    if (p->mode == FLEXARM_MODE_LQG) {
        return FX(lqg_step)(p, s, ws, m, d, tau);
    }
#if FX_GRAVITY && FX_NE > 0
    if ((status = FX(static_deflection)(p, m->theta, q_static, ws)) != FLEXARM_CONTROL_OK) {
        return status;
    }
#endif

    /* theta_t = F_r^-1(rho) of the measured tip, thetadot_t = J_t^-1 rhodot (section 4.2) */
#if FX_IK == FLEXARM_IK_NEWTON
    status = FX(ik_solve)(p, m->rho, s->theta_warm, theta_t, &ws->ik);
#else
    status = FX(ik_solve)(p, m->rho, s->theta_warm, theta_t, (FX(ik_work) *)0);
#endif
    if (status != FLEXARM_CONTROL_OK) {
        return status;
    }
    FX(rigid_jacobian)(&p->model, theta_t, FX_ROWS(ws->J3, ft->J));
    FX(task_matrix)(FX_ROWS(ws->J3, ft->J), ft->J); /* J_t */
    if ((status = FX(jfactor_init)(ft, p->rcond_min)) != FLEXARM_CONTROL_OK) {
        return status;
    }
    FX(task_vector)(m->rhodot, rhodot_t);
    FX(jsolve)(ft, rhodot_t, thetadot_t);
    FX(rigid_jacobian_dot)(&p->model, theta_t, thetadot_t, FX_ROWS(ws->Jdot3, Jdot_t));
    FX(task_matrix)(FX_ROWS(ws->Jdot3, Jdot_t), Jdot_t);

    /* mu-tip errors rho~_mu, rhodot~_mu and the J_theta of tau = J_theta^T [...] */
    if (full) {
#if FX_NE > 0
        flexarm_real *const q = ws->q, *const rho_mu = ws->rho_mu, *const rhodot_mu = ws->rhodot_mu;
        flexarm_real *const Jth3 = FX_ROWS(ws->Jth3, fj->J), *const shift = ws->shift;
        flexarm_real *const Je_full = FX_ROWS(ws->Je_full, Je), *const shift_dot = ws->shift_dot;
        for (i = 0; i < FX_NJ; ++i) {
            q[i] = m->theta[i];
        }
        for (i = 0; i < FX_NE; ++i) {
            q[FX_NJ + i] = p->mu * m->q_e[i];
        }
        FX_TIP_POSE(&p->model, q, rho_mu); /* the mu-scaled deflection's tip */
        for (i = 0; i < FX_NE; ++i) {
            q[FX_NJ + i] = m->q_e[i];
        }
        FX(jacobians)(&p->model, q, Jth3, Je_full);
        flexarm_matvec(FX_NV, FX_NJ, Jth3, m->thetadot, rhodot_mu);
        flexarm_matvec(FX_NV, FX_NE, Je_full, m->q_edot, shift_dot);
        for (i = 0; i < FX_NV; ++i) {
            rhodot_mu[i] += p->mu * shift_dot[i]; /* eq. 5 */
        }
        flexarm_matvec(FX_NV, FX_NE, Je_full, s->q_ed, shift);
        flexarm_matvec(FX_NV, FX_NE, Je_full, s->q_ed_dot, shift_dot);
#if FX_SPATIAL
        FX(pose_error)(rho_mu, d->rho, err);
#endif
        for (i = 0; i < FX_NT; ++i) {
            int r = FX(task_rows)[i];
#if FX_SPATIAL
            e[i] = err[r] + (1 - p->mu) * shift[r]; /* the desired pose shifted by the estimate */
#else
            e[i] = rho_mu[r] - (d->rho[r] - (1 - p->mu) * shift[r]);
#endif
            edot[i] = rhodot_mu[r] - (d->rhodot[r] - (1 - p->mu) * shift_dot[r]); /* eqs. 13-14 */
        }
        FX(task_matrix)(Jth3, fj->J);
        J = fj->J;
        FX(task_rows_of)(Je_full, FX_NE, Je);
        if ((status = FX(jfactor_init)(fj, p->rcond_min)) != FLEXARM_CONTROL_OK) {
            return status;
        }
#else
        return FLEXARM_CONTROL_ERR_BAD_PARAMETERS; /* a rigid arm has no elastic estimator */
#endif
    } else {
        /* eq. 50: J_theta(theta, 0), rho_mu ~ mu rho + (1 - mu) F_r(theta) */
        flexarm_real *const rho_r = ws->rho_r, *const rhodot_r = ws->rhodot_r;
        flexarm_real *const J3 = FX_ROWS(ws->J3, ws->J); /* J_theta(theta, 0) */
#if FX_GRAVITY && FX_NE > 0
        FX_TIP_POSE(&p->model, q_static, rho_r);
#else
        FX_RIGID_TIP_POSE(&p->model, m->theta, rho_r);
#endif
        FX(rigid_jacobian)(&p->model, m->theta, J3);
        flexarm_matvec(FX_NV, FX_NJ, J3, m->thetadot, rhodot_r);
#if FX_SPATIAL
        FX(blended_error)(p->mu, m->rho, rho_r, d->rho, err, ws);
#endif
        for (i = 0; i < FX_NT; ++i) {
            int r = FX(task_rows)[i];
#if FX_SPATIAL
            e[i] = err[r];
#else
            e[i] = p->mu * m->rho[r] + (1 - p->mu) * rho_r[r] - d->rho[r];
#endif
            edot[i] = p->mu * m->rhodot[r] + (1 - p->mu) * rhodot_r[r] - d->rhodot[r];
        }
        FX(task_matrix)(J3, ws->J);
        J = ws->J;
    }
    FX(task_vector)(d->rhodot, rd_task);
    FX(task_vector)(d->rhoddot, rdd_task);

    if (adaptive) {
        /* eq. 29: rhodot_r = rhodot_d - Lambda rho~_mu, s_mu = rhodot~_mu + Lambda rho~_mu */
        for (i = 0; i < FX_NT; ++i) {
            flexarm_real le = 0, ledot = 0;
            for (j = 0; j < FX_NT; ++j) {
                le += p->Lambda[i * FX_NT + j] * e[j];
                ledot += p->Lambda[i * FX_NT + j] * edot[j];
            }
            rd_task[i] -= le;
            rdd_task[i] -= ledot;
            smu[i] = edot[i] + le;
        }
    }
    /* fictitious joint rates at theta_t: eqs. 25-26 (fixed) or 44-45 (adaptive, reference rates) */
    FX(jsolve)(ft, rd_task, v);
    flexarm_matvec(FX_NT, FX_NJ, Jdot_t, v, tmp);
    for (i = 0; i < FX_NT; ++i) {
        tmp[i] = rdd_task[i] - tmp[i];
    }
    FX(jsolve)(ft, tmp, a);
    /* the rigid robot through its regressor in every mode, M_tt a + C_t v = Y alpha (eq. 47):
       alpha holds the estimates of the adapted parameters and, read at every step, the run-time
       values p->alpha0 of the known ones. The fixed modes need only the product, one kernel; the
       adaptive law needs Y itself (eq. 49). */
    for (j = 0; j < FX_NP; ++j) {
        alpha[j] = (adaptive && p->adapt[j]) ? s->alpha_hat[j] : p->alpha0[j];
    }
    if (adaptive) {
        FX(rigid_regressor)(&p->model, theta_t, thetadot_t, v, a, Y);
        flexarm_matvec(FX_NJ, FX_NP, Y, alpha, u);
        flexarm_matvec(FX_NT, FX_NT, p->Kd, smu, fb);
        FX(jsolve)(ft, smu, w); /* eq. 49 */
        for (j = 0; j < FX_NP; ++j) {
            flexarm_real g = 0;
            for (i = 0; i < FX_NJ; ++i) {
                g += Y[i * FX_NP + j] * w[i];
            }
            alpha_next[j] = p->adapt[j] ? alpha[j] - p->dt * p->Gamma[j] * g : alpha[j];
        }
        for (i = 0; i < FX_NT; ++i) {
            edot[i] = smu[i]; /* logged as s_mu */
        }
    } else {
        FX(rigid_regressor_product)(&p->model, theta_t, thetadot_t, v, a, alpha, u);
        for (i = 0; i < FX_NT; ++i) {
            flexarm_real sum = 0;
            for (j = 0; j < FX_NT; ++j) {
                sum += p->Kp[i * FX_NT + j] * e[j] + p->Kd[i * FX_NT + j] * edot[j];
            }
            fb[i] = sum; /* eq. 20 */
        }
        for (j = 0; j < FX_NP; ++j) {
            alpha_next[j] = alpha[j];
        }
    }
    /* tau_d = J_theta^T J_t^-T u, tau_fb = -J_theta^T fb */
    FX(jsolve_transposed)(ft, u, z);
    flexarm_matvec_transposed(FX_NT, FX_NJ, J, z, tau_ff);
    flexarm_matvec_transposed(FX_NT, FX_NJ, J, fb, tau_fb);
    for (i = 0; i < FX_NJ; ++i) {
        tau_fb[i] = -tau_fb[i];
    }
#if FX_NT < FX_NJ
    /* a redundant arm: the part of u that no task force carries (its component in the null space
       of J_t, (I - J_t^T J_t^+T) u) is applied as it is, so that the rigid robot gets the joint
       acceleration a that u was computed for; with a square J_t that part is zero */
    flexarm_matvec_transposed(FX_NT, FX_NJ, ft->J, z, task_part);
    for (i = 0; i < FX_NJ; ++i) {
        tau_ff[i] += u[i] - task_part[i];
    }
    if (!flexarm_all_zero(p->Kn, FX_NJ)) {
        if ((status = FX(self_motion_damping)(p, m, J, task_part, ws)) != FLEXARM_CONTROL_OK) {
            return status;
        }
        for (i = 0; i < FX_NJ; ++i) {
            tau_fb[i] += task_part[i];
        }
    }
#endif
#if FX_GRAVITY && FX_NE > 0
    if (!adaptive) {
        FX(rest_gravity)(p, q_static, theta_t, ft, J, alpha, tau_ff, ws);
    }
#endif
    if (!flexarm_all_finite(tau_ff, FX_NJ) || !flexarm_all_finite(tau_fb, FX_NJ)
        || !flexarm_all_finite(alpha_next, FX_NP)) {
        return FLEXARM_CONTROL_ERR_NONFINITE_RESULT;
    }
#if FX_NE > 0
    if (full) {
        status = FX(estimator_step)(p, s, m, fj, Je, tau_ff, q_next, qd_next, ws);
        if (status != FLEXARM_CONTROL_OK) {
            return status;
        }
        for (i = 0; i < FX_NE; ++i) {
            s->q_ed[i] = q_next[i];
            s->q_ed_dot[i] = qd_next[i];
        }
    }
#endif

    /* commit */
    for (i = 0; i < FX_NJ; ++i) {
        tau[i] = tau_ff[i] + tau_fb[i];
        s->tau_ff[i] = tau_ff[i];
        s->tau_fb[i] = tau_fb[i];
        s->theta_warm[i] = theta_t[i];
    }
    for (j = 0; j < FX_NP; ++j) {
        s->alpha_hat[j] = alpha_next[j];
    }
    for (i = 0; i < FX_NT; ++i) {
        s->error_mu[i] = e[i];
        s->s_mu[i] = edot[i];
    }
    s->steps += 1;
    return FLEXARM_CONTROL_OK;
}

/* OK if the desired point is finite; else it is zeroed and the status says so (huge finite end
   points can overflow). */
static int FX(desired_checked)(FX(desired) *d)
{
    if (flexarm_all_finite(d->rho, FX_NPOSE) && flexarm_all_finite(d->rhodot, FX_NV)
        && flexarm_all_finite(d->rhoddot, FX_NV)) {
        return FLEXARM_CONTROL_OK;
    }
    flexarm_zero(d->rho, FX_NPOSE);
    flexarm_zero(d->rhodot, FX_NV);
    flexarm_zero(d->rhoddot, FX_NV);
    return FLEXARM_CONTROL_ERR_NONFINITE_RESULT;
}

int FX(trajectory_point)(const FX(trajectory) *tr, flexarm_real t, FX(desired) *d)
{
    flexarm_real lam, lamd, lamdd;
    int i;
    if (!(tr->move_time > 0) || !(tr->rest_time >= 0) || tr->moves < 1 || !isfinite(t)
        || !flexarm_all_finite(tr->start, FX_NJ3) || !flexarm_all_finite(tr->end, FX_NJ3)
        || !flexarm_shaper_valid(tr->shaper_impulses, FX_SHAPER, tr->shaper_amplitude,
                                 tr->shaper_time)) {
        return FLEXARM_CONTROL_ERR_BAD_PARAMETERS;
    }
    flexarm_shaped_back_and_forth(t, tr->move_time, tr->rest_time, tr->moves, tr->shaper_impulses,
                                  tr->shaper_amplitude, tr->shaper_time, &lam, &lamd, &lamdd);
    if (tr->kind == FLEXARM_TRAJ_TASK_QUINTIC) {
#if FX_SPATIAL
        /* the position a quintic line, the orientation R_0 exp(lam w) with w = log(R_0^T R_1) (a
           quintic in the rotation vector of R_0^T R_1), whose angular rate is lam' R_0 w */
        flexarm_real R0[9], R1[9], R[9], E[9], w[3], axis[3], p[3];
        flexarm_so3_exp(tr->start + 3, R0);
        flexarm_so3_exp(tr->end + 3, R1);
        flexarm_so3_transposed_mul(R0, R1, E);
        flexarm_so3_log(E, w);
        flexarm_so3_apply(R0, w, axis);
        for (i = 0; i < 3; ++i) {
            flexarm_real delta = tr->end[i] - tr->start[i];
            p[i] = tr->start[i] + lam * delta;
            d->rhodot[i] = lamd * delta;
            d->rhoddot[i] = lamdd * delta;
            d->rhodot[3 + i] = lamd * axis[i];
            d->rhoddot[3 + i] = lamdd * axis[i];
            w[i] *= lam;
        }
        flexarm_so3_exp(w, E);
        flexarm_so3_mul(R0, E, R);
        flexarm_transform_join(R, p, d->rho);
#else
        for (i = 0; i < 3; ++i) {
            flexarm_real delta = tr->end[i] - tr->start[i];
            d->rho[i] = tr->start[i] + lam * delta;
            d->rhodot[i] = lamd * delta;
            d->rhoddot[i] = lamdd * delta;
        }
#endif
        return FX(desired_checked)(d);
    }
    if (tr->kind == FLEXARM_TRAJ_JOINT_QUINTIC) {
        flexarm_real th[FX_NJ], thd[FX_NJ], thdd[FX_NJ], J[FX_NV * FX_NJ], Jd[FX_NV * FX_NJ];
        flexarm_real extra[FX_NV];
        for (i = 0; i < FX_NJ; ++i) {
            flexarm_real delta = tr->end[i] - tr->start[i];
            th[i] = tr->start[i] + lam * delta;
            thd[i] = lamd * delta;
            thdd[i] = lamdd * delta;
        }
        /* rho_d = F_r(theta), rhodot_d = J theta', rhoddot_d = J theta'' + Jdot theta' (rigid
           kinematics: no runtime parameter enters them, so the spec's values serve) */
        FX_RIGID_TIP_POSE(&FX(params_default), th, d->rho);
        FX(rigid_jacobian)(&FX(params_default), th, J);
        FX(rigid_jacobian_dot)(&FX(params_default), th, thd, Jd);
        flexarm_matvec(FX_NV, FX_NJ, J, thd, d->rhodot);
        flexarm_matvec(FX_NV, FX_NJ, J, thdd, d->rhoddot);
        flexarm_matvec(FX_NV, FX_NJ, Jd, thd, extra);
        for (i = 0; i < FX_NV; ++i) {
            d->rhoddot[i] += extra[i];
        }
        return FX(desired_checked)(d);
    }
    return FLEXARM_CONTROL_ERR_BAD_PARAMETERS;
}

int FX(plant_dynamics)(void *context, flexarm_real t, const flexarm_real *x, const flexarm_real *u,
                       flexarm_real *xdot)
{
    /* the plant's runtime parameters: context, or the spec's values where it is NULL */
    const FX(params) *plant = context ? (const FX(params) *)context : &FX(params_default);
    int i;
    (void)t;
    if (FX(forward_dynamics)(plant, x, x + FX_NQ, u, xdot + FX_NQ) != FX_MODEL_OK) {
        return FLEXARM_CONTROL_ERR_PLANT;
    }
    for (i = 0; i < FX_NQ; ++i) {
        xdot[i] = x[FX_NQ + i];
    }
    return FLEXARM_CONTROL_OK;
}

int FX(loop_controller)(void *context, flexarm_real t, const flexarm_real *x, flexarm_real *u)
{
    FX(loop) *loop = (FX(loop) *)context;
    FX(measurement) m;
    FX(desired) d;
    int status = FX(trajectory_point)(loop->trajectory, t, &d);
    if (status != FLEXARM_CONTROL_OK) {
        return status;
    }
    FX(measure_ideal)(x, &m);
    return FX(control_step)(loop->params, loop->state, loop->work, t, &m, &d, u);
}

void FX(measure_ideal)(const flexarm_real x[2 * FX_NQ], FX(measurement) *m)
{
    flexarm_real Jt[FX_NV * FX_NJ], Je[FX_NV * FX_NE1], shift[FX_NV];
    int i;
    for (i = 0; i < FX_NJ; ++i) {
        m->theta[i] = x[i];
        m->thetadot[i] = x[FX_NQ + i];
    }
    /* kinematics: no runtime parameter enters them */
    FX_TIP_POSE(&FX(params_default), x, m->rho);
    FX(jacobians)(&FX(params_default), x, Jt, Je);
    flexarm_matvec(FX_NV, FX_NJ, Jt, m->thetadot, m->rhodot);
    flexarm_matvec(FX_NV, FX_NE, Je, x + FX_NQ + FX_NJ, shift);
    for (i = 0; i < FX_NV; ++i) {
        m->rhodot[i] += shift[i];
    }
    for (i = 0; i < FX_NE1; ++i) {
        m->q_e[i] = (i < FX_NE) ? x[FX_NJ + i] : 0;
        m->q_edot[i] = (i < FX_NE) ? x[FX_NQ + FX_NJ + i] : 0;
    }
}
#if FX_NB > 0 && !FX_SPATIAL

/* Strain-gauge reconstruction of beam `beam` (eq. 51): tip (u(L), u'(L)) = G curvature, G the
   least-squares fit of the cubic to the curvatures at the gauges (the model's gauge data). */
static void FX(gauge_tip)(int beam, const flexarm_real curvature[FX_GAUGES], flexarm_real tip[2])
{
    int r, i;
    for (r = 0; r < 2; ++r) {
        flexarm_real sum = FX(gauge_fit)[beam][r][0] * curvature[0];
        for (i = 1; i < FX_GAUGES; ++i) {
            sum += FX(gauge_fit)[beam][r][i] * curvature[i];
        }
        tip[r] = sum;
    }
}
#endif
#if FX_NB > 0 && FX_SPATIAL

/* A spatial beam's gauges (section 7.1 per family): readings are FX_GAUGES per family the beam
   has (NAME_gauge_families[beam]: bending along y, along z, torsion), tip = (v, v', w, w', phi)
   at L, each bending plane by the fit of eq. 51 (NAME_gauge_fit, the same for both: it depends
   on L alone), the twist by NAME_gauge_twist_fit; a family the beam lacks leaves its zeros. */
static void FX(gauge_tip_spatial)(int beam, const flexarm_real *readings, flexarm_real tip[5])
{
    int f, r, i;
    for (r = 0; r < 5; ++r) {
        tip[r] = 0;
    }
    for (f = 0; f < 3; ++f) {
        if (!FX(gauge_families)[beam][f]) {
            continue;
        }
        for (r = 0; r < (f < 2 ? 2 : 1); ++r) {
            const flexarm_real *row = f < 2 ? FX(gauge_fit)[beam][r] : FX(gauge_twist_fit)[beam];
            flexarm_real sum = row[0] * readings[0];
            for (i = 1; i < FX_GAUGES; ++i) {
                sum += row[i] * readings[i];
            }
            tip[f < 2 ? 2 * f + r : 4] = sum;
        }
        readings += FX_GAUGES;
    }
}
#endif

#undef FX
#undef FX_NQ
#undef FX_NJ
#undef FX_NE
#undef FX_NP
#undef FX_NB
#undef FX_NT
#undef FX_NE1
#undef FX_NJ3
#undef FX_SHAPER
#undef FX_LQG
#undef FX_NX
#undef FX_GAUGES
#undef FX_IK
#undef FX_MODEL_OK
#undef FX_RUNTIME_ELASTIC
#undef FX_GRAVITY
#undef FX_NV
#undef FX_NPOSE
#undef FX_SPATIAL
#undef FX_TIP_POSE
#undef FX_RIGID_TIP_POSE
#undef FX_DEFAULT_IK_TOLERANCE
#undef FX_DEFAULT_RCOND
#undef FX_TASK_ALL
#undef FX_ROWS

#else
/* No arm is bound: ISO C wants at least one declaration in a translation unit. */
typedef int flexarm_control_unbound;
#endif /* FLEXARM_ARM */
