/* The hand-written 2R of mock2r.h, and the controller library bound to it as an emitted
   NAME_control.c binds it. Parameters alpha, per joint i: link{i}.m, mx, my, Izz about joint
   i's frame, rotor{i}.I. With c2 = cos(theta_2), s2 = sin(theta_2), k = l1 (mx2 c2 - my2 s2):
     M11 = Izz1 + I_r1 + Izz2 + m2 l1^2 + 2 k,  M12 = Izz2 + k,  M22 = Izz2 + I_r2,
   and the Christoffel matrix with b = -l1 (mx2 s2 + my2 c2) = dk/dtheta_2:
     C = [[b thd2, b (thd1 + thd2)], [-b thd1, 0]]. */
#include <math.h>

#include "mock2r.h"

#define L1 MOCK2R_L1
#define L2 MOCK2R_L2

static const double mock2r_param_values[MOCK2R_NP] = { 1.2, 0.3, 0.01,  0.12, 0.05,
                                                       0.8, 0.2, -0.02, 0.06, 0.03 };
const mock2r_params mock2r_params_default = { 0 };

void mock2r_rigid_parameters(const mock2r_params *p, double alpha[MOCK2R_NP])
{
    int i;
    (void)p;
    for (i = 0; i < MOCK2R_NP; ++i) {
        alpha[i] = mock2r_param_values[i];
    }
}

/* M(q) and the bias C(q, qd) qd of the header comment (MODE_LQG's inverse dynamics). */
void mock2r_mass_matrix(const mock2r_params *p, const double q[2], double M[4])
{
    const double *a = mock2r_param_values;
    double k = L1 * (a[6] * cos(q[1]) - a[7] * sin(q[1]));
    (void)p;
    M[0] = a[3] + a[4] + a[8] + a[5] * L1 * L1 + 2 * k;
    M[1] = a[8] + k;
    M[2] = M[1];
    M[3] = a[8] + a[9];
}

void mock2r_bias(const mock2r_params *p, const double q[2], const double qd[2], double h[2])
{
    const double *a = mock2r_param_values;
    double b = -L1 * (a[6] * sin(q[1]) + a[7] * cos(q[1]));
    (void)p;
    h[0] = b * qd[1] * qd[0] + b * (qd[0] + qd[1]) * qd[1];
    h[1] = -b * qd[0] * qd[0];
}

void mock2r_rigid_tip_pose(const mock2r_params *p, const double theta[2], double rho[3])
{
    (void)p;
    double t12 = theta[0] + theta[1];
    rho[0] = L1 * cos(theta[0]) + L2 * cos(t12);
    rho[1] = L1 * sin(theta[0]) + L2 * sin(t12);
    rho[2] = t12;
}

void mock2r_rigid_jacobian(const mock2r_params *p, const double theta[2], double J[6])
{
    (void)p;
    double t12 = theta[0] + theta[1];
    J[0] = -L1 * sin(theta[0]) - L2 * sin(t12);
    J[1] = -L2 * sin(t12);
    J[2] = L1 * cos(theta[0]) + L2 * cos(t12);
    J[3] = L2 * cos(t12);
    J[4] = 1;
    J[5] = 1;
}

void mock2r_rigid_jacobian_dot(const mock2r_params *p, const double theta[2],
                               const double thetadot[2], double Jdot[6])
{
    (void)p;
    double t12 = theta[0] + theta[1], w12 = thetadot[0] + thetadot[1];
    Jdot[0] = -L1 * cos(theta[0]) * thetadot[0] - L2 * cos(t12) * w12;
    Jdot[1] = -L2 * cos(t12) * w12;
    Jdot[2] = -L1 * sin(theta[0]) * thetadot[0] - L2 * sin(t12) * w12;
    Jdot[3] = -L2 * sin(t12) * w12;
    Jdot[4] = 0;
    Jdot[5] = 0;
}

void mock2r_rigid_regressor(const mock2r_params *p, const double theta[2], const double thetadot[2],
                            const double v[2], const double a[2], double Y[20])
{
    double c2 = cos(theta[1]), s2 = sin(theta[1]);
    /* the Coriolis part per unit of b: row 1 thd2 v1 + (thd1 + thd2) v2, row 2 -thd1 v1 */
    double w1 = thetadot[1] * v[0] + (thetadot[0] + thetadot[1]) * v[1], w2 = -thetadot[0] * v[0];
    int i;
    (void)p;
    for (i = 0; i < 20; ++i) {
        Y[i] = 0;
    }
    Y[3] = a[0]; /* link1.Izz */
    Y[4] = a[0]; /* rotor1.I */
    Y[5] = L1 * L1 * a[0]; /* link2.m */
    Y[6] = L1 * c2 * (2 * a[0] + a[1]) - L1 * s2 * w1; /* link2.mx */
    Y[16] = L1 * c2 * a[0] - L1 * s2 * w2;
    Y[7] = -L1 * s2 * (2 * a[0] + a[1]) - L1 * c2 * w1; /* link2.my */
    Y[17] = -L1 * s2 * a[0] - L1 * c2 * w2;
    Y[8] = a[0] + a[1]; /* link2.Izz */
    Y[18] = a[0] + a[1];
    Y[19] = a[1]; /* rotor2.I */
}

