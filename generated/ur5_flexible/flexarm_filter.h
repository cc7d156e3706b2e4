/* flexarm C runtime: second-order Butterworth low-pass filter, and rates by backward differencing
   through it (how the paper's rig obtained joint and tip rates from encoder and strain signals). */
#ifndef FLEXARM_FILTER_H
#define FLEXARM_FILTER_H

#include "flexarm_real.h"

typedef struct {
    flexarm_real b0, b1, b2, a1, a2;
} flexarm_butter2;

/* One channel: the filter's two delay states and the previous raw sample. */
typedef struct {
    flexarm_real z1, z2, previous;
    int primed;
} flexarm_rate_filter;

/* Bilinear transform with pre-warping of the analogue prototype 1 / (s^2 + sqrt(2) s + 1) at
   cutoff_hz; requires 0 < cutoff_hz < sample_hz / 2. On a bad argument f is a pass-through
   (y = x) and FLEXARM_ERR_BAD_ARGUMENT is returned. */
static inline int flexarm_butter2_design(flexarm_real cutoff_hz, flexarm_real sample_hz,
                                         flexarm_butter2 *f)
{
    flexarm_real k, k2, norm, r2 = FLEXARM_SQRT((flexarm_real)2);
    f->b0 = 1;
    f->b1 = 0;
    f->b2 = 0;
    f->a1 = 0;
    f->a2 = 0;
    if (!(cutoff_hz > 0) || !(sample_hz > 2 * cutoff_hz) || !isfinite(sample_hz)) {
        return FLEXARM_ERR_BAD_ARGUMENT;
    }
    k = FLEXARM_TAN(FLEXARM_PI * cutoff_hz / sample_hz);
    k2 = k * k;
    norm = 1 / (1 + r2 * k + k2);
    f->b0 = k2 * norm;
    f->b1 = 2 * f->b0;
    f->b2 = f->b0;
    f->a1 = 2 * (k2 - 1) * norm;
    f->a2 = (1 - r2 * k + k2) * norm;
    return FLEXARM_OK;
}

/* y = filter(x), direct form II transposed on the caller's channel state. */
static inline flexarm_real flexarm_butter2_step(const flexarm_butter2 *f, flexarm_rate_filter *s,
                                                flexarm_real x)
{
    flexarm_real y = f->b0 * x + s->z1;
    s->z1 = f->b1 * x - f->a1 * y + s->z2;
    s->z2 = f->b2 * x - f->a2 * y;
    return y;
}

/* The filtered backward difference (x - x_previous) / dt; zero on the first sample. */
static inline flexarm_real flexarm_rate_step(const flexarm_butter2 *f, flexarm_rate_filter *s,
                                             flexarm_real x, flexarm_real dt)
{
    flexarm_real raw = s->primed ? (x - s->previous) / dt : 0;
    s->previous = x;
    s->primed = 1;
    return flexarm_butter2_step(f, s, raw);
}

#endif
