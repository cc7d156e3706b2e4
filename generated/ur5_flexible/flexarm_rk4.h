/* flexarm C runtime: fixed-step RK4 and the sampled-data closed loop (zero-order hold). */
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
