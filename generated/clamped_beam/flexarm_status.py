"""The status codes of flexarm's emitted functions, one table each: the model's
(NAME_forward_dynamics), the runtime's (flexarm_real.h) and the controllers' (flexarm_control.h).

Everything else reads them from here: the emitted headers and the C API reference (emit/api.py),
the Python controller library (controller.py), a simulated run's words and its verdict
(sim/run.py, sim/verdict.py). The hand-written C (runtime_c/flexarm_control.h, flexarm_real.h,
the words of NAME_status_string in flexarm_control.c) is compared with these tables by
tests/test_control_library.py.

Standard library only, so that importing it costs nothing: flexarm_controller.py, the copy of
controller.py beside every emitted arm, loads the copy of this file beside it (flexarm_status.py).
"""
# (no `from __future__ import annotations`: a dataclass with string annotations looks its module up
# in sys.modules, where the copy loaded by path beside an emitted arm is not)
from dataclasses import dataclass


@dataclass(frozen=True)
class Code:
    name: str        # the suffix of NAME_<name> (FLEXARM_<name> in the runtime), e.g. CONTROL_ERR_PLANT
    value: int
    meaning: str     # what the C API says (and NAME_status_string returns)
    run_words: str = ""      # how a simulated run reports it, where that differs from meaning
    from_motion: bool = False   # caused by where the arm has moved (out of reach, a singular
    #                             pose, a result or the plant blown up), not by the caller's
    #                             arguments: what a run whose energy grew without bound ends with


MODEL_STATUS = (
    Code("OK", 0, "success"),
    Code("ERR_NONFINITE_INPUT", 1, "p, q, qd or tau is NaN or infinite"),
    Code("ERR_NOT_POSITIVE_DEFINITE", 2, "the mass matrix is not positive definite (a pivot of its LDL^T <= 0)"),
    Code("ERR_NONFINITE_RESULT", 3, "qdd came out NaN or infinite"),
)
RUNTIME_STATUS = (   # runtime_c/flexarm_real.h, returned by the runtime's functions
    Code("ERR_NONFINITE", 8, "a runtime argument is NaN or infinite"),
    Code("ERR_SINGULAR", 9, "a matrix of the runtime is singular"),
    Code("ERR_BAD_ARGUMENT", 10, "a runtime argument is out of range (a filter cutoff, a step count)"),
)
CONTROL_STATUS = (   # runtime_c/flexarm_control.h's FLEXARM_CONTROL_*; above the runtime's codes
    Code("CONTROL_OK", 0, "success", "completed"),
    Code("CONTROL_ERR_NONFINITE_INPUT", 17, "a measurement, desired point or argument is NaN or infinite",
         "a non-finite controller input"),
    Code("CONTROL_ERR_BAD_PARAMETERS", 18, "a parameter is out of range (mode, gains, dt, IK settings, "
         "trajectory), or the full form was asked of a rigid arm",
         "bad controller parameters (a gain, mu or the rate is not finite, or out of range)"),
    Code("CONTROL_ERR_IK_UNREACHABLE", 19, "the measured tip is out of the rigid arm's reach: "
         "the closed-form inverse kinematics has no solution",
         "the desired pose is out of the arm's reach", from_motion=True),
    Code("CONTROL_ERR_IK_NOT_CONVERGED", 20, "the damped least-squares inverse kinematics did not reach "
         "ik_tolerance in ik_max_iterations",
         "the inverse kinematics did not converge", from_motion=True),
    Code("CONTROL_ERR_SINGULAR_JACOBIAN", 21, "J_theta at theta_t (or at the measured q) is singular: "
         "its reciprocal condition estimate is below rcond_min",
         "a singular task Jacobian (the arm at a singularity)", from_motion=True),
    Code("CONTROL_ERR_NONFINITE_RESULT", 22, "a torque, estimate or desired point came out NaN or infinite",
         "a non-finite controller output (diverging: are the gains too large?)", from_motion=True),
    Code("CONTROL_ERR_PLANT", 23, "the plant's forward dynamics failed (inside the closed loop)",
         "the plant's dynamics failed (a non-finite state, or a mass matrix not positive definite)",
         from_motion=True),
)


def control_value(name: str) -> int:
    """The value of the controller's status NAME_<name> (e.g. "CONTROL_ERR_PLANT")."""
    return next(c.value for c in CONTROL_STATUS if c.name == name)


# A simulated run's status in words: the runtime's and the controller's codes as a run reads them
# (both backends, the summary and the verdict).
RUN_TEXT = {code.value: code.run_words or code.meaning for code in RUNTIME_STATUS + CONTROL_STATUS}


def run_status_text(status: int) -> str:
    return RUN_TEXT.get(status, "an unknown error")
