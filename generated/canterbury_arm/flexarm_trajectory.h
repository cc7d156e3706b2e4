/* flexarm C runtime: the quintic rest-to-rest profile of eqs. 52 and 54, its back-and-forth
   schedule with rests between reversals (the paper's adaptive experiment), and that schedule
   through an input shaper's impulses. */
#ifndef FLEXARM_TRAJECTORY_H
#define FLEXARM_TRAJECTORY_H

#include "flexarm_real.h"

/* impulses of a trajectory's input shaper at most: three modes of three impulses */
#define FLEXARM_SHAPER_MAX_IMPULSES 27

/* s = 10 r^3 - 15 r^4 + 6 r^5 with r = t / T clamped to [0, 1], and ds/dt, d2s/dt2. */
static inline void flexarm_quintic(flexarm_real t, flexarm_real T, flexarm_real *s,
                                   flexarm_real *sd, flexarm_real *sdd)
{
    flexarm_real r = t / T;
    if (!(r > 0)) {
        *s = 0;
        *sd = 0;
        *sdd = 0;
        return;
    }
    if (r >= 1) {
        *s = 1;
        *sd = 0;
        *sdd = 0;
        return;
    }
    *s = r * r * r * (10 + r * (-15 + 6 * r));
    *sd = r * r * (30 + r * (-60 + 30 * r)) / T;
    *sdd = r * (60 + r * (-180 + 120 * r)) / (T * T);
}

/* The blend lam in [0, 1] from end A (0) to end B (1): move k (k = 0, 1, ...) starts at
   k (T_move + T_rest), odd moves run back from B to A, and after n_moves the last end holds. */
static inline void flexarm_back_and_forth(flexarm_real t, flexarm_real T_move, flexarm_real T_rest,
                                          int n_moves, flexarm_real *lam, flexarm_real *lamd,
                                          flexarm_real *lamdd)
{
    flexarm_real period = T_move + T_rest, s, sd, sdd;
    flexarm_real moves_done = (t > 0) ? FLEXARM_FLOOR(t / period) : 0;
    int k;
    if (!(moves_done < (flexarm_real)n_moves)) { /* also keeps the int conversion in range */
        *lam = (n_moves % 2 == 1) ? 1 : 0;
        *lamd = 0;
        *lamdd = 0;
        return;
    }
    k = (int)moves_done;
    flexarm_quintic(t - (flexarm_real)k * period, T_move, &s, &sd, &sdd);
    if (k % 2 == 0) {
        *lam = s;
        *lamd = sd;
        *lamdd = sdd;
    } else {
        *lam = 1 - s;
        *lamd = -sd;
        *lamdd = -sdd;
    }
}

/* The blend of flexarm_back_and_forth convolved with an input shaper's n impulses, amplitudes A
   at times T (s): lam_s(t) = sum_i A_i lam(t - T_i), and its rates the same way (the impulses
   in their given order, so that the sums are the Python twin's). n = 0: the blend itself. */
static inline void flexarm_shaped_back_and_forth(flexarm_real t, flexarm_real T_move,
                                                 flexarm_real T_rest, int n_moves, int n,
                                                 const flexarm_real *A, const flexarm_real *T,
                                                 flexarm_real *lam, flexarm_real *lamd,
                                                 flexarm_real *lamdd)
{
    flexarm_real s, sd, sdd;
    int i;
    if (n == 0) {
        flexarm_back_and_forth(t, T_move, T_rest, n_moves, lam, lamd, lamdd);
        return;
    }
    *lam = 0;
    *lamd = 0;
    *lamdd = 0;
    for (i = 0; i < n; ++i) {
        flexarm_back_and_forth(t - T[i], T_move, T_rest, n_moves, &s, &sd, &sdd);
        *lam += A[i] * s;
        *lamd += A[i] * sd;
        *lamdd += A[i] * sdd;
    }
}

/* 1 when n impulses (A at T) are a shaper: 0 <= n <= max, every value finite, the times from 0
   on and in order, the amplitudes summing to 1 (to 1e-6, a float build's rounding). */
static inline int flexarm_shaper_valid(int n, int max, const flexarm_real *A, const flexarm_real *T)
{
    flexarm_real sum = 0;
    int i;
    if (n < 0 || n > max) {
        return 0;
    }
    for (i = 0; i < n; ++i) {
        if (!isfinite(A[i]) || !isfinite(T[i]) || !(T[i] >= (i > 0 ? T[i - 1] : 0))) {
            return 0;
        }
        sum += A[i];
    }
    return n == 0 || FLEXARM_FABS(sum - 1) <= (flexarm_real)1e-6;
}

#endif
