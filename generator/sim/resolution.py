"""The plant's integration step against the arm's modes: how finely a step resolves the fastest
one, and the fewest substeps per control period that meet an integrator's rule
(integrators.STEPS_PER_PERIOD). The verdict warns with it; the tuning sizes its scenarios by it."""
from __future__ import annotations

import math

import numpy as np

from .integrators import STEPS_PER_PERIOD


def step_resolution(model, theta, sample_rate, substeps) -> dict | None:
    """The arm's fastest natural frequency at joint angles theta (joints free and locked, the
    larger), against the plant's step h = 1 / (sample_rate substeps): its omega h and steps
    per period. None for a rigid arm, or where the frequencies do not exist (a mass matrix that is
    not positive definite: the run stops on it with its status)."""
    from ..model.analysis import arm_frequencies

    if model.ne == 0:
        return None
    try:
        freqs = arm_frequencies(model, np.asarray(theta, dtype=float))
    except (np.linalg.LinAlgError, ValueError):   # no frequencies: M not positive definite there
        return None
    fastest, which = max((max(v), k.replace("_", " ")) for k, v in freqs.items() if v)
    if not math.isfinite(fastest):
        return None
    h = 1.0 / (sample_rate * substeps)
    omega_h = 2 * math.pi * fastest * h
    return {"hz": float(fastest), "which": which, "h": h, "omega_h": omega_h,
            "steps_per_period": 2 * math.pi / omega_h if omega_h > 0 else math.inf}


def substeps_for(model, theta, sample_rate, integrator="rk4") -> int:
    """The fewest plant steps of `integrator` per control period that give the arm's fastest mode
    the integrator's STEPS_PER_PERIOD steps per period."""
    r = step_resolution(model, theta, sample_rate, 1)
    if r is None:
        return 1
    return max(1, math.ceil(STEPS_PER_PERIOD[integrator] * r["hz"] / sample_rate))
