/* flexarm's emitted C kernels against CasADi's own C code generator on the same SX functions
   (bench/casadi_peer.py): M(p, q), h(p, q, qd) and the forward dynamics qdd(p, q, qd, tau).

   The arm comes in through bench_config.h, which bench/casadi_peer.py writes into the arm's
   build folder beside the emitted code and CasADi's casadi_peer.c/.h (compile with -I that
   folder). It defines

     BENCH_ARM, BENCH_ARM_UPPER  the arm's C prefix and its macros' prefix
     BENCH_HEADER                the arm's model header, e.g. "canterbury_arm_model.h"
     BENCH_CALLS_M, BENCH_CALLS_H, BENCH_CALLS_FD   calls per timing of each pair
     BENCH_SETS                  sample states, a power of two; the calls go through them in turn
     BENCH_NQ, BENCH_NJ, BENCH_NR  the arm's coordinates, joints and runtime parameter values
     BENCH_TOLERANCE             the largest relative difference accepted by the check
     BENCH_FILL_PARAMS(P, v)     sets the members of the NAME_params P from the flat runtime
                                 vector v (CasADi's input p, in NAME_params' order)
     bench_p[]                   the runtime parameters (the spec's values)
     bench_q[BENCH_SETS][BENCH_NQ], bench_qd[BENCH_SETS][BENCH_NQ], bench_tau[BENCH_SETS][BENCH_NJ]
                                 the sample states (static const double)
     BENCH_NNZ_M, BENCH_NNZ_H, BENCH_NNZ_FD, bench_nz_M[], bench_nz_h[], bench_nz_FD[]
                                 the structural nonzeros of CasADi's outputs (column-compressed)
                                 and the row-major index of each in flexarm's dense output

   CasADi's generated functions are ca_M, ca_h and ca_FD (f(arg, res, iw, w, mem)); their work
   arrays are sized by ca_*_work and allocated once, outside the timings.

   `harness check` compares the two on every sample state, prints "kernel max-relative-difference"
   lines and exits (1, with a message on stderr, if a difference exceeds BENCH_TOLERANCE: the
   relative difference of an output is max |flexarm - CasADi| / max |flexarm| over its entries).
   `harness` checks the same way (silently, exiting 1 on a mismatch) and then prints one line
   "timing ns-per-call" per timing (the thread's CPU time), for one round: each flexarm kernel
   right before its peer.
*/
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "bench_config.h"
#include BENCH_HEADER
#include "casadi_peer.h"

/* ARM(mass_matrix) -> canterbury_arm_mass_matrix: the inner level pastes, the outer one lets
   the macro BENCH_ARM expand first */
#define PASTE_(prefix, name) prefix##_##name
#define PASTE(prefix, name) PASTE_(prefix, name)
#define ARM(name) PASTE(BENCH_ARM, name)
#define ARM_MACRO(name) PASTE(BENCH_ARM_UPPER, name)
#define STRING_(x) #x
#define STRING(x) STRING_(x)
#define ARM_NAME STRING(BENCH_ARM)

#define NQ ARM_MACRO(NQ)
#define NJ ARM_MACRO(NJ)
#define SETS BENCH_SETS

#define BENCH_STATIC_ASSERT(name, condition) typedef char name[(condition) ? 1 : -1]
BENCH_STATIC_ASSERT(bench_config_matches_arm, BENCH_NQ == NQ && BENCH_NJ == NJ && BENCH_NR == ARM_MACRO(NR));
BENCH_STATIC_ASSERT(bench_sets_power_of_two, SETS > 0 && (SETS & (SETS - 1)) == 0);

/* the thread's CPU time, not the wall clock: on a shared machine the time the harness spends
   descheduled would fall on whichever kernel happened to be running */
static double now_ns(void) { struct timespec t; clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t); return t.tv_sec * 1e9 + t.tv_nsec; }
volatile double sink;

/* one CasADi function's work arrays, sized by its _work and allocated once */
typedef struct { const casadi_real **arg; casadi_real **res; casadi_int *iw; casadi_real *w; int mem; } peer_work;

static void *allocate(casadi_int n, size_t size) {
    void *p = calloc(n > 0 ? (size_t)n : 1, size);
    if (!p) { fprintf(stderr, "casadi_peer: out of memory\n"); exit(1); }
    return p;
}

#define PEER_WORK(f, work) do { \
        casadi_int sz_arg, sz_res, sz_iw, sz_w; \
        if (f##_work(&sz_arg, &sz_res, &sz_iw, &sz_w)) { fprintf(stderr, #f "_work failed\n"); exit(1); } \
        (work).arg = allocate(sz_arg, sizeof *(work).arg); (work).res = allocate(sz_res, sizeof *(work).res); \
        (work).iw = allocate(sz_iw, sizeof *(work).iw); (work).w = allocate(sz_w, sizeof *(work).w); \
        (work).mem = f##_checkout(); \
    } while (0)

/* CasADi's nonzeros `nz` scattered into the dense `dense` of `size` entries */
static void scatter(const double *nz, const int *index, int nnz, double *dense, int size) {
    int k;
    memset(dense, 0, (size_t)size * sizeof *dense);
    for (k = 0; k < nnz; ++k) dense[index[k]] = nz[k];
}

