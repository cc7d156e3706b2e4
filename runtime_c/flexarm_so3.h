/* flexarm C runtime: rotations of a spatial arm's task (rotation matrices row-major, 3 x 3) and
   the end-effector transforms T = [R p; 0 0 0 1] (row-major, 4 x 4) the model emits. The task's
   orientation coordinates are rotation vectors w (R = exp([w]x), |w| <= pi). */
#ifndef FLEXARM_SO3_H
#define FLEXARM_SO3_H

#include "flexarm_real.h"

/* below this angle (rad) sin(t)/t and (1 - cos t)/t^2 come from their series: exact to rounding
   in double and single precision alike */
#define FLEXARM_SO3_SMALL ((flexarm_real)1e-4)

/* C = A B of 3 x 3 matrices; C may not alias A or B. */
static inline void flexarm_so3_mul(const flexarm_real A[9], const flexarm_real B[9],
                                   flexarm_real C[9])
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            C[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
        }
    }
}

/* C = A B^T of 3 x 3 matrices; C may not alias A or B. */
static inline void flexarm_so3_mul_transposed(const flexarm_real A[9], const flexarm_real B[9],
                                              flexarm_real C[9])
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            C[3 * i + j] =
                A[3 * i] * B[3 * j] + A[3 * i + 1] * B[3 * j + 1] + A[3 * i + 2] * B[3 * j + 2];
        }
    }
}

/* C = A^T B of 3 x 3 matrices; C may not alias A or B. */
static inline void flexarm_so3_transposed_mul(const flexarm_real A[9], const flexarm_real B[9],
                                              flexarm_real C[9])
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            C[3 * i + j] = A[i] * B[j] + A[3 + i] * B[3 + j] + A[6 + i] * B[6 + j];
        }
    }
}

/* y = R x */
static inline void flexarm_so3_apply(const flexarm_real R[9], const flexarm_real x[3],
                                     flexarm_real y[3])
{
    int i;
    for (i = 0; i < 3; ++i) {
        y[i] = R[3 * i] * x[0] + R[3 * i + 1] * x[1] + R[3 * i + 2] * x[2];
    }
}

/* R = exp([w]x) by Rodrigues' formula. */
static inline void flexarm_so3_exp(const flexarm_real w[3], flexarm_real R[9])
{
    flexarm_real t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2], t = FLEXARM_SQRT(t2), a, b;
    if (t < FLEXARM_SO3_SMALL) {
        a = 1 - t2 / 6;
        b = (flexarm_real)0.5 - t2 / 24;
    } else {
        a = FLEXARM_SIN(t) / t;
        b = (1 - FLEXARM_COS(t)) / t2;
    }
    R[0] = 1 - b * (w[1] * w[1] + w[2] * w[2]);
    R[4] = 1 - b * (w[0] * w[0] + w[2] * w[2]);
    R[8] = 1 - b * (w[0] * w[0] + w[1] * w[1]);
    R[1] = b * w[0] * w[1] - a * w[2];
    R[3] = b * w[0] * w[1] + a * w[2];
    R[2] = b * w[0] * w[2] + a * w[1];
    R[6] = b * w[0] * w[2] - a * w[1];
    R[5] = b * w[1] * w[2] - a * w[0];
    R[7] = b * w[1] * w[2] + a * w[0];
}

/* w = log(R), |w| in [0, pi]: the angle from atan2(|vee(R - R^T)| / 2, (tr R - 1) / 2), which
   keeps its precision at every angle; near pi, where the antisymmetric part vanishes, the axis
   comes from the symmetric part (R + R^T) / 2 - cos(t) I = (1 - cos t) n n^T. */
static inline void flexarm_so3_log(const flexarm_real R[9], flexarm_real w[3])
{
    flexarm_real v[3], s, c, t, scale;
    v[0] = (R[7] - R[5]) / 2;
    v[1] = (R[2] - R[6]) / 2;
    v[2] = (R[3] - R[1]) / 2;
    s = FLEXARM_SQRT(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    c = (R[0] + R[4] + R[8] - 1) / 2;
    t = FLEXARM_ATAN2(s, c);
    if (c > (flexarm_real)-0.5) { /* t < 2 pi / 3: v / s is a well-conditioned axis */
        scale = (s < FLEXARM_SO3_SMALL) ? 1 + s * s / 6 : t / s;
        w[0] = scale * v[0];
        w[1] = scale * v[1];
        w[2] = scale * v[2];
    } else {
        flexarm_real n[3], d[3], one_c = 1 - c, dot;
        int i, k = 0;
        for (i = 0; i < 3; ++i) {
            d[i] = R[4 * i] - c;
            if (d[i] > d[k]) {
                k = i;
            }
        }
        n[k] = FLEXARM_SQRT(d[k] / one_c);
        for (i = 0; i < 3; ++i) {
            if (i != k) {
                n[i] = (R[3 * i + k] + R[3 * k + i]) / (2 * one_c * n[k]);
            }
        }
        dot = n[0] * v[0] + n[1] * v[1] + n[2] * v[2];
        scale = (dot < 0) ? -t : t; /* the axis's sign from the antisymmetric part */
        w[0] = scale * n[0];
        w[1] = scale * n[1];
        w[2] = scale * n[2];
    }
}

/* The rotation of a transform T (4 x 4 row-major) as a 3 x 3 matrix, and its position. */
static inline void flexarm_transform_split(const flexarm_real T[16], flexarm_real R[9],
                                           flexarm_real p[3])
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            R[3 * i + j] = T[4 * i + j];
        }
        p[i] = T[4 * i + 3];
    }
}

/* T = [R p; 0 0 0 1] */
static inline void flexarm_transform_join(const flexarm_real R[9], const flexarm_real p[3],
                                          flexarm_real T[16])
{
    int i, j;
    for (i = 0; i < 3; ++i) {
        for (j = 0; j < 3; ++j) {
            T[4 * i + j] = R[3 * i + j];
        }
        T[4 * i + 3] = p[i];
        T[12 + i] = 0;
    }
    T[15] = 1;
}

/* The error of pose a against pose b in task coordinates: (p_a - p_b, log(R_a R_b^T)), the
   rotation that takes b's orientation to a's, in the base frame. */
static inline void flexarm_transform_error(const flexarm_real a[16], const flexarm_real b[16],
                                           flexarm_real e[6])
{
    flexarm_real Ra[9], Rb[9], pa[3], pb[3], E[9];
    int i;
    flexarm_transform_split(a, Ra, pa);
    flexarm_transform_split(b, Rb, pb);
    for (i = 0; i < 3; ++i) {
        e[i] = pa[i] - pb[i];
    }
    flexarm_so3_mul_transposed(Ra, Rb, E);
    flexarm_so3_log(E, e + 3);
}

/* The pose as six task coordinates (p, log R), the columns a simulation log holds. */
static inline void flexarm_transform_coordinates(const flexarm_real T[16], flexarm_real c[6])
{
    flexarm_real R[9];
    flexarm_transform_split(T, R, c);
    flexarm_so3_log(R, c + 3);
}

#endif
