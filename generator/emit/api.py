"""The emitted controller API as tables: status codes, modes, trajectory kinds and every structure
with its fields. NAME_control.h is rendered from them and the C API reference of the documentation
is generated from them, so the two cannot disagree."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Code:
    name: str        # the suffix of NAME_<name>, e.g. CONTROL_ERR_PLANT
    value: int
    meaning: str


# values: runtime_c/flexarm_control.h (the library's FLEXARM_CONTROL_*), checked by a test
CONTROL_STATUS = (
    Code("CONTROL_OK", 0, "success"),
    Code("CONTROL_ERR_NONFINITE_INPUT", 17, "a measurement, desired point or argument is NaN or infinite"),
    Code("CONTROL_ERR_BAD_PARAMETERS", 18, "a parameter is out of range (mode, gains, dt, IK settings, trajectory), "
         "or the full form was asked of a rigid arm"),
    Code("CONTROL_ERR_IK_UNREACHABLE", 19, "the measured tip is out of the rigid arm's reach: "
         "the closed-form inverse kinematics has no solution"),
    Code("CONTROL_ERR_IK_NOT_CONVERGED", 20, "the damped least-squares inverse kinematics did not reach "
         "ik_tolerance in ik_max_iterations"),
    Code("CONTROL_ERR_SINGULAR_JACOBIAN", 21, "J_theta at theta_t (or at the measured q) is singular: "
         "its reciprocal condition estimate is below rcond_min"),
    Code("CONTROL_ERR_NONFINITE_RESULT", 22, "a torque, estimate or desired point came out NaN or infinite"),
    Code("CONTROL_ERR_PLANT", 23, "the plant's forward dynamics failed (inside the closed loop)"),
)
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
MODES = (
    Code("MODE_FIXED", 0, "feedforward (eq. 27) + mu-tip PD (eq. 20), with the simplifications of eq. 50 "
         "(under gravity on a flexible arm: the statically deflected tip and the arm's own gravity at rest)"),
    Code("MODE_FIXED_FULL", 1, "eqs. 27 and 20 with J_theta(theta, q_e) and the q_ed estimator (eqs. 12-14)"),
    Code("MODE_ADAPTIVE", 2, "the adaptive law (eqs. 44-49), eq. 50 simplifications"),
)
TRAJECTORIES = (
    Code("TRAJ_TASK_QUINTIC", 0, "rho_d a quintic in task space between two poses (eq. 52)"),
    Code("TRAJ_JOINT_QUINTIC", 1, "rho_d = F_r(theta_bar), theta_bar a joint-space quintic (eqs. 53-54)"),
)


@dataclass(frozen=True)
class Field:
    ctype: str       # "real", "int" or "long"
    name: str
    size: str        # "" for a scalar, else an expression of the arm's sizes: "NT*NT", "NP", "3"
    doc: str


@dataclass(frozen=True)
class Struct:
    name: str        # the suffix of NAME_<name>
    doc: str
    fields: tuple


STRUCTS = (
    Struct("control_params", "Gains and settings; matrices are NT x NT row-major.", (
        Field("int", "mode", "", "MODE_FIXED, MODE_FIXED_FULL or MODE_ADAPTIVE"),
        Field("real", "Kp", "NT*NT", "position gain K_p of eq. 20"),
        Field("real", "Kd", "NT*NT", "rate gain K_d of eqs. 20 and 48"),
        Field("real", "Lambda", "NT*NT", "filtered-error weight of eq. 29 (adaptive)"),
        Field("real", "mu", "", "the mu of the mu-tip output (eq. 5): 0 the rigid tip, 1 the real tip"),
        Field("real", "Kn", "NJ", "joint damping of a redundant arm's self-motion (N m s/rad), applied "
              "in the task's null space; unused when NT = NJ"),
        Field("real", "Gamma", "NP", "diagonal adaptation gains (eq. 49)"),
        Field("int", "adapt", "NP", "1: adapted, 0: known"),
        Field("params", "model", "", "the runtime parameters the controller knows (its mass matrix, K "
              "and D); where they change, set alpha0 = NAME_rigid_parameters(&model) too"),
        Field("real", "alpha0", "NP", "initial estimates of the adapted, values of the known (every mode)"),
        Field("real", "dt", "", "sample time (s)"),
        Field("real", "ik_tolerance", "", "inverse kinematics: residual (m, rad)"),
        Field("int", "ik_max_iterations", "", "inverse kinematics: iteration cap"),
        Field("real", "ik_damping", "", "damped least squares: lambda"),
        Field("real", "rcond_min", "", "J_theta(theta_t, 0) counts as singular below this"),
    )),
    Struct("control_state", "Caller-owned controller state.", (
        Field("real", "alpha_hat", "NP", "parameter estimates (known ones hold their values)"),
        Field("real", "theta_warm", "NJ", "inverse-kinematics warm start: the last theta_t"),
        Field("real", "q_ed", "NE1", "eq. 12 estimator: q_ed"),
        Field("real", "q_ed_dot", "NE1", "eq. 12 estimator: its rate"),
        Field("real", "tau_ff", "NJ", "last feedforward torque (N m)"),
        Field("real", "tau_fb", "NJ", "last feedback torque (N m)"),
        Field("real", "s_mu", "NT", "last filtered error (adaptive) or mu-tip rate error"),
        Field("real", "error_mu", "NT", "last mu-tip position error"),
        Field("long", "steps", "", "control periods completed"),
    )),
    Struct("measurement", "What the controller measures; q_e and q_edot are read only in MODE_FIXED_FULL.", (
        Field("real", "theta", "NJ", "joint angles (rad)"),
        Field("real", "thetadot", "NJ", "joint rates (rad/s)"),
        Field("real", "rho", "NPOSE", "end-effector pose: (x, y, phi) (m, m, rad) on a planar arm, the 4 x 4 "
              "transform [R p; 0 0 0 1] (row-major, m) on a spatial one"),
        Field("real", "rhodot", "NV", "its rate: (xdot, ydot, phidot), or the twist (v; omega) in the base "
              "frame (m/s, rad/s)"),
        Field("real", "q_e", "NE1", "elastic coordinates"),
        Field("real", "q_edot", "NE1", "their rates"),
    )),
    Struct("desired", "A desired task-space point (every component; the controller uses its task rows).", (
        Field("real", "rho", "NPOSE", "pose, as measurement.rho"),
        Field("real", "rhodot", "NV", "rate, as measurement.rhodot"),
        Field("real", "rhoddot", "NV", "acceleration (m/s^2, rad/s^2)"),
    )),
    Struct("trajectory", "A rest-to-rest quintic, once or back and forth.", (
        Field("int", "kind", "", "TRAJ_TASK_QUINTIC or TRAJ_JOINT_QUINTIC"),
        Field("real", "start", "NJ3", "the task coordinates (x, y, phi) or (x, y, z, rx, ry, rz) (m, rad; "
              "r the rotation vector of the orientation), or theta (NJ)"),
        Field("real", "end", "NJ3", "as start"),
        Field("real", "move_time", "", "duration of one move (s)"),
        Field("real", "rest_time", "", "rest between reversals (s)"),
        Field("int", "moves", "", "1: one move; more: back and forth with rests"),
    )),
)


def c_declaration(field: Field, prefix: str, real: str) -> str:
    """`double Kp[NAME_NT * NAME_NT];` for a field of an arm."""
    prefix_upper = prefix.upper()
    ctype = {"real": real, "params": f"{prefix}_params"}.get(field.ctype, field.ctype)
    if not field.size:
        return f"{ctype} {field.name};"
    size = " * ".join(part if part.isdigit() else f"{prefix_upper}_{part}" for part in field.size.split("*"))
    return f"{ctype} {field.name}[{size}];"


def api_context(prefix: str, real) -> dict:
    """The tables above for the templates: codes as they are, structures with declarations."""
    structs = [{"name": s.name, "doc": s.doc,
                "fields": [{"declaration": c_declaration(f, prefix, real.name), "doc": f.doc}
                           for f in s.fields]} for s in STRUCTS]
    return {"modes": MODES, "control_status": CONTROL_STATUS, "trajectories": TRAJECTORIES,
            "model_status": MODEL_STATUS, "structs": structs}