void mock2r_rigid_regressor_product(const mock2r_params *p, const double theta[2],
                                    const double thetadot[2], const double v[2], const double a[2],
                                    const double alpha[10], double tau[2])
{
    double c2 = cos(theta[1]), s2 = sin(theta[1]);
    double k = L1 * (alpha[6] * c2 - alpha[7] * s2), b = -L1 * (alpha[6] * s2 + alpha[7] * c2);
    double M11 = alpha[3] + alpha[4] + alpha[8] + alpha[5] * L1 * L1 + 2 * k;
    double M12 = alpha[8] + k, M22 = alpha[8] + alpha[9];
    (void)p;
    tau[0] =
        M11 * a[0] + M12 * a[1] + b * thetadot[1] * v[0] + b * (thetadot[0] + thetadot[1]) * v[1];
    tau[1] = M12 * a[0] + M22 * a[1] - b * thetadot[0] * v[0];
}

void mock2r_tip_pose(const mock2r_params *p, const double q[2], double rho[3])
{
    mock2r_rigid_tip_pose(p, q, rho);
}

void mock2r_jacobians(const mock2r_params *p, const double q[2], double J_theta[6], double *J_e)
{
    (void)J_e;
    mock2r_rigid_jacobian(p, q, J_theta);
}

int mock2r_forward_dynamics(const mock2r_params *p, const double q[2], const double qd[2],
                            const double tau[2], double qdd[2])
{
    /* M qdd = tau - C qd: the rigid robot with the spec's parameters is the plant */
    const double zero[2] = { 0, 0 };
    double Ma[2], e0[2] = { 1, 0 }, e1[2] = { 0, 1 }, h[2], M[4], det;
    mock2r_rigid_regressor_product(p, q, qd, qd, zero, mock2r_param_values, h);
    mock2r_rigid_regressor_product(p, q, zero, zero, e0, mock2r_param_values, Ma);
    M[0] = Ma[0];
    M[2] = Ma[1];
    mock2r_rigid_regressor_product(p, q, zero, zero, e1, mock2r_param_values, Ma);
    M[1] = Ma[0];
    M[3] = Ma[1];
    det = M[0] * M[3] - M[1] * M[2];
    if (!(det > 0) || !isfinite(det)) {
        return 2;
    }
    qdd[0] = (M[3] * (tau[0] - h[0]) - M[1] * (tau[1] - h[1])) / det;
    qdd[1] = (M[0] * (tau[1] - h[1]) - M[2] * (tau[0] - h[0])) / det;
    return 0;
}

static const int mock2r_task_rows[MOCK2R_NT] = { 0, 1 };
/* the defaults of mock2r_control_default_params: a hand-picked PD (the tests set their own) */
static const flexarm_real mock2r_default_Kp[MOCK2R_NT * MOCK2R_NT] = { 100, 0, 0, 100 };
static const flexarm_real mock2r_default_Kd[MOCK2R_NT * MOCK2R_NT] = { 10, 0, 0, 10 };
static const flexarm_real mock2r_default_Lambda[MOCK2R_NT * MOCK2R_NT] = { 5, 0, 0, 5 };
static const flexarm_real mock2r_default_Kn[MOCK2R_NJ] = { 0, 0 };
#define MOCK2R_DEFAULT_MU 0
#define MOCK2R_DEFAULT_DT ((flexarm_real)0.005)
static const flexarm_ik_planar mock2r_ik_planar = { 0,           0, L1, 0,        L2,
                                                    0,           0, 0,  L1 * L1,  L2 * L2,
                                                    2 * L1 * L2, 0, 0,  1 + 1e-9, -1 - 1e-9 };

#define MOCK2R_IK FLEXARM_IK_PLANAR2
#define FLEXARM_ARM(name) mock2r_##name
#define FLEXARM_ARM_MACRO(name) MOCK2R_##name
#include "flexarm_control.c"
