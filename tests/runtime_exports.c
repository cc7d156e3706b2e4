/* Exports of the header-only runtime, for the tests to call through ctypes. */
#include "flexarm_filter.h"
#include "flexarm_linalg.h"
#include "flexarm_rk4.h"
#include "flexarm_trajectory.h"

int rt_butter2_design(flexarm_real fc, flexarm_real fs, flexarm_real coefficients[5])
{
    flexarm_butter2 f;
    int status = flexarm_butter2_design(fc, fs, &f);
    coefficients[0] = f.b0;
    coefficients[1] = f.b1;
    coefficients[2] = f.b2;
    coefficients[3] = f.a1;
    coefficients[4] = f.a2;
    return status;
}

/* the filtered rates of a sampled signal x[n] */
int rt_rates(flexarm_real fc, flexarm_real fs, int n, const flexarm_real *x, flexarm_real *rate)
{
    flexarm_butter2 f;
    flexarm_rate_filter s = {0, 0, 0, 0};
    int i, status = flexarm_butter2_design(fc, fs, &f);
    for (i = 0; i < n; ++i) {
        rate[i] = flexarm_rate_step(&f, &s, x[i], 1 / fs);
    }
    return status;
}

static int oscillator(void *context, flexarm_real t, const flexarm_real *x, const flexarm_real *u,
                      flexarm_real *xdot)
{
    flexarm_real w = *(const flexarm_real *)context;
    (void)t;
    xdot[0] = x[1];
    xdot[1] = -w * w * x[0] + u[0];
    return FLEXARM_OK;
}

/* x'' = -w^2 x + u held, from x(0) = x0, over T in n RK4 steps */
int rt_rk4_oscillator(flexarm_real w, flexarm_real u, flexarm_real T, int n, flexarm_real x[2])
{
    flexarm_real work[10];
    return flexarm_zoh_advance(oscillator, &w, 0, T, n, 2, x, &u, work);
}

int rt_solve(int n, flexarm_real *A, const flexarm_real *b, flexarm_real *x, flexarm_real *xt,
             flexarm_real rcond_min)
{
    int perm[16];
    flexarm_real work[16];
    int status = flexarm_lu(n, A, perm, rcond_min);
    if (status == FLEXARM_OK) {
        flexarm_lu_solve(n, A, perm, b, x, work);
        flexarm_lu_solve_transposed(n, A, perm, b, xt, work);
    }
    return status;
}

void rt_back_and_forth(flexarm_real t, flexarm_real T_move, flexarm_real T_rest, int moves,
                       flexarm_real out[3])
{
    flexarm_back_and_forth(t, T_move, T_rest, moves, &out[0], &out[1], &out[2]);
}
