/* Timing harness of one arm's emitted C: the model kernels and the controller step
   (bench/run.py, table "Emitted C call time").

   The arm comes in through bench_config.h, which bench/run.py writes into the arm's build folder
   beside the emitted code (compile with -I that folder). It defines

     BENCH_ARM         the arm's C prefix, e.g. canterbury_arm (functions and types: ARM(name))
     BENCH_ARM_UPPER   the prefix of the arm's macros, e.g. CANTERBURY_ARM (ARM_MACRO(name))
     BENCH_HEADER      the arm's control header, e.g. "canterbury_arm_control.h"
     BENCH_CALLS       calls per timing
     BENCH_SETS        sample states, a power of two; the calls go through them in turn
     BENCH_NQ, BENCH_NJ  the arm's coordinates and joints, as the sample states were sized
     bench_q[BENCH_SETS][BENCH_NQ], bench_qd[BENCH_SETS][BENCH_NQ], bench_theta[BENCH_SETS][BENCH_NJ]
                       the sample states (static const double)

   Prints one line "timing ns-per-call" per timing, for one repeat; run.py runs it repeatedly.
   By hand, with BUILD the folder of the emitted code and bench_config.h:
     cc -std=c99 -O2 -I BUILD bench/harness/emitted_kernels.c BUILD/NAME_model.c BUILD/NAME_control.c -lm
*/
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <time.h>

#include "bench_config.h"
#include BENCH_HEADER

/* ARM(mass_matrix) -> canterbury_arm_mass_matrix: the inner level pastes, the outer one lets
   the macro BENCH_ARM expand first */
#define PASTE_(prefix, name) prefix##_##name
#define PASTE(prefix, name) PASTE_(prefix, name)
#define ARM(name) PASTE(BENCH_ARM, name)
#define ARM_MACRO(name) PASTE(BENCH_ARM_UPPER, name)

#define ARM_NQ ARM_MACRO(NQ)
#define ARM_NJ ARM_MACRO(NJ)
#define ARM_NE1 ARM_MACRO(NE1)
#define ARM_NP ARM_MACRO(NP)
#define SETS BENCH_SETS

/* the sample states must be the arm's, and their index is taken modulo SETS by a mask */
#define BENCH_STATIC_ASSERT(name, condition) typedef char name[(condition) ? 1 : -1]
BENCH_STATIC_ASSERT(bench_config_matches_arm, BENCH_NQ == ARM_NQ && BENCH_NJ == ARM_NJ);
BENCH_STATIC_ASSERT(bench_sets_power_of_two, SETS > 0 && (SETS & (SETS - 1)) == 0);

static double now_ns(void) { struct timespec t; clock_gettime(CLOCK_MONOTONIC, &t); return t.tv_sec * 1e9 + t.tv_nsec; }
volatile double sink;
int main(void) {
    static double M[ARM_NQ * ARM_NQ], C[ARM_NQ * ARM_NQ], h[ARM_NQ], Jt[3 * ARM_NJ], Je[3 * ARM_NE1];
    static double Y[ARM_NJ * ARM_NP], qdd[ARM_NQ], tau[ARM_NJ];
    static ARM(measurement) meas[SETS];
    static ARM(desired) des[SETS];
    ARM(control_params) fixed, adaptive;
    ARM(control_state) sf, sa;
    static ARM(control_work) work;   /* the controllers' workspace: the calls never overlap */
    const ARM(params) *P = &ARM(params_default);   /* the runtime parameters: the spec's */
    long k, N = BENCH_CALLS;
    int s, i;
    for (s = 0; s < SETS; ++s) {
        double x[2 * ARM_NQ];
        for (i = 0; i < ARM_NQ; ++i) { x[i] = bench_q[s][i]; x[ARM_NQ + i] = bench_qd[s][i]; }
        ARM(measure_ideal)(x, &meas[s]);
        for (i = 0; i < 3; ++i) { des[s].rho[i] = meas[s].rho[i] + 0.001; des[s].rhodot[i] = 0.01; des[s].rhoddot[i] = 0.1; }
    }
    ARM(control_default_params)(&fixed);
    ARM(control_default_params)(&adaptive);
    adaptive.mode = ARM_MACRO(MODE_ADAPTIVE);
    for (i = 0; i < ARM_NP; ++i) { adaptive.adapt[i] = 1; adaptive.Gamma[i] = 1; }
    ARM(control_init)(&fixed, &sf, meas[0].theta);
    ARM(control_init)(&adaptive, &sa, meas[0].theta);
#define TIME(name, call) \
    { double t0 = now_ns(); \
        for (k = 0; k < N; ++k) { s = (int)(k & (SETS - 1)); call; } \
        printf("%s %.3f\n", name, (now_ns() - t0) / (double)N); }
    TIME("mass_matrix", (ARM(mass_matrix)(P, bench_q[s], M), sink = M[1]))
    TIME("bias", (ARM(bias)(P, bench_q[s], bench_qd[s], h), sink = h[0]))
    TIME("coriolis", (ARM(coriolis)(P, bench_q[s], bench_qd[s], C), sink = C[1]))
    TIME("jacobians", (ARM(jacobians)(P, bench_q[s], Jt, Je), sink = Jt[0]))
    TIME("rigid_regressor", (ARM(rigid_regressor)(P, bench_theta[s], bench_qd[s], bench_qd[(s + 1) & (SETS - 1)], bench_qd[(s + 2) & (SETS - 1)], Y), sink = Y[0]))
    TIME("forward_dynamics", (sink = ARM(forward_dynamics)(P, bench_q[s], bench_qd[s], bench_qd[(s + 3) & (SETS - 1)], qdd) + qdd[0]))
    TIME("control_step_fixed", (sink = ARM(control_step)(&fixed, &sf, &work, 0.0, &meas[s], &des[s], tau) + tau[0]))
    TIME("control_step_adaptive", (sink = ARM(control_step)(&adaptive, &sa, &work, 0.0, &meas[s], &des[s], tau) + tau[0]))
    return 0;
}
