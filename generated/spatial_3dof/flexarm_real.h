/* flexarm C runtime: the real type and its math functions.
   The runtime is header-only (static inline), so each file that includes it decides the real
   type (below) and no build configuration is needed. No state, no allocation, no printf, no
   exit. */
#ifndef FLEXARM_REAL_H
#define FLEXARM_REAL_H

#include <math.h>

/* Single precision when FLEXARM_SINGLE is defined (the emitted NAME_control.h of a
   `--real float` build defines it), double otherwise. */
#ifdef FLEXARM_SINGLE
typedef float flexarm_real;
#define FLEXARM_SQRT sqrtf
#define FLEXARM_FABS fabsf
#define FLEXARM_FLOOR floorf
#define FLEXARM_SIN sinf
#define FLEXARM_COS cosf
#define FLEXARM_ATAN2 atan2f
#define FLEXARM_ACOS acosf
#define FLEXARM_TAN tanf
#else
typedef double flexarm_real;
#define FLEXARM_SQRT sqrt
#define FLEXARM_FABS fabs
#define FLEXARM_FLOOR floor
#define FLEXARM_SIN sin
#define FLEXARM_COS cos
#define FLEXARM_ATAN2 atan2
#define FLEXARM_ACOS acos
#define FLEXARM_TAN tan
#endif

#define FLEXARM_PI ((flexarm_real)3.14159265358979323846)

/* Status codes of the runtime: 8-10, apart from the emitted model's (1-3) and the controllers'
   (17-23), so that every code of an arm means one thing (NAME_status_string). */
#define FLEXARM_OK 0
#define FLEXARM_ERR_NONFINITE 8
#define FLEXARM_ERR_SINGULAR 9
#define FLEXARM_ERR_BAD_ARGUMENT 10

static inline int flexarm_all_finite(const flexarm_real *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

/* 1 if every x[i] is 0 (a gain that is switched off), else 0 */
static inline int flexarm_all_zero(const flexarm_real *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (x[i] != 0) {
            return 0;
        }
    }
    return 1;
}

/* 1 if every x[i] is finite and > 0 (the pivots of a positive definite matrix), else 0 */
static inline int flexarm_all_positive(const flexarm_real *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!(x[i] > 0) || !isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

/* x[0..n) = 0 */
static inline void flexarm_zero(flexarm_real *x, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        x[i] = 0;
    }
}

/* angle - reference wrapped into (-pi, pi] */
static inline flexarm_real flexarm_wrap_angle(flexarm_real angle)
{
    flexarm_real two_pi = 2 * FLEXARM_PI;
    angle = angle - two_pi * FLEXARM_FLOOR((angle + FLEXARM_PI) / two_pi);
    return angle;
}

#endif
