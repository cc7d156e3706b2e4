/* A hand-written arm for the controller library's unit test (test_control_library.py): a rigid
   planar 2R with links l1 = 0.5 m and l2 = 0.4 m, its kinematics and rigid-robot dynamics
   written out by hand, independent of flexarm's generator. The structures mirror an emitted
   NAME_control.h. */
#ifndef MOCK2R_H
#define MOCK2R_H

#include "flexarm_control.h"

#define MOCK2R_NQ 2
#define MOCK2R_NJ 2
#define MOCK2R_NE 0
#define MOCK2R_NP 10
#define MOCK2R_NB 0
#define MOCK2R_NT 2
#define MOCK2R_NE1 1
#define MOCK2R_NJ3 3
#define MOCK2R_SHAPER 27
#define MOCK2R_LQG FLEXARM_LQG_MAX_ENTRIES
#define MOCK2R_GAUGES 3
#define MOCK2R_OK 0
#define MOCK2R_ERR_NONFINITE_INPUT 1
#define MOCK2R_ERR_NOT_POSITIVE_DEFINITE 2
#define MOCK2R_ERR_NONFINITE_RESULT 3
#define MOCK2R_L1 0.5
#define MOCK2R_L2 0.4
#define MOCK2R_RUNTIME_ELASTIC 0
#define MOCK2R_GRAVITY 0
#define MOCK2R_SPATIAL 0
#define MOCK2R_NPOSE 3
#define MOCK2R_NV 3
#define MOCK2R_TASK_ALL 0 /* task rows (x, y) of (x, y, phi) */

/* no runtime parameters: every value is a constant of the hand-written code */
typedef struct {
    char unused;
} mock2r_params;
extern const mock2r_params mock2r_params_default;

typedef struct {
    int mode;
    double Kp[MOCK2R_NT * MOCK2R_NT];
    double Kd[MOCK2R_NT * MOCK2R_NT];
    double Lambda[MOCK2R_NT * MOCK2R_NT];
    double mu;
    double Kn[MOCK2R_NJ];
    double Gamma[MOCK2R_NP];
    int adapt[MOCK2R_NP];
    mock2r_params model;
    double alpha0[MOCK2R_NP];
    double dt;
    double ik_tolerance;
    int ik_max_iterations;
    double ik_damping;
    double rcond_min;
    int lqg_entries;
    double lqg_theta[MOCK2R_LQG * MOCK2R_NJ];
    double lqg_K[MOCK2R_LQG * MOCK2R_NJ * MOCK2R_NQ * 2];
    double lqg_L[MOCK2R_LQG * MOCK2R_NQ * 2 * MOCK2R_NQ * 2];
    double lqg_A[MOCK2R_LQG * MOCK2R_NQ * 2 * MOCK2R_NQ * 2];
} mock2r_control_params;

typedef struct {
    double alpha_hat[MOCK2R_NP];
    double theta_warm[MOCK2R_NJ];
    double q_ed[MOCK2R_NE1];
    double q_ed_dot[MOCK2R_NE1];
    double tau_ff[MOCK2R_NJ];
    double tau_fb[MOCK2R_NJ];
    double s_mu[MOCK2R_NT];
    double error_mu[MOCK2R_NT];
    double lqg_dx[MOCK2R_NQ * 2];
    long steps;
} mock2r_control_state;

typedef struct {
    double theta[MOCK2R_NJ];
    double thetadot[MOCK2R_NJ];
    double rho[3];
    double rhodot[3];
    double q_e[MOCK2R_NE1];
    double q_edot[MOCK2R_NE1];
} mock2r_measurement;

typedef struct {
    double rho[3];
    double rhodot[3];
    double rhoddot[3];
} mock2r_desired;

typedef struct {
    int kind;
    double start[MOCK2R_NJ3];
    double end[MOCK2R_NJ3];
    double move_time;
    double rest_time;
    int moves;
    int shaper_impulses;
    double shaper_amplitude[MOCK2R_SHAPER];
    double shaper_time[MOCK2R_SHAPER];
} mock2r_trajectory;

/* the controller's workspace, as an emitted header declares it for this kind of arm (rigid, square,
   a subset of the task rows, closed-form inverse kinematics) */
typedef struct {
    double J[MOCK2R_NT * MOCK2R_NJ];
    double LU[MOCK2R_NT * MOCK2R_NT];
    int perm[MOCK2R_NT];
} mock2r_jfactor;

