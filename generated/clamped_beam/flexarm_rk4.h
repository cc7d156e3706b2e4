/* flexarm C runtime: fixed-step RK4 and DOP853, and the sampled-data closed loop (zero-order
   hold). */
#ifndef FLEXARM_RK4_H
#define FLEXARM_RK4_H

#include "flexarm_real.h"

/* xdot = f(t, x, u); returns FLEXARM_OK or an error code. */
typedef int (*flexarm_dynamics)(void *context, flexarm_real t, const flexarm_real *x,
                                const flexarm_real *u, flexarm_real *xdot);

/* One classical Runge-Kutta step of size h on x[n] in place, u held. work[5n] is caller-owned.
   On error x is left unchanged. */
static inline int flexarm_rk4_step(flexarm_dynamics f, void *context, flexarm_real t,
                                   flexarm_real h, int n, flexarm_real *x, const flexarm_real *u,
                                   flexarm_real *work)
{
    flexarm_real *k1 = work, *k2 = work + n, *k3 = work + 2 * n, *k4 = work + 3 * n;
    flexarm_real *xs = work + 4 * n;
    int i, status;
    if ((status = f(context, t, x, u, k1)) != FLEXARM_OK) {
        return status;
    }
    for (i = 0; i < n; ++i) {
        xs[i] = x[i] + h / 2 * k1[i];
    }
    if ((status = f(context, t + h / 2, xs, u, k2)) != FLEXARM_OK) {
        return status;
    }
    for (i = 0; i < n; ++i) {
        xs[i] = x[i] + h / 2 * k2[i];
    }
    if ((status = f(context, t + h / 2, xs, u, k3)) != FLEXARM_OK) {
        return status;
    }
    for (i = 0; i < n; ++i) {
        xs[i] = x[i] + h * k3[i];
    }
    if ((status = f(context, t + h, xs, u, k4)) != FLEXARM_OK) {
        return status;
    }
    for (i = 0; i < n; ++i) {
        x[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
    }
    return FLEXARM_OK;
}

/* The plant over one control period T with the input held (zero-order hold), in `substeps` RK4
   steps of T / substeps. */
static inline int flexarm_zoh_advance(flexarm_dynamics f, void *context, flexarm_real t,
                                      flexarm_real period, int substeps, int n, flexarm_real *x,
                                      const flexarm_real *u, flexarm_real *work)
{
    int k, status;
    flexarm_real h = period / (flexarm_real)substeps;
    if (substeps < 1) {
        return FLEXARM_ERR_BAD_ARGUMENT;
    }
    for (k = 0; k < substeps; ++k) {
        status = flexarm_rk4_step(f, context, t + (flexarm_real)k * h, h, n, x, u, work);
        if (status != FLEXARM_OK) {
            return status;
        }
    }
    return FLEXARM_OK;
}

/* The stages of Dormand and Prince's explicit Runge-Kutta method of order 8 (DOP853: Hairer,
   Norsett and Wanner, Solving Ordinary Differential Equations I, 2nd ed., 1993, section II.10)
   used as a fixed step, with its 8th-order weights: the coefficients of Hairer's dop853.f, as
   SciPy has them (scipy/integrate/_ivp/dop853_coefficients.py; tests/test_integrators.py
   compares the two). */
#define FLEXARM_DOP853_STAGES 12

/* One DOP853 step of size h on x[n] in place, u held: 12 evaluations of f. work[13n] is
   caller-owned. On error x is left unchanged. */
static inline int flexarm_dop853_step(flexarm_dynamics f, void *context, flexarm_real t,
                                      flexarm_real h, int n, flexarm_real *x, const flexarm_real *u,
                                      flexarm_real *work)
{
#define R(v) ((flexarm_real)(v))
    static const flexarm_real a[FLEXARM_DOP853_STAGES][FLEXARM_DOP853_STAGES] = {
        { 0 },
        { R(0.05260015195876773) },
        { R(0.0197250569845379), R(0.0591751709536137) },
        { R(0.02958758547680685), 0, R(0.08876275643042054) },
        { R(0.2413651341592667), 0, R(-0.8845494793282861), R(0.924834003261792) },
        { R(0.037037037037037035), 0, 0, R(0.17082860872947386), R(0.12546768756682242) },
        { R(0.037109375), 0, 0, R(0.17025221101954405), R(0.06021653898045596), R(-0.017578125) },
        { R(0.03709200011850479), 0, 0, R(0.17038392571223998), R(0.10726203044637328),
          R(-0.015319437748624402), R(0.008273789163814023) },
        { R(0.6241109587160757), 0, 0, R(-3.3608926294469414), R(-0.868219346841726),
          R(27.59209969944671), R(20.154067550477894), R(-43.48988418106996) },
        { R(0.47766253643826434), 0, 0, R(-2.4881146199716677), R(-0.590290826836843),
          R(21.230051448181193), R(15.279233632882423), R(-33.28821096898486),
          R(-0.020331201708508627) },
        { R(-0.9371424300859873), 0, 0, R(5.186372428844064), R(1.0914373489967295),
          R(-8.149787010746927), R(-18.52006565999696), R(22.739487099350505),
          R(2.4936055526796523), R(-3.0467644718982196) },
        { R(2.273310147516538), 0, 0, R(-10.53449546673725), R(-2.0008720582248625),
          R(-17.9589318631188), R(27.94888452941996), R(-2.8589982771350235), R(-8.87285693353063),
          R(12.360567175794303), R(0.6433927460157636) }
    };
    static const flexarm_real b[FLEXARM_DOP853_STAGES] = { R(0.054293734116568765),
                                                           0,
                                                           0,
                                                           0,
                                                           0,
                                                           R(4.450312892752409),
                                                           R(1.8915178993145003),
                                                           R(-5.801203960010585),
                                                           R(0.3111643669578199),
                                                           R(-0.1521609496625161),
                                                           R(0.20136540080403034),
                                                           R(0.04471061572777259) };
#undef R
    flexarm_real *xs = work + FLEXARM_DOP853_STAGES * n;
    int stage, j, i, status;
    for (stage = 0; stage < FLEXARM_DOP853_STAGES; ++stage) {
        flexarm_real c = 0;
        for (i = 0; i < n; ++i) {
            flexarm_real s = 0;
            for (j = 0; j < stage; ++j) {
                if (a[stage][j] != 0) {
                    s += a[stage][j] * work[j * n + i];
                }
            }
            xs[i] = x[i] + h * s;
        }
        for (j = 0; j < stage; ++j) {
            c += a[stage][j];
        }
        if ((status = f(context, t + c * h, xs, u, work + stage * n)) != FLEXARM_OK) {
            return status;
        }
    }
    for (i = 0; i < n; ++i) {
        flexarm_real s = 0;
        for (j = 0; j < FLEXARM_DOP853_STAGES; ++j) {
            if (b[j] != 0) {
                s += b[j] * work[j * n + i];
            }
        }
        x[i] += h * s;
    }
    return FLEXARM_OK;
}

/* The plant's integrators: flexarm_zoh_advance_by's `method`. */
#define FLEXARM_RK4 0
#define FLEXARM_DOP853 1
/* The work memory a method needs for a state of n: RK4 5n, DOP853 13n. */
#define FLEXARM_INTEGRATOR_WORK(n) (13 * (n))

/* The plant over one control period with the input held (zero-order hold), in `substeps` steps
   of period / substeps of `method` (FLEXARM_RK4 or FLEXARM_DOP853); work[FLEXARM_INTEGRATOR_WORK(n)]. */
static inline int flexarm_zoh_advance_by(int method, flexarm_dynamics f, void *context,
                                         flexarm_real t, flexarm_real period, int substeps, int n,
                                         flexarm_real *x, const flexarm_real *u, flexarm_real *work)
{
    int k, status;
    flexarm_real h = period / (flexarm_real)substeps;
    if (substeps < 1 || (method != FLEXARM_RK4 && method != FLEXARM_DOP853)) {
        return FLEXARM_ERR_BAD_ARGUMENT;
    }
    for (k = 0; k < substeps; ++k) {
        flexarm_real tk = t + (flexarm_real)k * h;
        status = method == FLEXARM_RK4 ? flexarm_rk4_step(f, context, tk, h, n, x, u, work)
                                       : flexarm_dop853_step(f, context, tk, h, n, x, u, work);
        if (status != FLEXARM_OK) {
            return status;
        }
    }
    return FLEXARM_OK;
}

/* u = controller(t, x) at the sample instants; returns FLEXARM_OK or an error code. The
   controller reads whatever it measures from the plant state x. */
typedef int (*flexarm_controller)(void *context, flexarm_real t, const flexarm_real *x,
                                  flexarm_real *u);

/* Sampled-data closed loop: n_periods control periods from t0, the controller at its rate, its
   output held while the plant is integrated at the finer step. x[nx] and u[nu] are updated in
   place (u holds the last input); work[5 nx]. Stops at the first error and returns it. */
static inline int flexarm_closed_loop(flexarm_dynamics plant, void *plant_context,
                                      flexarm_controller controller, void *controller_context,
                                      int nx, flexarm_real t0, flexarm_real period, int substeps,
                                      int n_periods, flexarm_real *x, flexarm_real *u,
                                      flexarm_real *work)
{
    int k, status;
    for (k = 0; k < n_periods; ++k) {
        flexarm_real t = t0 + (flexarm_real)k * period;
        if ((status = controller(controller_context, t, x, u)) != FLEXARM_OK) {
            return status;
        }
        if ((status =
                 flexarm_zoh_advance(plant, plant_context, t, period, substeps, nx, x, u, work))
            != FLEXARM_OK) {
            return status;
        }
    }
    return FLEXARM_OK;
}

#endif
