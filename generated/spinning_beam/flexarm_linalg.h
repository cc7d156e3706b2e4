/* flexarm C runtime: small dense linear algebra on caller-owned, row-major arrays. */
#ifndef FLEXARM_LINALG_H
#define FLEXARM_LINALG_H

#include "flexarm_real.h"

/* In-place LU factorisation with partial pivoting of the n x n matrix A (row-major); perm[n]
   receives the row order. Returns FLEXARM_ERR_SINGULAR when the smallest pivot is below
   rcond_min times the largest (a cheap reciprocal-condition estimate), else FLEXARM_OK. */
static inline int flexarm_lu(int n, flexarm_real *A, int *perm, flexarm_real rcond_min)
{
    int i, j, k;
    flexarm_real pmax = 0, pmin = 0;
    for (i = 0; i < n; ++i) {
        perm[i] = i;
    }
    for (k = 0; k < n; ++k) {
        int p = k;
        flexarm_real best = FLEXARM_FABS(A[k * n + k]);
        for (i = k + 1; i < n; ++i) {
            flexarm_real v = FLEXARM_FABS(A[i * n + k]);
            if (v > best) {
                best = v;
                p = i;
            }
        }
        if (p != k) {
            int t = perm[k];
            perm[k] = perm[p];
            perm[p] = t;
            for (j = 0; j < n; ++j) {
                flexarm_real s = A[k * n + j];
                A[k * n + j] = A[p * n + j];
                A[p * n + j] = s;
            }
        }
        if (k == 0 || best > pmax) {
            pmax = best;
        }
        if (k == 0 || best < pmin) {
            pmin = best;
        }
        if (!(best > 0) || !isfinite(best)) {
            return FLEXARM_ERR_SINGULAR;
        }
        for (i = k + 1; i < n; ++i) {
            flexarm_real f = A[i * n + k] / A[k * n + k];
            A[i * n + k] = f;
            for (j = k + 1; j < n; ++j) {
                A[i * n + j] -= f * A[k * n + j];
            }
        }
    }
    return (pmin < rcond_min * pmax) ? FLEXARM_ERR_SINGULAR : FLEXARM_OK;
}

/* x = A^-1 b from the factors of flexarm_lu (x may alias b). */
static inline void flexarm_lu_solve(int n, const flexarm_real *LU, const int *perm,
                                    const flexarm_real *b, flexarm_real *x, flexarm_real *work)
{
    int i, j;
    for (i = 0; i < n; ++i) {
        flexarm_real s = b[perm[i]];
        for (j = 0; j < i; ++j) {
            s -= LU[i * n + j] * work[j];
        }
        work[i] = s;
    }
    for (i = n - 1; i >= 0; --i) {
        flexarm_real s = work[i];
        for (j = i + 1; j < n; ++j) {
            s -= LU[i * n + j] * x[j];
        }
        x[i] = s / LU[i * n + i];
    }
}

/* x = A^-T b from the factors of flexarm_lu: A^T = U^T L^T P, so solve U^T z = b, L^T y = z,
   then x = P^T y. */
static inline void flexarm_lu_solve_transposed(int n, const flexarm_real *LU, const int *perm,
                                               const flexarm_real *b, flexarm_real *x,
                                               flexarm_real *work)
{
    int i, j;
    for (i = 0; i < n; ++i) {
        flexarm_real s = b[i];
        for (j = 0; j < i; ++j) {
            s -= LU[j * n + i] * work[j];
        }
        work[i] = s / LU[i * n + i];
    }
    for (i = n - 1; i >= 0; --i) {
        flexarm_real s = work[i];
        for (j = i + 1; j < n; ++j) {
            s -= LU[j * n + i] * work[j];
        }
        work[i] = s;
    }
    for (i = 0; i < n; ++i) {
        x[perm[i]] = work[i];
    }
}

/* y = A x for an m x n row-major A. */
static inline void flexarm_matvec(int m, int n, const flexarm_real *A, const flexarm_real *x,
                                  flexarm_real *y)
{
    int i, j;
    for (i = 0; i < m; ++i) {
        flexarm_real s = 0;
        for (j = 0; j < n; ++j) {
            s += A[i * n + j] * x[j];
        }
        y[i] = s;
    }
}

/* y = A^T x for an m x n row-major A. */
static inline void flexarm_matvec_transposed(int m, int n, const flexarm_real *A,
                                             const flexarm_real *x, flexarm_real *y)
{
    int i, j;
    for (j = 0; j < n; ++j) {
        flexarm_real s = 0;
        for (i = 0; i < m; ++i) {
            s += A[i * n + j] * x[i];
        }
        y[j] = s;
    }
}

#endif
