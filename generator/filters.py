"""The rate sensors' filter design, the Python twin of flexarm_butter2_design (flexarm_filter.h):
the simulation's Python backend filters with it and the certificate linearises the loop through
it, so it sits below both."""
from __future__ import annotations

import numpy as np


def butter2_design(cutoff_hz, sample_hz) -> tuple:
    """(b0, b1, b2, a1, a2) of flexarm_butter2_design (flexarm_filter.h), the same operations."""
    k = np.tan(np.pi * cutoff_hz / sample_hz)
    r2 = np.sqrt(2.0)
    k2 = k * k
    norm = 1 / (1 + r2 * k + k2)
    b0 = k2 * norm
    return b0, 2 * b0, b0, 2 * (k2 - 1) * norm, (1 - r2 * k + k2) * norm
