"""The strain-gauge layout of the paper's rig (section 7.1), as data: k gauges evenly spaced along
each flexible link and a cubic deflection u = c2 x^2 + c3 x^3 fitted to their curvatures (eq. 51,
n = 3 <= k + 1, so the fit is least squares)."""
from __future__ import annotations

import numpy as np

GAUGES_PER_BEAM = 3
POLYNOMIAL_POWERS = (2, 3)


def gauge_positions(length: float) -> np.ndarray:
    """x_i = i L / (k + 1), i = 1..k."""
    return length * np.arange(1, GAUGES_PER_BEAM + 1) / (GAUGES_PER_BEAM + 1)


def tip_from_curvature(length: float) -> np.ndarray:
    """The 2 x k matrix G with (u(L), u'(L)) = G kappa, kappa_i = u''(x_i), of the least-squares
    polynomial fit."""
    x = gauge_positions(length)
    A = np.column_stack([p * (p - 1) * x ** (p - 2) for p in POLYNOMIAL_POWERS])
    tip = np.array([[length ** p for p in POLYNOMIAL_POWERS],
                    [p * length ** (p - 1) for p in POLYNOMIAL_POWERS]])
    return tip @ np.linalg.pinv(A)
