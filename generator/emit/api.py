"""The emitted controller API as tables: status codes, modes, trajectory kinds and every structure
with its fields. NAME_control.h is rendered from them and the C API reference of the documentation
is generated from them, so the two cannot disagree."""
from __future__ import annotations

from dataclasses import dataclass

# the status codes: one table each, in flexarm.status (imported without numpy or sympy)
from ..status import CONTROL_STATUS, MODEL_STATUS, RUNTIME_STATUS, Code  # noqa: F401

MODES = (
    Code("MODE_FIXED", 0, "feedforward (eq. 27) + mu-tip PD (eq. 20), with the simplifications of eq. 50 "
         "(under gravity on a flexible arm: the statically deflected tip and the arm's own gravity at rest)"),
    Code("MODE_FIXED_FULL", 1, "eqs. 27 and 20 with J_theta(theta, q_e) and the q_ed estimator (eqs. 12-14)"),
    Code("MODE_ADAPTIVE", 2, "the adaptive law (eqs. 44-49), eq. 50 simplifications"),
    Code("MODE_LQG", 3, "elastic-state feedback: the rigid inverse dynamics of the desired motion plus "
         "discrete LQR feedback of the joint and elastic deviation, estimated by a steady-state Kalman "
         "filter from the joint angles and elastic coordinates, gains scheduled over the pose"),
)
# FLEXARM_LQG_MAX_ENTRIES of flexarm_control.h: the entries of MODE_LQG's gain schedule at most
LQG_ENTRIES = 5
TRAJECTORIES = (
    Code("TRAJ_TASK_QUINTIC", 0, "rho_d a quintic in task space between two poses (eq. 52)"),
    Code("TRAJ_JOINT_QUINTIC", 1, "rho_d = F_r(theta_bar), theta_bar a joint-space quintic (eqs. 53-54)"),
)


@dataclass(frozen=True)
class Field:
    ctype: str       # "real", "int", "long", "params" or a structure of WORK_STRUCTS ("jfactor")
    name: str
    size: str        # "" for a scalar, else an expression of the arm's sizes: "NT*NT", "NP", "3"
    doc: str
    when: str = ""   # WORK_STRUCTS: the arms that have the field (a key of work_conditions)


@dataclass(frozen=True)
class Struct:
    name: str        # the suffix of NAME_<name>
    doc: str
    fields: tuple


