"""The plant's fixed-step integrators, as runtime_c/flexarm_rk4.h has them (the Python backend
runs the same operations in the same order): classical RK4, and Dormand and Prince's 8th-order
DOP853 used as a fixed step (its 12 stages and 8th-order weights; Hairer, Norsett and Wanner,
Solving ODEs I, section II.10; the coefficients SciPy ships, which the C header copies).

Each has the project's rule for its step against the arm's fastest mode: the steps per period of
that mode at which its error per period is about the same, so either integrator meets the same
accuracy (verdict.resolution_warning). On an undamped oscillator, per period: RK4 at 10 steps
loses 0.41 % of the amplitude and 0.70 % of the phase, DOP853 at 2 steps 0.48 % and 0.12 %
(tests/test_integrators.py computes both from the tableaux)."""
from __future__ import annotations

import numpy as np
from scipy.integrate._ivp import dop853_coefficients as _dop853

from ..spec.scenario import INTEGRATORS

DOP853_A = np.array(_dop853.A[:12, :12], dtype=float)
DOP853_B = np.array(_dop853.B, dtype=float)
RK4_A = np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]], dtype=float)
RK4_B = np.array([1, 2, 2, 1], dtype=float) / 6

# the C macro of each (flexarm_zoh_advance_by's method), its name in messages, the evaluations
# of the dynamics a step, the project's steps per period of the fastest mode, and the largest
# omega h on the imaginary axis at which it is stable (|R(i omega h)| <= 1)
MACROS = {"rk4": "FLEXARM_RK4", "dop853": "FLEXARM_DOP853"}
CODES = {"rk4": 0, "dop853": 1}     # the macros' values
NAMES = {"rk4": "RK4", "dop853": "DOP853"}
EVALUATIONS = {"rk4": 4, "dop853": 12}
STEPS_PER_PERIOD = {"rk4": 10, "dop853": 2}
STABILITY = {"rk4": 2.8, "dop853": 5.9}
assert set(MACROS) == set(INTEGRATORS)


def rk4_step(f, x, h):
    """flexarm_rk4_step: one classical Runge-Kutta step of x' = f(x)."""
    k1 = f(x)
    k2 = f(x + h / 2 * k1)
    k3 = f(x + h / 2 * k2)
    k4 = f(x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def dop853_step(f, x, h):
    """flexarm_dop853_step: one DOP853 step, the sums in the C code's order (zero coefficients
    skipped)."""
    k = []
    for stage in range(12):
        s = np.zeros_like(x)
        for j in range(stage):
            if DOP853_A[stage, j] != 0:
                s = s + DOP853_A[stage, j] * k[j]
        k.append(f(x + h * s))
    s = np.zeros_like(x)
    for j in range(12):
        if DOP853_B[j] != 0:
            s = s + DOP853_B[j] * k[j]
    return x + h * s


STEPS = {"rk4": rk4_step, "dop853": dop853_step}


def stability_function(integrator, z):
    """R(z) = 1 + z b^T (1 - z A)^-1 e of the integrator's tableau: a step's factor on y' = lambda y
    at z = lambda h."""
    A, b = (RK4_A, RK4_B) if integrator == "rk4" else (DOP853_A, DOP853_B)
    return 1 + z * b @ np.linalg.solve(np.eye(len(b)) - z * A, np.ones(len(b)))