/* max |a - b| / max |a| (max |a - b| if a is all zero) */
static double relative_difference(const double *a, const double *b, int size) {
    double diff = 0, scale = 0;
    int i;
    for (i = 0; i < size; ++i) {
        double d = fabs(a[i] - b[i]);
        if (!(d <= diff)) diff = d;   /* NaN propagates */
        if (fabs(a[i]) > scale) scale = fabs(a[i]);
    }
    return diff / (scale > 0 ? scale : 1.0);
}

int main(int argc, char **argv) {
    static double M[NQ * NQ], h[NQ], qdd[NQ];
    static double caM[NQ * NQ + 1], cah[NQ + 1], caqdd[NQ + 1], dense[NQ * NQ];
    ARM(params) params;
    const ARM(params) *P = &params;
    peer_work wM, wh, wFD;
    double worst[3] = {0, 0, 0};
    static const char *const kernel[3] = {"mass_matrix", "bias", "forward_dynamics"};
    int checking = argc > 1 && strcmp(argv[1], "check") == 0;
    long k;
    int s, i;

    BENCH_FILL_PARAMS(params, bench_p);   /* flexarm's and CasADi's runtime parameters alike */
    PEER_WORK(ca_M, wM);
    PEER_WORK(ca_h, wh);
    PEER_WORK(ca_FD, wFD);
    wM.arg[0] = wh.arg[0] = wFD.arg[0] = bench_p;
    wM.res[0] = caM;
    wh.res[0] = cah;
    wFD.res[0] = caqdd;

    /* the check, on every sample state */
    for (s = 0; s < SETS; ++s) {
        double d;
        int status;
        ARM(mass_matrix)(P, bench_q[s], M);
        wM.arg[1] = bench_q[s];
        if (ca_M(wM.arg, wM.res, wM.iw, wM.w, wM.mem)) { fprintf(stderr, "ca_M failed\n"); return 1; }
        scatter(caM, bench_nz_M, BENCH_NNZ_M, dense, NQ * NQ);
        d = relative_difference(M, dense, NQ * NQ);
        if (!(d <= worst[0])) worst[0] = d;

        ARM(bias)(P, bench_q[s], bench_qd[s], h);
        wh.arg[1] = bench_q[s]; wh.arg[2] = bench_qd[s];
        if (ca_h(wh.arg, wh.res, wh.iw, wh.w, wh.mem)) { fprintf(stderr, "ca_h failed\n"); return 1; }
        scatter(cah, bench_nz_h, BENCH_NNZ_H, dense, NQ);
        d = relative_difference(h, dense, NQ);
        if (!(d <= worst[1])) worst[1] = d;

        status = ARM(forward_dynamics)(P, bench_q[s], bench_qd[s], bench_tau[s], qdd);
        if (status != ARM_MACRO(OK)) {
            fprintf(stderr, "%s_forward_dynamics returned %d on sample state %d\n", ARM_NAME, status, s);
            return 1;
        }
        wFD.arg[1] = bench_q[s]; wFD.arg[2] = bench_qd[s]; wFD.arg[3] = bench_tau[s];
        if (ca_FD(wFD.arg, wFD.res, wFD.iw, wFD.w, wFD.mem)) { fprintf(stderr, "ca_FD failed\n"); return 1; }
        scatter(caqdd, bench_nz_FD, BENCH_NNZ_FD, dense, NQ);
        d = relative_difference(qdd, dense, NQ);
        if (!(d <= worst[2])) worst[2] = d;
    }
    for (i = 0; i < 3; ++i) {
        if (!(worst[i] < BENCH_TOLERANCE)) {
            fprintf(stderr, "%s %s: flexarm and CasADi differ by %.3e relative (tolerance %.0e) "
                    "over the %d sample states\n", ARM_NAME, kernel[i], worst[i], BENCH_TOLERANCE, SETS);
            return 1;
        }
        if (checking) printf("%s %.3e\n", kernel[i], worst[i]);
    }
    if (checking) return 0;

#define TIME(name, calls, call) \
    { long N = (calls); double t0 = now_ns(); \
        for (k = 0; k < N; ++k) { s = (int)(k & (SETS - 1)); call; } \
        printf("%s %.3f\n", name, (now_ns() - t0) / (double)N); }
    TIME("flexarm_mass_matrix", BENCH_CALLS_M, (ARM(mass_matrix)(P, bench_q[s], M), sink = M[1]))
    TIME("casadi_M", BENCH_CALLS_M, (wM.arg[1] = bench_q[s], ca_M(wM.arg, wM.res, wM.iw, wM.w, wM.mem), sink = caM[0]))
    TIME("flexarm_bias", BENCH_CALLS_H, (ARM(bias)(P, bench_q[s], bench_qd[s], h), sink = h[0]))
    TIME("casadi_h", BENCH_CALLS_H, (wh.arg[1] = bench_q[s], wh.arg[2] = bench_qd[s],
                                     ca_h(wh.arg, wh.res, wh.iw, wh.w, wh.mem), sink = cah[0]))
    TIME("flexarm_forward_dynamics", BENCH_CALLS_FD,
         (sink = ARM(forward_dynamics)(P, bench_q[s], bench_qd[s], bench_tau[s], qdd) + qdd[0]))
    TIME("casadi_FD", BENCH_CALLS_FD, (wFD.arg[1] = bench_q[s], wFD.arg[2] = bench_qd[s], wFD.arg[3] = bench_tau[s],
                                       sink = ca_FD(wFD.arg, wFD.res, wFD.iw, wFD.w, wFD.mem) + caqdd[0]))
    return 0;
}