STRUCTS = (
    Struct("control_params", "Gains and settings; matrices are NT x NT row-major.", (
        Field("int", "mode", "", "MODE_FIXED, MODE_FIXED_FULL, MODE_ADAPTIVE or MODE_LQG"),
        Field("real", "Kp", "NT*NT", "position gain K_p of eq. 20"),
        Field("real", "Kd", "NT*NT", "rate gain K_d of eqs. 20 and 48"),
        Field("real", "Lambda", "NT*NT", "filtered-error weight of eq. 29 (adaptive)"),
        Field("real", "mu", "", "the mu of the mu-tip output (eq. 5): 0 the rigid tip, 1 the real tip"),
        Field("real", "Kn", "NJ", "joint damping of a redundant arm's self-motion (N m s/rad), applied "
              "in the task's dynamically consistent null space as -N^T Kn N thetadot (it only "
              "takes energy out); unused when NT = NJ"),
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
        Field("int", "lqg_entries", "", "MODE_LQG: the gain schedule's entries in use, 1 to LQG "
              "(flexarm tune or simulate designs them; zero-initialise the structure first)"),
        Field("real", "lqg_theta", "LQG*NJ", "MODE_LQG: each entry's joint angles (rad); a step uses the "
              "entry nearest the desired joints"),
        Field("real", "lqg_K", "LQG*NJ*NQ*2", "MODE_LQG: each entry's LQR gain, du = -K dx (NJ x 2 NQ, "
              "row-major), dx = x - x_d the deviation of x = (q, qd) from the desired state"),
        Field("real", "lqg_L", "LQG*NQ*2*NQ*2", "MODE_LQG: each entry's Kalman gain (2 NQ x 2 NQ), "
              "dx = dx_pred + L (x_m - x_d - dx_pred), x_m = (theta, q_e, thetadot, q_edot) measured "
              "(the columns of what the sensing does not give zero)"),
        Field("real", "lqg_A", "LQG*NQ*2*NQ*2", "MODE_LQG: each entry's Phi - Gamma K (2 NQ x 2 NQ), "
              "the prediction dx_pred' = (Phi - Gamma K) dx of the sampled model"),
    )),
    Struct("control_state", "Caller-owned controller state.", (
        Field("real", "alpha_hat", "NP", "parameter estimates (known ones hold their values)"),
        Field("real", "theta_warm", "NJ", "inverse-kinematics warm start: the last theta_t (MODE_LQG: theta_d)"),
        Field("real", "q_ed", "NE1", "eq. 12 estimator: q_ed"),
        Field("real", "q_ed_dot", "NE1", "eq. 12 estimator: its rate"),
        Field("real", "tau_ff", "NJ", "last feedforward torque (N m)"),
        Field("real", "tau_fb", "NJ", "last feedback torque (N m)"),
        Field("real", "s_mu", "NT", "last filtered error (adaptive), mu-tip rate error, or (MODE_LQG) "
              "the tip's rate error"),
        Field("real", "error_mu", "NT", "last mu-tip position error (MODE_LQG: the tip's pose error)"),
        Field("real", "lqg_dx", "NQ*2", "MODE_LQG: the predicted deviation dx_pred of the next step"),
        Field("long", "steps", "", "control periods completed"),
    )),
    Struct("measurement", "What the controller measures; q_e is read only in MODE_FIXED_FULL and "
           "MODE_LQG, q_edot only in MODE_FIXED_FULL.", (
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
    Struct("trajectory", "A rest-to-rest quintic, once or back and forth, optionally through an input "
           "shaper.", (
        Field("int", "kind", "", "TRAJ_TASK_QUINTIC or TRAJ_JOINT_QUINTIC"),
        Field("real", "start", "NJ3", "the task coordinates (x, y, phi) or (x, y, z, rx, ry, rz) (m, rad; "
              "r the rotation vector of the orientation), or theta (NJ)"),
        Field("real", "end", "NJ3", "as start"),
        Field("real", "move_time", "", "duration of one move (s)"),
        Field("real", "rest_time", "", "rest between reversals (s)"),
        Field("int", "moves", "", "1: one move; more: back and forth with rests"),
        Field("int", "shaper_impulses", "", "0: unshaped; else the impulses of an input shaper of the "
              "timing law (zero-initialise the structure, = {0}, before filling it)"),
        Field("real", "shaper_amplitude", "SHAPER", "their amplitudes, summing to 1"),
        Field("real", "shaper_time", "SHAPER", "their times (s): the first 0, in order; every move ends "
              "the last one later"),
    )),
)


# The controller's workspace, NAME_control_work: every array of one NAME_control_step (and of
# the functions it calls) lives here, in memory the caller owns, so that the step's stack frames
# hold scalars only. Nothing in it carries from one call to the next. Its members are the
# library's (runtime_c/flexarm_control.c reads them by name), not an interface; `when` leaves out
# those the arm's kind of controller never uses. Helpers called one after the other share the
# arrays they do not hold across a call (the M of NAME_mass_matrix and its joint block's LU).
WORK_STRUCTS = (
    Struct("jfactor", "A task Jacobian factored for x = J^+ b and z = (J^+)^T y (the library's, "
           "inside NAME_control_work).", (
        Field("real", "J", "NT*NJ", "the Jacobian"),
        Field("real", "LU", "NT*NT", "the LU factors of J (square) or of J J^T (redundant)"),
        Field("int", "perm", "NT", "their row order"),
    )),
    Struct("ik_work", "The arrays of the damped least-squares inverse kinematics (the library's: "
           "in NAME_control_work for NAME_control_step, on the stack of NAME_inverse_kinematics).", (
        Field("real", "full", "NPOSE", "F_r(theta)"),
        Field("real", "err", "NV", "its pose error"),
        Field("real", "r", "NT", "the error's task rows"),
        Field("real", "J3", "NV*NJ", "J_theta(theta, 0)"),
        Field("real", "J", "NT*NJ", "its task rows"),
        Field("real", "A", "NT*NT", "J J^T + lambda^2 I, then its LU factors"),
        Field("real", "y", "NT", "(J J^T + lambda^2 I)^-1 r"),
        Field("real", "work", "NT", "the LU solve's"),
        Field("real", "step", "NJ", "J^T y"),
        Field("int", "perm", "NT", "the LU's row order"),
    )),
    Struct("control_work", "The workspace of NAME_control_step: scratch memory for one control "
           "period, owned by the caller (the library's members: read none of them).", (
        # the step's vectors, the most used first (short offsets from the workspace's address)
        Field("real", "theta_t", "NJ", "fictitious joint angles theta_t = F_r^-1(rho)"),
        Field("real", "thetadot_t", "NJ", "their rates J_t^-1 rhodot"),
        Field("real", "rhodot_t", "NT", "the measured tip rate's task rows"),
        Field("real", "e", "NT", "mu-tip position error"),
        Field("real", "edot", "NT", "mu-tip rate error"),
        Field("real", "fb", "NT", "task-space feedback"),
        Field("real", "z", "NT", "J_t^+T u"),
        Field("real", "rd_task", "NT", "desired (or reference) task rate"),
        Field("real", "rdd_task", "NT", "desired (or reference) task acceleration"),
        Field("real", "tmp", "NT", "rdd_task - Jdot_t v"),
        Field("real", "smu", "NT", "filtered error s_mu (adaptive)"),
        Field("real", "u", "NJ", "the rigid robot's torque Y alpha"),
        Field("real", "v", "NJ", "fictitious joint rates (eqs. 25, 44)"),
        Field("real", "a", "NJ", "fictitious joint accelerations (eqs. 26, 45)"),
        Field("real", "tau_ff", "NJ", "feedforward torque"),
        Field("real", "tau_fb", "NJ", "feedback torque"),
        Field("real", "w49", "NJ", "J_t^+ s_mu of the adaptive law (eq. 49)"),
        Field("real", "rho_r", "NPOSE", "the eq. 50 blend's rigid (or statically deflected) tip"),
        Field("real", "rhodot_r", "NV", "its rate"),
        Field("real", "err", "NV", "the pose error in every task coordinate", "spatial"),
        Field("real", "task_part", "NJ", "J_t^T z, the part of u the task forces carry", "redundant"),
        Field("real", "q_static", "NQ", "the arm at the measured joints sagging under its weight",
              "gravity_elastic"),
        Field("real", "q_next", "NE1", "the estimator's next q_ed", "elastic"),
        Field("real", "qd_next", "NE1", "the estimator's next q_ed_dot", "elastic"),
        Field("real", "q", "NQ", "the measured q (the full form, the estimator, the null space)",
              "inertia"),
        Field("real", "rho_mu", "NPOSE", "the full form's mu-tip", "elastic"),
        Field("real", "rhodot_mu", "NV", "its rate", "elastic"),
        Field("real", "shift", "NV", "J_e q_ed", "elastic"),
        Field("real", "shift_dot", "NV", "J_e q_ed_dot", "elastic"),
        # the step's matrices (the full NV-row ones only where the task rows are not all rows)
        Field("real", "J3", "NV*NJ", "J_theta(theta_t, 0), then J_theta(theta, 0)", "rows"),
        Field("real", "Jdot3", "NV*NJ", "d/dt J_theta(theta_t, 0)", "rows"),
        Field("real", "Jdot_t", "NT*NJ", "the task rows of d/dt J_theta(theta_t, 0)"),
        Field("real", "J", "NT*NJ", "the J_theta of tau = J_theta^T [...]"),
        Field("real", "Jth3", "NV*NJ", "the full form's J_theta(theta, q_e)", "elastic_rows"),
        Field("real", "Je_full", "NV*NE1", "J_e(theta, q_e)", "elastic_rows"),
        Field("real", "Je", "NT*NE1", "the task rows of J_e(theta, q_e)", "elastic"),
        Field("jfactor", "ft", "", "J_t (the task rows of J_theta(theta_t, 0)) factored"),
        Field("jfactor", "fj", "", "J_theta(theta, q_e) factored (the full form)", "elastic"),
        Field("real", "alpha", "NP", "the parameters of this step's feedforward"),
        Field("real", "alpha_next", "NP", "the adapted estimates"),
        Field("real", "Y", "NJ*NP", "the rigid regressor (adaptive)"),
        # the helpers', each private to one call
        Field("ik_work", "ik", "", "the inverse kinematics'", "newton"),
        Field("real", "blend_Rm", "9", "the eq. 50 blend: the measured orientation", "spatial"),
        Field("real", "blend_Rr", "9", "the rigid one", "spatial"),
        Field("real", "blend_pm", "3", "the blended position", "spatial"),
        Field("real", "blend_pr", "3", "the rigid position", "spatial"),
        Field("real", "blend_D", "9", "R R_r^T, then its fraction exp(mu log(R R_r^T))", "spatial"),
        Field("real", "blend_w", "3", "mu log(R R_r^T)", "spatial"),
        Field("real", "blend_Rmu", "9", "the blended orientation", "spatial"),
        Field("real", "blend_pose", "16", "the blended pose", "spatial"),
        Field("real", "g", "NQ", "gravity g(q) at rest", "gravity_elastic"),
        Field("real", "zero", "NJ", "zeros", "gravity_elastic"),
        Field("real", "g_r", "NJ", "the rigid robot's gravity at theta_t", "gravity_elastic"),
        Field("real", "z_g", "NT", "J_t^+T g_r", "gravity_elastic"),
        Field("real", "mapped", "NJ", "g_r as the feedforward maps it", "gravity_elastic"),
        Field("real", "M", "NQ*NQ", "M(q); before it, K or D of the runtime parameters", "inertia"),
        Field("real", "Mtt", "NJ*NJ", "the LU factors of M_tt", "inertia"),
        Field("real", "col", "NJ", "a column of M_tt^-1 M_te or of M_tt^-1 J^T", "inertia"),
        Field("real", "lu_work", "NQ", "the LU solves'", "inertia"),
        Field("real", "X", "NJ*NE1", "M_tt^-1 M_te", "elastic"),
        Field("real", "A_e", "NE1*NE1", "the estimator's backward-Euler matrix (or the static "
              "deflection's K_ee), then its LU", "elastic"),
        Field("real", "rhs", "NE1", "its right-hand side (or -g_e)", "elastic"),
        Field("real", "z_e", "NT", "J_theta^-T tau_d", "elastic"),
        Field("real", "f", "NE1", "J_e^T J_theta^-T tau_d", "elastic"),
        Field("real", "K_ee", "NE1*NE1", "K_ee of the runtime parameters", "runtime_elastic"),
        Field("real", "D_ee", "NE1*NE1", "D_ee of the runtime parameters", "runtime_elastic"),
        Field("real", "X_n", "NJ*NT", "M_tt^-1 J^T (the null space)", "redundant"),
        Field("real", "A_n", "NT*NT", "J M_tt^-1 J^T, then its LU", "redundant"),
        Field("real", "y_n", "NJ", "M_tt^-1 Kn thetadot", "redundant"),
        Field("real", "r_n", "NT", "(J M^-1 J^T)^-1 J M^-1 Kn thetadot", "redundant"),
        Field("real", "w_n", "NJ", "Kn thetadot", "redundant"),
        Field("int", "perm_t", "NJ", "the row order of M_tt's LU", "inertia"),
        Field("int", "perm_e", "NE1", "the row order of an NE x NE LU", "elastic"),
        Field("int", "perm_n", "NT", "the row order of A_n's LU", "redundant"),
        Field("real", "thetadot_d", "NJ", "MODE_LQG: the desired joint rates J^+ rhodot_d"),
        Field("real", "thetaddot_d", "NJ", "MODE_LQG: the desired joint accelerations"),
        Field("real", "x_d", "NQ*2", "MODE_LQG: the desired state (theta_d, q_ed, thetadot_d, 0)"),
        Field("real", "dx", "NQ*2", "MODE_LQG: the estimated deviation"),
        Field("real", "innovation", "NQ*2", "MODE_LQG: x_m - x_d - dx_pred"),
        Field("real", "M_d", "NQ*NQ", "MODE_LQG: M at the desired state"),
        Field("real", "h_d", "NQ", "MODE_LQG: the rows of the desired motion's inverse dynamics"),
        Field("real", "g_d", "NQ", "MODE_LQG: g at the desired state", "gravity"),
        Field("real", "q_d", "NQ", "MODE_LQG: the desired coordinates (theta_d, q_ed)"),
        Field("real", "qd", "NQ", "MODE_LQG: the desired rates (thetadot_d, 0)"),
        Field("real", "theta_d", "NJ", "MODE_LQG: the desired joints, led by the deflection's tip offset"),
        Field("real", "q_ed", "NE1", "MODE_LQG: the quasi-static deflection of the desired motion", "elastic"),
        Field("real", "lead", "NJ", "MODE_LQG: the joints' lead J^+ J_e q_ed", "elastic"),
        Field("real", "Je_d", "NV*NE1", "MODE_LQG: J_e at (theta_r, 0)", "elastic"),
        Field("real", "Jt_d", "NV*NJ", "MODE_LQG: J_theta at (theta_r, 0)", "elastic"),
    )),
)


def task_all(arm) -> bool:
    """Every task coordinate controlled, in order (NAME_TASK_ALL of the controller's binding)."""
    return tuple(arm.task.rows) == tuple(range(arm.task_dimension))


def work_conditions(arm) -> dict:
    """{Field.when: whether the arm has the field} for an ArmData (the controller's kind: its
    elastic coordinates, a redundant task, gravity, the inverse kinematics, a spatial task)."""
    elastic, redundant = arm.ne > 0, len(arm.task.rows) < arm.nj
    rows = not task_all(arm)   # the full NV-row matrices apart from their task rows
    return {"": True, "elastic": elastic, "redundant": redundant, "inertia": elastic or redundant,
            "rows": rows, "elastic_rows": elastic and rows,
            "gravity_elastic": bool(arm.gravity) and elastic, "gravity": bool(arm.gravity), "newton": arm.ik.kind == "newton",
            "spatial": not arm.planar, "runtime_elastic": elastic and bool(arm.runtime_elastic)}


def c_declaration(field: Field, prefix: str, real: str) -> str:
    """`double Kp[NAME_NT * NAME_NT];` for a field of an arm."""
    prefix_upper = prefix.upper()
    ctype = {"real": real, "params": f"{prefix}_params",
             **{s.name: f"{prefix}_{s.name}" for s in WORK_STRUCTS}}.get(field.ctype, field.ctype)
    if not field.size:
        return f"{ctype} {field.name};"
    size = " * ".join(part if part.isdigit() else f"{prefix_upper}_{part}" for part in field.size.split("*"))
    return f"{ctype} {field.name}[{size}];"


def work_context(prefix: str, real, arm) -> list:
    """WORK_STRUCTS for the header template: each with the declarations of the arm's fields."""
    has = work_conditions(arm)
    return [{"name": s.name, "doc": s.doc,
             "fields": [{"declaration": c_declaration(f, prefix, real.name), "doc": f.doc}
                        for f in s.fields if has[f.when]]} for s in WORK_STRUCTS]


def api_context(prefix: str, real) -> dict:
    """The tables above for the templates: codes as they are, structures with declarations."""
    structs = [{"name": s.name, "doc": s.doc,
                "fields": [{"declaration": c_declaration(f, prefix, real.name), "doc": f.doc}
                           for f in s.fields]} for s in STRUCTS]
    return {"modes": MODES, "control_status": CONTROL_STATUS, "trajectories": TRAJECTORIES,
            "model_status": MODEL_STATUS, "structs": structs}