typedef struct {
    double full[MOCK2R_NPOSE];
    double err[MOCK2R_NV];
    double r[MOCK2R_NT];
    double J3[MOCK2R_NV * MOCK2R_NJ];
    double J[MOCK2R_NT * MOCK2R_NJ];
    double A[MOCK2R_NT * MOCK2R_NT];
    double y[MOCK2R_NT];
    double work[MOCK2R_NT];
    double step[MOCK2R_NJ];
    int perm[MOCK2R_NT];
} mock2r_ik_work;

typedef struct {
    double theta_t[MOCK2R_NJ];
    double thetadot_t[MOCK2R_NJ];
    double rhodot_t[MOCK2R_NT];
    double e[MOCK2R_NT];
    double edot[MOCK2R_NT];
    double fb[MOCK2R_NT];
    double z[MOCK2R_NT];
    double rd_task[MOCK2R_NT];
    double rdd_task[MOCK2R_NT];
    double tmp[MOCK2R_NT];
    double smu[MOCK2R_NT];
    double u[MOCK2R_NJ];
    double v[MOCK2R_NJ];
    double a[MOCK2R_NJ];
    double tau_ff[MOCK2R_NJ];
    double tau_fb[MOCK2R_NJ];
    double w49[MOCK2R_NJ];
    double rho_r[MOCK2R_NPOSE];
    double rhodot_r[MOCK2R_NV];
    double J3[MOCK2R_NV * MOCK2R_NJ];
    double Jdot3[MOCK2R_NV * MOCK2R_NJ];
    double Jdot_t[MOCK2R_NT * MOCK2R_NJ];
    double J[MOCK2R_NT * MOCK2R_NJ];
    mock2r_jfactor ft;
    double alpha[MOCK2R_NP];
    double alpha_next[MOCK2R_NP];
    double Y[MOCK2R_NJ * MOCK2R_NP];
    double thetadot_d[MOCK2R_NJ];
    double thetaddot_d[MOCK2R_NJ];
    double x_d[MOCK2R_NQ * 2];
    double dx[MOCK2R_NQ * 2];
    double innovation[MOCK2R_NQ * 2];
    double M_d[MOCK2R_NQ * MOCK2R_NQ];
    double h_d[MOCK2R_NQ];
    double q_d[MOCK2R_NQ];
    double qd[MOCK2R_NQ];
    double theta_d[MOCK2R_NJ];
} mock2r_control_work;

typedef struct {
    const mock2r_control_params *params;
    mock2r_control_state *state;
    mock2r_control_work *work;
    const mock2r_trajectory *trajectory;
} mock2r_loop;

void mock2r_rigid_parameters(const mock2r_params *p, double alpha[MOCK2R_NP]);
void mock2r_mass_matrix(const mock2r_params *p, const double q[2], double M[4]);
void mock2r_bias(const mock2r_params *p, const double q[2], const double qd[2], double h[2]);
void mock2r_rigid_tip_pose(const mock2r_params *p, const double theta[2], double rho[3]);
void mock2r_rigid_jacobian(const mock2r_params *p, const double theta[2], double J[6]);
void mock2r_rigid_jacobian_dot(const mock2r_params *p, const double theta[2],
                               const double thetadot[2], double Jdot[6]);
void mock2r_rigid_regressor(const mock2r_params *p, const double theta[2], const double thetadot[2],
                            const double v[2], const double a[2], double Y[20]);
void mock2r_rigid_regressor_product(const mock2r_params *p, const double theta[2],
                                    const double thetadot[2], const double v[2], const double a[2],
                                    const double alpha[10], double tau[2]);
void mock2r_tip_pose(const mock2r_params *p, const double q[2], double rho[3]);
void mock2r_jacobians(const mock2r_params *p, const double q[2], double J_theta[6], double *J_e);
int mock2r_forward_dynamics(const mock2r_params *p, const double q[2], const double qd[2],
                            const double tau[2], double qdd[2]);

const char *mock2r_status_string(int status);
void mock2r_control_default_params(mock2r_control_params *p);
int mock2r_control_init(const mock2r_control_params *p, mock2r_control_state *s,
                        const double theta0[2]);
int mock2r_control_step(const mock2r_control_params *p, mock2r_control_state *s,
                        mock2r_control_work *w, double t, const mock2r_measurement *m,
                        const mock2r_desired *d, double tau[2]);
int mock2r_inverse_kinematics(const mock2r_control_params *p, const double rho[3],
                              const double theta_warm[2], double theta[2]);
int mock2r_trajectory_point(const mock2r_trajectory *tr, double t, mock2r_desired *d);
void mock2r_pose_error(const double a[3], const double b[3], double e[3]);
void mock2r_measure_ideal(const double x[4], mock2r_measurement *m);
int mock2r_plant_dynamics(void *context, double t, const double *x, const double *u, double *xdot);
int mock2r_loop_controller(void *context, double t, const double *x, double *u);

#endif
