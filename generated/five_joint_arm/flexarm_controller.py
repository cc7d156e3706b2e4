"""The controllers of Christoforou & Damaren 2000 for any emitted arm, in plain Python: the functions,
structures and status codes of NAME_control.h, step for step, so the two agree to rounding.

One module serves every arm: an Arm holds the emitted NAME_model.py module and the arm's data
(task rows, the elastic K_ee and D_ee, the inverse-kinematics geometry, the strain-gauge fits),
and a Controller runs the algorithms on it. Where NAME_control.c is specialised at generation
time (redundant or square Jacobian, the inverse-kinematics kind, a rigid or flexible arm) this
module branches at run time on the same sizes, with the same floating-point operations in the
same order.
* MODE_FIXED: feedforward (eq. 27) + mu-tip PD (eq. 20) with the simplifications of eq. 50.
* MODE_FIXED_FULL: eqs. 27 and 20 with J_theta(theta, q_e) and the q_ed estimator (eqs. 12-14).
* MODE_ADAPTIVE: eqs. 44-49 with the simplifications of eq. 50, any subset of parameters adapted.
* MODE_LQG: elastic-state feedback, the rigid inverse dynamics of the desired motion plus the LQR
  feedback of the deviation in joint and elastic states, estimated by a steady-state Kalman filter
  from the measured joint angles and elastic coordinates; the gains are a schedule over the pose
  (flexarm.tuning.lqg designs it).
In the paper's modes the feedforward is Y(theta_t, thetadot_t, v, a) alpha with the rigid regressor
(eq. 47), so the parameters the fixed modes use are the run-time alpha0, never those of generation.
Under gravity on a flexible arm, eq. 50's rigid end is the tip statically deflected at the
measured joints, and the fixed modes add the static correction g_theta(theta, q_es) - J^T J_t^+T
g_r(theta_t), so that at rest the gravity the feedforward applies is the arm's own.

A spatial arm's poses are 4 x 4 end-effector transforms and its task coordinates (x, y, z, rx,
ry, rz) the position and the rotation vector: a pose error is (p - p_d, log(R R_d^T)), and every
planar formula holds row for row (flexarm_so3.h of the C runtime).

Needs the standard library and numpy only: the same file is copied beside every emitted arm as
flexarm_controller.py and loaded by path from there, with the status table (flexarm.status) as
flexarm_status.py.
"""
import functools
import math

import numpy as np

try:
    from .status import CONTROL_STATUS as _CONTROL_STATUS     # flexarm.controller
except ImportError:     # flexarm_controller.py, loaded by path: the table's copy beside it
    import importlib.util as _importlib_util
    import pathlib as _pathlib
    _spec = _importlib_util.spec_from_file_location(
        __name__ + "_status", _pathlib.Path(__file__).with_name("flexarm_status.py"))
    _status = _importlib_util.module_from_spec(_spec)
    _spec.loader.exec_module(_status)
    _CONTROL_STATUS = _status.CONTROL_STATUS

# the status codes, NAME_CONTROL_<name> of NAME_control.h
_CODE = {c.name.removeprefix("CONTROL_"): c.value for c in _CONTROL_STATUS}
(OK, ERR_NONFINITE_INPUT, ERR_BAD_PARAMETERS, ERR_IK_UNREACHABLE, ERR_IK_NOT_CONVERGED,
 ERR_SINGULAR_JACOBIAN, ERR_NONFINITE_RESULT, ERR_PLANT) = (
    _CODE["OK"], _CODE["ERR_NONFINITE_INPUT"], _CODE["ERR_BAD_PARAMETERS"],
    _CODE["ERR_IK_UNREACHABLE"], _CODE["ERR_IK_NOT_CONVERGED"], _CODE["ERR_SINGULAR_JACOBIAN"],
    _CODE["ERR_NONFINITE_RESULT"], _CODE["ERR_PLANT"])
MODE_FIXED, MODE_FIXED_FULL, MODE_ADAPTIVE, MODE_LQG = 0, 1, 2, 3
LQG_MAX = 5              # FLEXARM_LQG_MAX_ENTRIES: MODE_LQG's gain-schedule entries at most
TRAJ_TASK_QUINTIC = 0    # rho_d: quintic in task space between two poses (eq. 52)
TRAJ_JOINT_QUINTIC = 1   # rho_d = F_r(theta_bar), theta_bar a joint quintic (eqs. 53-54)
SHAPER_MAX = 27          # FLEXARM_SHAPER_MAX_IMPULSES: a trajectory's input shaper impulses at most
GAUGES = 3               # strain gauges per beam (paper section 7.1)

IK_KINDS = ("angle", "planar2", "planar3", "newton")
PLANAR_GEOMETRY = ("bx", "by", "d1x", "d1y", "d2x", "d2y", "d3x", "d3y", "l1sq", "l2sq", "two_l1l2",
                   "a1", "a2", "reach_hi", "reach_lo")


class Arm:
    """What the controllers need of one arm: the emitted model module and plain data.

    model: the emitted NAME_model.py module (NQ, NJ, NE, NP, NB, Params, ModelError and the
      rigid and flexible kinematics, regressor, mass matrix, K, D and forward dynamics, each
      taking the runtime parameters first).
    task_rows: the controlled rows of the task coordinates (x, y, phi), or (x, y, z, rx, ry, rz)
      of a spatial arm.
    K_ee, D_ee: the NE x NE elastic stiffness and damping of the eq. 12 estimator.
    ik_kind: "angle" (phi = theta_1), "planar2" (closed-form 2R), "planar3" (wrist point, then
      the 2R triangle) or "newton" (damped least squares from the warm start).
    ik_geometry: for the planar kinds the floats PLANAR_GEOMETRY: base bx, by; link reaches
      d1, d2, d3 (the end-effector offset folded into the last); l1^2, l2^2, 2 l1 l2; the reach
      angles a1, a2; the bounds on cos(theta_2) allowed past +-1 by rounding. {} otherwise.
    gauge_fits: beam name -> the 2 x GAUGES matrix G of tip (u(L), u'(L)) = G curvature (eq. 51),
      in the model's beam order.
    gauge_positions: max(NB, 1) x GAUGES gauge positions along each beam (m), zeros when NB = 0.
    gauge_twist_fits (spatial): beam name -> the GAUGES row T of phi(L) = T phi' (the shear
      gauges' twist rates); gauge_families (spatial): beam name -> 3 flags, the families it has
      gauges for (bending along y, along z, torsion); gauge_fits then serves both planes.
    defaults: the ControlParams defaults {"Kp", "Kd", "Lambda" (NT x NT row-major), "Kn" (NJ),
      "mu", "dt"}
      (the tuned ones flexarm emits); None: zero gains, mu = 0, 200 Hz.
    spatial: the model is a spatial arm's (tip_transform, six-row Jacobians).
    gravity: the arm has gravity (the eq. 50 blend takes the statically deflected tip).
    """

    def __init__(self, model, task_rows, K_ee, D_ee, ik_kind, ik_geometry, gauge_fits, gauge_positions,
                 defaults=None, spatial=False, gravity=False, gauge_twist_fits=None,
                 gauge_families=None):
        self.model = model
        self.spatial = bool(spatial)
        self.gravity = bool(gravity)
        self.task_rows = tuple(int(r) for r in task_rows)
        ne = model.NE
        self.K_ee = np.array(K_ee, dtype=float).reshape(ne, ne)
        self.D_ee = np.array(D_ee, dtype=float).reshape(ne, ne)
        self.ik_kind = ik_kind
        self.ik_geometry = {k: float(v) for k, v in ik_geometry.items()}
        self.gauge_fits = {name: _rows(G, 2, GAUGES) for name, G in gauge_fits.items()}
        self.gauge_positions = np.array(gauge_positions, dtype=float).reshape(max(model.NB, 1), GAUGES)
        self.gauge_twist_fits = {name: [float(v) for v in np.ravel(T)]
                                 for name, T in (gauge_twist_fits or {}).items()}
        self.gauge_families = {name: tuple(bool(f) for f in flags)
                               for name, flags in (gauge_families or {}).items()}
        nt = len(self.task_rows)
        d = defaults or {"Kp": np.zeros(nt * nt), "Kd": np.zeros(nt * nt), "Lambda": np.zeros(nt * nt),
                         "Kn": np.zeros(model.NJ), "mu": 0.0, "dt": 0.005}
        self.defaults = {k: (np.array(d[k], dtype=float).reshape(nt, nt) if k in ("Kp", "Kd", "Lambda")
                             else np.array(d[k], dtype=float) if k == "Kn" else float(d[k]))
                         for k in ("Kp", "Kd", "Lambda", "Kn", "mu", "dt")}
        coordinates = "(x, y, z, rx, ry, rz)" if self.spatial else "(x, y, phi)"
        if not self.task_rows or any(r not in range(6 if self.spatial else 3) for r in self.task_rows) \
                or len(set(self.task_rows)) != len(self.task_rows) or len(self.task_rows) > model.NJ:
            raise ValueError(f"task_rows {self.task_rows}: distinct rows of {coordinates}, at most NJ")
        if self.spatial and ik_kind != "newton":
            raise ValueError(f"ik_kind {ik_kind!r}: a spatial arm's inverse kinematics is 'newton'")
        if ik_kind not in IK_KINDS:
            raise ValueError(f"ik_kind {ik_kind!r}: one of {', '.join(IK_KINDS)}")
        needs = {"angle": 1, "planar2": 2, "planar3": 3}.get(ik_kind)
        if needs is not None and model.NJ != needs:
            raise ValueError(f"ik_kind {ik_kind!r} needs {needs} joints, the model has {model.NJ}")
        missing = [k for k in PLANAR_GEOMETRY if k not in self.ik_geometry]
        if ik_kind.startswith("planar") and missing:
            raise ValueError(f"ik_geometry of {ik_kind!r}: missing {', '.join(missing)}")
        if len(self.gauge_fits) != model.NB:
            raise ValueError(f"gauge_fits: {len(self.gauge_fits)} beams, the model has {model.NB}")
        if self.spatial and not (set(self.gauge_twist_fits) == set(self.gauge_families) == set(self.gauge_fits)):
            raise ValueError("gauge_twist_fits and gauge_families: one entry per beam of gauge_fits")


class ControlParams:
    """Gains and settings (NAME_control_default_params): the arm's default NT x NT gains, mu and
    period (Arm.defaults), the runtime parameters the controller knows (`model`, the emitted
    Params) and nothing adapted (alpha0 = rigid_parameters(model), which the fixed modes use as
    known)."""

    def __init__(self, defaults, model, alpha0, nq=0):
        self.mode = MODE_FIXED
        self.model = model
        self.Kp = defaults["Kp"].copy()
        self.Kd = defaults["Kd"].copy()
        self.Lambda = defaults["Lambda"].copy()
        self.mu = defaults["mu"]
        self.Kn = defaults["Kn"].copy()             # self-motion damping of a redundant arm
        self.Gamma = np.zeros(len(alpha0))          # diagonal adaptation gains
        self.adapt = np.zeros(len(alpha0), dtype=int)  # 1: adapted, 0: known
        self.alpha0 = np.array(alpha0, dtype=float)
        self.dt = defaults["dt"]
        self.ik_tolerance = 1e-10
        self.ik_max_iterations = 50
        self.ik_damping = 1e-06
        self.rcond_min = 1e-06
        nj, nx = len(defaults["Kn"]), 2 * nq
        self.lqg_entries = 0                        # MODE_LQG: none until designed
        self.lqg_theta = np.zeros(LQG_MAX * nj)     # each entry's joints, then its tables,
        self.lqg_K = np.zeros(LQG_MAX * nj * nx)    # row-major as the C's: K (NJ x 2 NQ),
        self.lqg_L = np.zeros(LQG_MAX * nx * nx)    # L (2 NQ x 2 NQ),
        self.lqg_A = np.zeros(LQG_MAX * nx * nx)    # A = Phi - Gamma K (2 NQ x 2 NQ)


class ControlState:
    """Caller-owned controller state: the estimates, the warm start, the eq. 12 estimator and the
    last step's torques and errors (s_mu: the filtered error when adaptive, else the rate error)."""

    def __init__(self, nj, nt, ne1, np_):
        self.alpha_hat = np.zeros(np_)
        self.theta_warm = np.zeros(nj)
        self.q_ed = np.zeros(ne1)
        self.q_ed_dot = np.zeros(ne1)
        self.tau_ff = np.zeros(nj)
        self.tau_fb = np.zeros(nj)
        self.s_mu = np.zeros(nt)
        self.error_mu = np.zeros(nt)
        self.lqg_dx = np.zeros(0)   # MODE_LQG: the predicted deviation (2 NQ), set by control_init
        self.steps = 0


def _vector(x, size):
    return np.zeros(size) if x is None else np.asarray(x, dtype=float).ravel()


class Measurement:
    """What the controller measures; q_e and q_edot (NE1 long) are read only in MODE_FIXED_FULL.
    rho: the pose, NPOSE values ((x, y, phi), or a spatial arm's 4 x 4 transform, row-major);
    rhodot: its rate, NV values ((xdot, ydot, phidot), or the twist (v; omega))."""

    def __init__(self, nj, ne1, theta=None, thetadot=None, rho=None, rhodot=None, q_e=None, q_edot=None,
                 npose=3, nv=3):
        self.theta = np.zeros(nj) if theta is None else np.asarray(theta, dtype=float)
        self.thetadot = np.zeros(nj) if thetadot is None else np.asarray(thetadot, dtype=float)
        self.rho = _vector(rho, npose)
        self.rhodot = _vector(rhodot, nv)
        self.q_e = np.zeros(ne1) if q_e is None else np.asarray(q_e, dtype=float)
        self.q_edot = np.zeros(ne1) if q_edot is None else np.asarray(q_edot, dtype=float)


class Desired:
    """A desired task-space point (every component; the controller uses its task rows), sized as
    Measurement's rho and rhodot."""

    def __init__(self, rho=None, rhodot=None, rhoddot=None, npose=3, nv=3):
        self.rho = _vector(rho, npose)
        self.rhodot = _vector(rhodot, nv)
        self.rhoddot = _vector(rhoddot, nv)


class Trajectory:
    """start and end: the task coordinates (x, y, phi) or (x, y, z, rx, ry, rz) (r the rotation
    vector of the orientation), or theta (NJ), zero-padded to NJ3; moves > 1 goes back and forth
    with rest_time between the moves."""

    def __init__(self, nj3, kind, start, end, move_time, rest_time=0.0, moves=1,
                 shaper_amplitude=(), shaper_time=()):
        self.kind, self.move_time, self.rest_time, self.moves = kind, move_time, rest_time, moves
        self.start = np.zeros(nj3)
        self.end = np.zeros(nj3)
        self.start[:len(start)] = start
        self.end[:len(end)] = end
        # an input shaper's impulses (flexarm_shaped_back_and_forth); none: unshaped
        self.shaper_impulses = len(shaper_amplitude)
        self.shaper_amplitude = np.zeros(SHAPER_MAX)
        self.shaper_time = np.zeros(SHAPER_MAX)
        self.shaper_amplitude[:len(shaper_amplitude)] = shaper_amplitude
        self.shaper_time[:len(shaper_time)] = shaper_time


def _finite(x):
    return bool(np.all(np.isfinite(np.asarray(x, dtype=float))))


def _wrap(angle):
    two_pi = 2.0 * math.pi
    return angle - two_pi * math.floor((angle + math.pi) / two_pi)


def _lu(A, rcond_min):
    """flexarm_lu: in-place partial pivoting on a list of lists; (status, LU, perm), status 2 when
    a pivot is zero or not finite or the smallest is below rcond_min times the largest."""
    n = len(A)
    perm = list(range(n))
    pmax = pmin = 0.0
    for k in range(n):
        p = k
        best = abs(A[k][k])
        for i in range(k + 1, n):
            if abs(A[i][k]) > best:
                best, p = abs(A[i][k]), i
        if p != k:
            perm[k], perm[p] = perm[p], perm[k]
            A[k], A[p] = A[p], A[k]
        if k == 0 or best > pmax:
            pmax = best
        if k == 0 or best < pmin:
            pmin = best
        if not (best > 0.0) or not math.isfinite(best):
            return 2, A, perm
        for i in range(k + 1, n):
            f = A[i][k] / A[k][k]
            A[i][k] = f
            for j in range(k + 1, n):
                A[i][j] -= f * A[k][j]
    return (2 if pmin < rcond_min * pmax else 0), A, perm


def _lu_solve(LU, perm, b):
    n = len(LU)
    work = [0.0] * n
    x = [0.0] * n
    for i in range(n):
        s = b[perm[i]]
        for j in range(i):
            s -= LU[i][j] * work[j]
        work[i] = s
    for i in range(n - 1, -1, -1):
        s = work[i]
        for j in range(i + 1, n):
            s -= LU[i][j] * x[j]
        x[i] = s / LU[i][i]
    return x


def _lu_solve_transposed(LU, perm, b):
    n = len(LU)
    work = [0.0] * n
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= LU[j][i] * work[j]
        work[i] = s / LU[i][i]
    for i in range(n - 1, -1, -1):
        s = work[i]
        for j in range(i + 1, n):
            s -= LU[j][i] * work[j]
        work[i] = s
    x = [0.0] * n
    for i in range(n):
        x[perm[i]] = work[i]
    return x


def _matvec(A, x):
    return [sum(A[i][j] * x[j] for j in range(len(x))) if len(x) else 0.0 for i in range(len(A))]


def _matvec_t(A, x):
    rows = len(A)
    cols = len(A[0]) if rows else 0
    out = []
    for j in range(cols):
        s = 0.0
        for i in range(rows):
            s += A[i][j] * x[i]
        out.append(s)
    return out


def _rows(M, rows, cols):
    M = np.asarray(M, dtype=float).reshape(rows, cols)
    return [list(map(float, r)) for r in M]


def _task_vector(full, task_rows):
    return [float(full[r]) for r in task_rows]


def _task_matrix(full, task_rows, nv):
    full = np.asarray(full, dtype=float).reshape(nv, -1)
    return [list(map(float, full[r])) for r in task_rows]


class _JFactor:
    """J^+ of an NT x NJ Jacobian: J^-1 when square, J^T (J J^T)^-1 when redundant (NT < NJ), where
    J J^T squares the condition number and so the rcond_min it is held to."""

    def __init__(self, J, rcond_min):
        self.J = [list(r) for r in J]
        nt, nj = len(J), len(J[0])
        self.redundant = nt < nj
        if self.redundant:
            A = []
            for i in range(nt):
                row = []
                for j in range(nt):
                    s = 0.0
                    for k in range(nj):
                        s += J[i][k] * J[j][k]
                    row.append(s)
                A.append(row)
            rcond_min = rcond_min * rcond_min
        else:
            A = [list(r) for r in J]
        self.status, self.LU, self.perm = _lu(A, rcond_min)

    def solve(self, b):
        """J^+ b."""
        if self.redundant:
            return _matvec_t(self.J, _lu_solve(self.LU, self.perm, b))
        return _lu_solve(self.LU, self.perm, b)

    def solve_transposed(self, y):
        """J^+T y."""
        if self.redundant:
            return _lu_solve(self.LU, self.perm, _matvec(self.J, y))
        return _lu_solve_transposed(self.LU, self.perm, y)


SO3_SMALL = 1e-4   # below this angle (rad) sin(t)/t and (1 - cos t)/t^2 come from their series


def _so3_exp(w):
    """exp([w]x) by Rodrigues' formula (flexarm_so3_exp), as a 3 x 3 list of rows."""
    t2 = w[0] * w[0] + w[1] * w[1] + w[2] * w[2]
    t = math.sqrt(t2)
    if t < SO3_SMALL:
        a, b = 1.0 - t2 / 6.0, 0.5 - t2 / 24.0
    else:
        a, b = math.sin(t) / t, (1.0 - math.cos(t)) / t2
    return [[1.0 - b * (w[1] * w[1] + w[2] * w[2]), b * w[0] * w[1] - a * w[2], b * w[0] * w[2] + a * w[1]],
            [b * w[0] * w[1] + a * w[2], 1.0 - b * (w[0] * w[0] + w[2] * w[2]), b * w[1] * w[2] - a * w[0]],
            [b * w[0] * w[2] - a * w[1], b * w[1] * w[2] + a * w[0], 1.0 - b * (w[0] * w[0] + w[1] * w[1])]]


def _so3_log(R):
    """log(R) as a rotation vector, |w| in [0, pi] (flexarm_so3_log): the angle by atan2 of the
    antisymmetric and symmetric parts; near pi the axis from the symmetric part."""
    v = [(R[2][1] - R[1][2]) / 2.0, (R[0][2] - R[2][0]) / 2.0, (R[1][0] - R[0][1]) / 2.0]
    s = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    c = (R[0][0] + R[1][1] + R[2][2] - 1.0) / 2.0
    t = math.atan2(s, c)
    if c > -0.5:
        scale = 1.0 + s * s / 6.0 if s < SO3_SMALL else t / s
        return [scale * v[0], scale * v[1], scale * v[2]]
    one_c = 1.0 - c
    d = [R[i][i] - c for i in range(3)]
    k = 0
    for i in range(3):
        if d[i] > d[k]:
            k = i
    n = [0.0, 0.0, 0.0]
    n[k] = math.sqrt(d[k] / one_c)
    for i in range(3):
        if i != k:
            n[i] = (R[i][k] + R[k][i]) / (2.0 * one_c * n[k])
    dot = n[0] * v[0] + n[1] * v[1] + n[2] * v[2]
    scale = -t if dot < 0.0 else t
    return [scale * n[0], scale * n[1], scale * n[2]]


def _mul(A, B):
    return [[A[i][0] * B[0][j] + A[i][1] * B[1][j] + A[i][2] * B[2][j] for j in range(3)] for i in range(3)]


def _mul_t(A, B):
    """A B^T"""
    return [[A[i][0] * B[j][0] + A[i][1] * B[j][1] + A[i][2] * B[j][2] for j in range(3)] for i in range(3)]


def _t_mul(A, B):
    """A^T B"""
    return [[A[0][i] * B[0][j] + A[1][i] * B[1][j] + A[2][i] * B[2][j] for j in range(3)] for i in range(3)]


def _split(T):
    """(R, p) of a 4 x 4 transform given as 16 values, row-major."""
    T = [float(x) for x in np.asarray(T, dtype=float).ravel()]
    return [T[4 * i:4 * i + 3] for i in range(3)], [T[3], T[7], T[11]]


def _join(R, p):
    return np.array([R[0][0], R[0][1], R[0][2], p[0], R[1][0], R[1][1], R[1][2], p[1],
                     R[2][0], R[2][1], R[2][2], p[2], 0.0, 0.0, 0.0, 1.0])


def transform_error(a, b):
    """(p_a - p_b, log(R_a R_b^T)) of two 4 x 4 transforms (flexarm_transform_error)."""
    Ra, pa = _split(a)
    Rb, pb = _split(b)
    return [pa[i] - pb[i] for i in range(3)] + _so3_log(_mul_t(Ra, Rb))


def transform_coordinates(T):
    """A pose's six task coordinates (p, log R) (flexarm_transform_coordinates)."""
    R, p = _split(T)
    return np.array(p + _so3_log(R))


def coordinates_transform(c):
    """The 4 x 4 transform (16 values, row-major) of six task coordinates (p, rotation vector)."""
    c = [float(v) for v in c]
    return _join(_so3_exp(c[3:6]), c[:3])


def _blended_error(mu, measured, rigid, desired):
    """The eq. 50 error of a spatial arm: position mu p + (1 - mu) p_r, orientation
    exp(mu log(R R_r^T)) R_r, against the desired pose (FX(blended_error))."""
    Rm, pm = _split(measured)
    Rr, pr = _split(rigid)
    w = _so3_log(_mul_t(Rm, Rr))
    w = [w[i] * mu for i in range(3)]
    p = [mu * pm[i] + (1.0 - mu) * pr[i] for i in range(3)]
    return transform_error(_join(_mul(_so3_exp(w), Rr), p), desired)


def _quintic(t, T):
    """The rest-to-rest quintic 10 r^3 - 15 r^4 + 6 r^5, r = t / T clamped to [0, 1], and its
    first two time derivatives."""
    r = t / T
    if not (r > 0.0):
        return 0.0, 0.0, 0.0
    if r >= 1.0:
        return 1.0, 0.0, 0.0
    return (r * r * r * (10.0 + r * (-15.0 + 6.0 * r)), r * r * (30.0 + r * (-60.0 + 30.0 * r)) / T,
            r * (60.0 + r * (-180.0 + 120.0 * r)) / (T * T))


def _back_and_forth(t, T_move, T_rest, n_moves):
    """The path parameter of n_moves quintics alternately 0 -> 1 and 1 -> 0, each followed by a
    rest; after the last it holds where that move ended."""
    period = T_move + T_rest
    k = int(math.floor(t / period)) if t > 0.0 else 0
    if k >= n_moves:
        return (1.0 if n_moves % 2 == 1 else 0.0), 0.0, 0.0
    s, sd, sdd = _quintic(t - k * period, T_move)
    return (s, sd, sdd) if k % 2 == 0 else (1.0 - s, -sd, -sdd)


def _shaped_back_and_forth(t, tr):
    """flexarm_shaped_back_and_forth: the blend convolved with the trajectory's shaper, the
    impulses summed in their order (as the C)."""
    n = tr.shaper_impulses
    if n == 0:
        return _back_and_forth(t, tr.move_time, tr.rest_time, tr.moves)
    lam = lamd = lamdd = 0.0
    for i in range(n):
        a = float(tr.shaper_amplitude[i])
        s, sd, sdd = _back_and_forth(t - float(tr.shaper_time[i]), tr.move_time, tr.rest_time, tr.moves)
        lam += a * s
        lamd += a * sd
        lamdd += a * sdd
    return lam, lamd, lamdd


def _shaper_valid(tr):
    """flexarm_shaper_valid: 0 to SHAPER_MAX impulses, finite, times from 0 in order, amplitudes
    summing to 1 (to 1e-6)."""
    n = tr.shaper_impulses
    if not (0 <= n <= SHAPER_MAX):
        return False
    total, previous = 0.0, 0.0
    for i in range(n):
        a, t = float(tr.shaper_amplitude[i]), float(tr.shaper_time[i])
        if not (math.isfinite(a) and math.isfinite(t) and t >= previous):
            return False
        previous = t
        total += a
    return n == 0 or abs(total - 1.0) <= 1e-6


def _status_on_arithmetic(status, empty):
    """Where the C computes on with an infinity or a NaN, Python's math raises (cos(inf), x / 0,
    exp overflow): return the status the C returns on that path, with `empty(self)` as the result
    (the state is committed only at the end of each function, so it is left as it was)."""
    def wrap(method):
        @functools.wraps(method)
        def run(self, *args):
            try:
                return method(self, *args)
            except (ArithmeticError, ValueError):
                return status, empty(self)
        return run
    return wrap


def _checked(d):
    """(OK, d) if the desired point is finite, else the C's (ERR_NONFINITE_RESULT, zeros)."""
    if _finite(d.rho) and _finite(d.rhodot) and _finite(d.rhoddot):
        return OK, d
    return ERR_NONFINITE_RESULT, Desired(npose=len(d.rho), nv=len(d.rhodot))


class Controller:
    """The controllers of one Arm, with the functions and structures of NAME_control.h.

    Sizes: NQ = NJ + NE coordinates, NT task rows of NV task coordinates (3 planar, 6 spatial), a
    pose's NPOSE values (3, or 16: the 4 x 4 transform), NE1 = max(NE, 1) and NJ3 = max(NJ, NV)
    for the arrays that would otherwise be empty or too short. The structures come from the factories
    ControlParams(), ControlState(), Measurement(...), Desired(...) and Trajectory(...), sized for
    the arm. control_init, inverse_kinematics, control_step and trajectory_point return a status
    (OK or one of the ERR_ codes) as the C does; on an error tau is zero and the state is left as
    it was. plant_dynamics raises the model's ModelError instead (the C's ERR_PLANT).
    """

    (OK, ERR_NONFINITE_INPUT, ERR_BAD_PARAMETERS, ERR_IK_UNREACHABLE, ERR_IK_NOT_CONVERGED,
     ERR_SINGULAR_JACOBIAN, ERR_NONFINITE_RESULT, ERR_PLANT) = (
        OK, ERR_NONFINITE_INPUT, ERR_BAD_PARAMETERS, ERR_IK_UNREACHABLE, ERR_IK_NOT_CONVERGED,
        ERR_SINGULAR_JACOBIAN, ERR_NONFINITE_RESULT, ERR_PLANT)
    MODE_FIXED, MODE_FIXED_FULL, MODE_ADAPTIVE, MODE_LQG = MODE_FIXED, MODE_FIXED_FULL, MODE_ADAPTIVE, MODE_LQG
    LQG_MAX = LQG_MAX
    TRAJ_TASK_QUINTIC, TRAJ_JOINT_QUINTIC = TRAJ_TASK_QUINTIC, TRAJ_JOINT_QUINTIC
    GAUGES = GAUGES

    def __init__(self, arm):
        self.arm = arm
        self.model = model = arm.model
        self.NQ, self.NJ, self.NE, self.NP, self.NB = model.NQ, model.NJ, model.NE, model.NP, model.NB
        self.NT = len(arm.task_rows)
        self.SPATIAL = arm.spatial
        self.NV, self.NPOSE = (6, 16) if arm.spatial else (3, 3)
        self.NE1, self.NJ3 = max(self.NE, 1), max(self.NJ, self.NV)
        if arm.spatial:    # poses as flat 16-value transforms
            self._tip_pose = lambda p, q: np.asarray(model.tip_transform(p, q), dtype=float).ravel()
            self._rigid_tip_pose = lambda p, th: np.asarray(model.rigid_tip_transform(p, th), dtype=float).ravel()
        else:
            self._tip_pose, self._rigid_tip_pose = model.tip_pose, model.rigid_tip_pose
        self.TASK_ROWS = arm.task_rows
        self.K_EE, self.D_EE = arm.K_ee, arm.D_ee
        self.GAUGE_POSITIONS = arm.gauge_positions
        self.DEFAULT_MODEL = model.Params()     # the spec's runtime values

    def ControlParams(self):
        return ControlParams(self.arm.defaults, self.model.Params(),
                             self.model.rigid_parameters(self.model.Params()), self.NQ)

    def ControlState(self):
        return ControlState(self.NJ, self.NT, self.NE1, self.NP)

    def Measurement(self, theta=None, thetadot=None, rho=None, rhodot=None, q_e=None, q_edot=None):
        return Measurement(self.NJ, self.NE1, theta, thetadot, rho, rhodot, q_e, q_edot, self.NPOSE, self.NV)

    def Desired(self, rho=None, rhodot=None, rhoddot=None):
        return Desired(rho, rhodot, rhoddot, self.NPOSE, self.NV)

    def pose_error(self, a, b):
        """The error of pose a against pose b in the NV task coordinates: a - b, or a spatial
        arm's (p_a - p_b, log(R_a R_b^T))."""
        if self.SPATIAL:
            return transform_error(a, b)
        return [float(a[i]) - float(b[i]) for i in range(3)]

    def Trajectory(self, kind, start, end, move_time, rest_time=0.0, moves=1, shaper_amplitude=(),
                   shaper_time=()):
        return Trajectory(self.NJ3, kind, start, end, move_time, rest_time, moves, shaper_amplitude,
                          shaper_time)

    def control_init(self, p, s, theta0):
        """Check the parameters and start the state at joint angles theta0 (the warm start), with
        alpha_hat = alpha0 and the estimator at rest; a status."""
        if p.mode not in (MODE_FIXED, MODE_FIXED_FULL, MODE_ADAPTIVE, MODE_LQG):
            return ERR_BAD_PARAMETERS
        nj, nq = self.NJ, self.NQ
        entries = p.lqg_entries
        if p.mode == MODE_LQG and (not 1 <= entries <= LQG_MAX
                                   or not _finite(np.asarray(p.lqg_theta)[:entries * nj])
                                   or not _finite(np.asarray(p.lqg_K)[:entries * nj * 2 * nq])
                                   or not _finite(np.asarray(p.lqg_L)[:entries * 4 * nq * nq])
                                   or not _finite(np.asarray(p.lqg_A)[:entries * 4 * nq * nq])):
            return ERR_BAD_PARAMETERS
        if not all(_finite(x) for x in (p.Kp, p.Kd, p.Lambda, p.alpha0, p.Gamma, p.Kn)) or not math.isfinite(p.mu) \
                or not (p.dt > 0.0) or not math.isfinite(p.dt) or not (p.ik_tolerance > 0.0) \
                or p.ik_max_iterations < 1 or not (p.ik_damping >= 0.0) or not (p.rcond_min >= 0.0):
            return ERR_BAD_PARAMETERS
        if np.any(np.asarray(p.Gamma) < 0.0) or np.any(np.asarray(p.Kn) < 0.0) \
                or not all(a in (0, 1) for a in p.adapt):
            return ERR_BAD_PARAMETERS
        if not _finite(theta0):
            return ERR_NONFINITE_INPUT
        s.alpha_hat = np.array(p.alpha0, dtype=float)
        s.theta_warm = np.array(theta0, dtype=float)
        s.tau_ff, s.tau_fb = np.zeros(self.NJ), np.zeros(self.NJ)
        s.q_ed, s.q_ed_dot = np.zeros(self.NE1), np.zeros(self.NE1)
        s.s_mu, s.error_mu = np.zeros(self.NT), np.zeros(self.NT)
        s.lqg_dx = np.zeros(2 * self.NQ)
        s.steps = 0
        return OK

    @_status_on_arithmetic(ERR_IK_NOT_CONVERGED, lambda self: np.zeros(self.NJ))
    def inverse_kinematics(self, p, rho, theta_warm):
        """(status, theta): the rigid inverse kinematics F_r^-1(rho) of the arm's kind, the solution
        nearest theta_warm: "angle" theta_1 = phi; "planar2" and "planar3" the closed form of the
        2R triangle (for three joints of the wrist point rho - R(phi) d3, then theta_3 = phi -
        theta_1 - theta_2), theta_1 and theta_2 within pi of the warm start, the elbow branch
        nearer to it; "newton" damped least squares from the warm start (ERR_IK_NOT_CONVERGED
        past p.ik_max_iterations)."""
        nj, rows = self.NJ, self.TASK_ROWS
        if not _finite(rho) or not _finite(theta_warm):
            return ERR_NONFINITE_INPUT, np.zeros(nj)
        rho = [float(x) for x in rho]
        kind = self.arm.ik_kind
        if kind == "angle":
            return OK, np.array([rho[2]])
        warm = [float(x) for x in theta_warm]
        if kind == "newton":
            theta = list(warm)
            for it in range(p.ik_max_iterations + 1):
                err = self.pose_error(self._rigid_tip_pose(p.model, theta), rho)
                r = [err[rows[i]] for i in range(self.NT)]
                residual = 0.0
                for v in r:
                    if abs(v) > residual:
                        residual = abs(v)
                if not math.isfinite(residual):
                    return ERR_IK_NOT_CONVERGED, np.array(theta)
                if residual <= p.ik_tolerance:
                    return OK, np.array(theta)
                if it == p.ik_max_iterations:
                    break
                # theta -= J^T (J J^T + damping^2 I)^-1 r
                J = _task_matrix(self.model.rigid_jacobian(p.model, theta), rows, self.NV)
                A = []
                for i in range(self.NT):
                    row = []
                    for j in range(self.NT):
                        s = p.ik_damping * p.ik_damping if i == j else 0.0
                        for k in range(nj):
                            s += J[i][k] * J[j][k]
                        row.append(s)
                    A.append(row)
                status, LU, perm = _lu(A, 0.0)
                if status:   # undamped, at a singular pose
                    return ERR_SINGULAR_JACOBIAN, np.array(theta)
                step = _matvec_t(J, _lu_solve(LU, perm, r))
                theta = [theta[i] - step[i] for i in range(nj)]
            return ERR_IK_NOT_CONVERGED, np.array(theta)
        g = self.arm.ik_geometry
        if kind == "planar3":
            cphi, sphi = math.cos(rho[2]), math.sin(rho[2])
            tx = rho[0] - (cphi * g["d3x"] - sphi * g["d3y"]) - g["bx"]
            ty = rho[1] - (sphi * g["d3x"] + cphi * g["d3y"]) - g["by"]
        else:
            tx = rho[0] - g["bx"]
            ty = rho[1] - g["by"]
        c2 = (tx * tx + ty * ty - g["l1sq"] - g["l2sq"]) / g["two_l1l2"]
        if c2 > g["reach_hi"] or c2 < g["reach_lo"]:
            return ERR_IK_UNREACHABLE, np.zeros(nj)
        c2 = 1.0 if c2 > 1.0 else (-1.0 if c2 < -1.0 else c2)
        beta = math.acos(c2)
        best, cand = 0.0, None
        for branch in range(2):
            t2 = (beta if branch == 0 else -beta) - g["a2"] + g["a1"]
            ex = g["d1x"] + math.cos(t2) * g["d2x"] - math.sin(t2) * g["d2y"]
            ey = g["d1y"] + math.sin(t2) * g["d2x"] + math.cos(t2) * g["d2y"]
            t1 = math.atan2(ty, tx) - math.atan2(ey, ex)
            sol = [warm[0] + _wrap(t1 - warm[0]), warm[1] + _wrap(t2 - warm[1])]
            if kind == "planar3":
                sol.append(rho[2] - sol[0] - sol[1])
            dist = 0.0
            for i in range(nj):
                dist += (sol[i] - warm[i]) * (sol[i] - warm[i])
            if cand is None or dist < best:
                best, cand = dist, sol
        return OK, np.array(cand)

    def _static_deflection(self, p, theta):
        """(status, q): the arm at theta deflected by its own weight, q = (theta, q_es) with
        K_ee q_es = -g_e(theta, 0); its tip is the eq. 50 blend's rigid end, so that a
        gravity-loaded arm at rest has its mu-tip output at its real tip for every mu."""
        NJ = self.NJ
        q = np.concatenate([np.asarray(theta, dtype=float), np.zeros(self.NE)])
        g = self.model.gravity(p.model, q)
        status, q_e = self._stiffness_solve(p, [-float(v) for v in g[NJ:]])
        if status:
            return status, None
        q[NJ:] = q_e
        return OK, q

    def _stiffness_solve(self, p, rhs):
        """(status, q): K_ee q = rhs (FX(stiffness_solve)): the elastic coordinates that balance
        the generalised forces -rhs (the static deflection, MODE_LQG's quasi-static one)."""
        NJ = self.NJ
        K_ee = self.model.stiffness(p.model)[NJ:, NJ:]
        status, LU, perm = _lu([list(map(float, row)) for row in K_ee], 0.0)
        if status:
            return ERR_NONFINITE_RESULT, None
        return OK, _lu_solve(LU, perm, rhs)

    def _rest_gravity(self, p, q_static, theta_t, ft, J, alpha):
        """The fixed modes' correction making the feedforward's gravity at rest the arm's own:
        g_theta(q_static) - (J^T J_t^+T g_r(theta_t) + a redundant arm's null-space part), the
        rigid robot's links being straight where the real ones sag (FX(rest_gravity))."""
        NJ = self.NJ
        g = self.model.gravity(p.model, q_static)
        zero = [0.0] * NJ
        g_r = [float(v) for v in self.model.rigid_regressor_product(p.model, theta_t, zero, zero, zero, alpha)]
        z = ft.solve_transposed(g_r)
        mapped = _matvec_t(J, z)
        if ft.redundant:
            task_part = _matvec_t(ft.J, z)
            mapped = [mapped[i] + (g_r[i] - task_part[i]) for i in range(NJ)]
        return [float(g[i]) - mapped[i] for i in range(NJ)]

    def _estimator_step(self, p, s, m, fj, Je, tau_d):
        """Eq. 12 without C_e, Mhat_ee q_edd + D_ee q_ed_dot + K_ee q_ed = -J_e^T J_theta^+T tau_d, by one
        backward-Euler step (stable at any sample time, unlike an explicit step against the stiff
        elastic modes), with Mhat_ee = M_ee - M_te^T M_tt^-1 M_te at the measured q (eq. 9);
        (status, q_ed, q_ed_dot) of the next period. Only for NE > 0."""
        NJ, NE, NQ = self.NJ, self.NE, self.NQ
        q = np.concatenate([m.theta, m.q_e[:NE]])
        M = _rows(self.model.mass_matrix(p.model, q), NQ, NQ)
        Mtt = [row[:NJ] for row in M[:NJ]]
        status, LUt, perm_t = _lu(Mtt, 0.0)
        if status:
            return ERR_NONFINITE_RESULT, None, None
        X = [[0.0] * NE for _ in range(NJ)]   # M_tt^-1 M_te
        for j in range(NE):
            col = _lu_solve(LUt, perm_t, [M[i][NJ + j] for i in range(NJ)])
            for i in range(NJ):
                X[i][j] = col[i]
        f = _matvec_t(Je, fj.solve_transposed([float(x) for x in tau_d]))
        dt = p.dt
        K_ee = self.model.stiffness(p.model)[NJ:, NJ:]   # as the C's tables, or its kernels where
        D_ee = self.model.damping(p.model)[NJ:, NJ:]     # a runtime parameter changes K or D
        A, rhs = [], []
        for i in range(NE):
            r = 0.0
            row = []
            for j in range(NE):
                mhat = M[NJ + i][NJ + j]
                for k in range(NJ):
                    mhat -= M[k][NJ + i] * X[k][j]
                row.append(mhat + dt * D_ee[i, j] + dt * dt * K_ee[i, j])
                r += mhat * s.q_ed_dot[j] - dt * K_ee[i, j] * s.q_ed[j]
            A.append(row)
            rhs.append(r - dt * f[i])
        status, LUa, perm_a = _lu(A, 0.0)
        if status:
            return ERR_NONFINITE_RESULT, None, None
        qd_next = _lu_solve(LUa, perm_a, rhs)
        q_next = [s.q_ed[i] + dt * qd_next[i] for i in range(NE)]
        if not (_finite(q_next) and _finite(qd_next)):
            return ERR_NONFINITE_RESULT, None, None
        return OK, q_next, qd_next

    def _self_motion_damping(self, p, m, J):
        """(status, tau_n): a redundant arm's self-motion, which no task error sees, damped in the
        dynamically consistent null space of the task (Khatib 1987), tau_n = -N^T Kn N thetadot
        with N = I - Jbar J, Jbar = M^-1 J^T (J M^-1 J^T)^-1, M = M_tt(theta, 0): tau_n
        accelerates no task row, and its symmetric part N^T Kn N is positive semidefinite at
        every pose, so it only takes energy out (-(I - J^T Jbar^T) Kn thetadot, the damping of
        before, fed a 13.5 Hz elastic mode at poses where its symmetric part was indefinite)."""
        NJ, NT = self.NJ, self.NT
        q = np.concatenate([np.asarray(m.theta, dtype=float), np.zeros(self.NE)])
        M = _rows(self.model.mass_matrix(p.model, q), self.NQ, self.NQ)
        status, LU, perm = _lu([list(row[:NJ]) for row in M[:NJ]], 0.0)
        if status:
            return ERR_NONFINITE_RESULT, None
        X = [_lu_solve(LU, perm, [J[j][i] for i in range(NJ)]) for j in range(NT)]   # M^-1 J^T, by columns
        A = [[sum(J[i][k] * X[j][k] for k in range(NJ)) for j in range(NT)] for i in range(NT)]
        status, LUa, perm_a = _lu(A, p.rcond_min * p.rcond_min)   # like J J^T: squared condition
        if status:
            return ERR_SINGULAR_JACOBIAN, None
        thetadot = [float(v) for v in m.thetadot]
        r = _lu_solve(LUa, perm_a, _matvec(J, thetadot))            # N thetadot = thetadot - Jbar J thetadot
        w = [float(p.Kn[i]) * (thetadot[i] - sum(X[j][i] * r[j] for j in range(NT)))
             for i in range(NJ)]
        y = _lu_solve(LU, perm, w)
        y = _matvec_t(J, _lu_solve(LUa, perm_a, _matvec(J, y)))
        return OK, [y[i] - w[i] for i in range(NJ)]

    def _motion_rows(self, p, q, qd, thetaddot):
        """Every row of M(q) (thetaddot, 0) + C(q, qd) qd + g(q) (FX(motion_rows)): the arm's inverse
        dynamics with the elastic coordinates not accelerating."""
        NJ, NQ, model = self.NJ, self.NQ, self.model
        M = _rows(model.mass_matrix(p.model, q), NQ, NQ)
        h = [float(v) for v in model.bias(p.model, q, qd)]
        if self.arm.gravity:
            g = [float(v) for v in model.gravity(p.model, q)]
            h = [h[i] + g[i] for i in range(NQ)]
        out = []
        for i in range(NQ):
            r = h[i]
            for j in range(NJ):
                r += M[i][j] * thetaddot[j]
            out.append(r)
        return out

    def _lqg_step(self, p, s, m, d):
        """MODE_LQG (FX(lqg_step)): theta_r = F_r^-1(rho_d) nearest the last theta_d, its rates by
        J^+; the quasi-static deflection q_ed of that motion (_motion_rows) and the joints led by
        its tip offset, theta_d = theta_r - J^+ J_e q_ed, so that F(theta_d, q_ed) = rho_d to first
        order; the arm's inverse dynamics there as the feedforward; the desired state
        x_d = (theta_d, q_ed, thetadot_d, 0), and at the schedule's entry nearest theta_d the
        Kalman correction dx = dx_pred + L (x_m - x_d - dx_pred) of the measured state x_m,
        tau = tau_ff - K dx and the prediction A dx."""
        NJ, NE, NQ, NT, rows, model = self.NJ, self.NE, self.NQ, self.NT, self.TASK_ROWS, self.model
        NX = 2 * NQ
        zero = np.zeros(NJ)
        status, theta_d = self.inverse_kinematics(p, d.rho, s.theta_warm)
        if status:
            return status, zero
        theta_d = [float(x) for x in theta_d]
        ft = _JFactor(_task_matrix(model.rigid_jacobian(p.model, theta_d), rows, self.NV), p.rcond_min)
        if ft.status:
            return ERR_SINGULAR_JACOBIAN, zero
        thetadot_d = ft.solve(_task_vector(d.rhodot, rows))
        Jdot = _task_matrix(model.rigid_jacobian_dot(p.model, theta_d, thetadot_d), rows, self.NV)
        rdd = _task_vector(d.rhoddot, rows)
        tmp = _matvec(Jdot, thetadot_d)
        thetaddot_d = ft.solve([rdd[i] - tmp[i] for i in range(NT)])
        theta_r, theta_d = theta_d, list(theta_d)
        qd = thetadot_d + [0.0] * NE
        q_ed = []
        if NE:   # the deflection the motion and the weight bend the links to, quasi-statically
            r = self._motion_rows(p, theta_r + [0.0] * NE, qd, thetaddot_d)
            status, q_ed = self._stiffness_solve(p, [-r[NJ + i] for i in range(NE)])
            if status:
                return status, zero
            # the joints lead by its tip offset, so that F(theta_d, q_ed) = rho_d to first order
            Je = _task_matrix(model.jacobians(p.model, theta_r + [0.0] * NE)[1], rows, self.NV)
            lead = ft.solve(_matvec(Je, q_ed))
            theta_d = [theta_r[i] - lead[i] for i in range(NJ)]
        tau_ff = self._motion_rows(p, theta_d + list(q_ed), qd, thetaddot_d)[:NJ]
        x_d = theta_d + list(q_ed) + thetadot_d + [0.0] * NE
        best, entry = 0.0, 0
        for j in range(p.lqg_entries):   # the entry nearest theta_d
            dist = 0.0
            for i in range(NJ):
                delta = theta_d[i] - float(p.lqg_theta[j * NJ + i])
                dist += delta * delta
            if j == 0 or dist < best:
                best, entry = dist, j
        K = _rows(np.asarray(p.lqg_K)[entry * NJ * NX:(entry + 1) * NJ * NX], NJ, NX)
        L = _rows(np.asarray(p.lqg_L)[entry * NX * NX:(entry + 1) * NX * NX], NX, NX)
        A = _rows(np.asarray(p.lqg_A)[entry * NX * NX:(entry + 1) * NX * NX], NX, NX)
        dx_pred = [float(v) for v in s.lqg_dx]
        y = [float(v) for v in m.theta] + [float(v) for v in m.q_e[:NE]] \
            + [float(v) for v in m.thetadot] + [float(v) for v in m.q_edot[:NE]]
        r = [y[i] - x_d[i] - dx_pred[i] for i in range(NX)]
        dx = _matvec(L, r)
        dx = [dx[i] + dx_pred[i] for i in range(NX)]
        tau_fb = [-v for v in _matvec(K, dx)]
        if not (_finite(tau_ff) and _finite(tau_fb) and _finite(dx)):
            return ERR_NONFINITE_RESULT, zero
        s.lqg_dx = np.array(_matvec(A, dx))
        err = self.pose_error(m.rho, d.rho)
        s.error_mu = np.array([err[r_] for r_ in rows])
        s.s_mu = np.array([float(m.rhodot[r_]) - float(d.rhodot[r_]) for r_ in rows])
        tau = np.array([tau_ff[i] + tau_fb[i] for i in range(NJ)])
        s.tau_ff, s.tau_fb = np.array(tau_ff), np.array(tau_fb)
        s.theta_warm = np.array(theta_r)
        s.steps += 1
        return OK, tau

    @_status_on_arithmetic(ERR_NONFINITE_RESULT, lambda self: np.zeros(self.NJ))
    def control_step(self, p, s, t, m, d):
        """(status, tau) for one control period at time t; on an error tau is zero and s unchanged.

        theta_t = F_r^-1(rho) of the measured tip and thetadot_t = J_t^+ rhodot (section 4.2), with
        J_t = J_theta(theta_t, 0). The fictitious desired joint motion v = J_t^+ rhodot_r,
        a = J_t^+ (rhoddot_r - Jdot_t v) gives the feedforward tau_d = J_theta^T J_t^+T Y alpha_hat
        (eq. 27) and the feedback -J_theta^T fb:
        * fixed modes: rhodot_r = rhodot_d, fb = Kp rho~_mu + Kd rhodot~_mu (eq. 20), alpha_hat the
          known alpha0; MODE_FIXED takes rho_mu ~ mu rho + (1 - mu) F_r(theta) and
          J_theta(theta, 0) (eq. 50), MODE_FIXED_FULL rho_mu at the measured mu-scaled q_e,
          J_theta(theta, q_e) and desired points shifted by the estimated q_ed (eqs. 12-14);
        * MODE_ADAPTIVE: rhodot_r = rhodot_d - Lambda rho~_mu, s_mu = rhodot~_mu + Lambda rho~_mu,
          fb = Kd s_mu, and alpha_hat -= dt Gamma Y^T J_t^+ s_mu on the adapted entries (eqs. 44-49,
          eq. 50 simplifications).
        """
        NJ, NE, NP, NT, rows, model = self.NJ, self.NE, self.NP, self.NT, self.TASK_ROWS, self.model
        NV = self.NV
        zero = np.zeros(NJ)
        full = p.mode == MODE_FIXED_FULL
        adaptive = p.mode == MODE_ADAPTIVE
        if not all(_finite(x) for x in (m.theta, m.thetadot, m.rho, m.rhodot, d.rho, d.rhodot, d.rhoddot)) \
                or (full and not (_finite(m.q_e) and _finite(m.q_edot))) \
                or (p.mode == MODE_LQG and not (_finite(m.q_e) and _finite(m.q_edot))):
            return ERR_NONFINITE_INPUT, zero
        if p.mode == MODE_LQG:
            return self._lqg_step(p, s, m, d)
        sags = self.arm.gravity and NE > 0
        if sags:
            status, q_static = self._static_deflection(p, m.theta)
            if status:
                return status, zero
        status, theta_t = self.inverse_kinematics(p, m.rho, s.theta_warm)
        if status:
            return status, zero
        theta_t = [float(x) for x in theta_t]
        Jt = _task_matrix(model.rigid_jacobian(p.model, theta_t), rows, NV)
        ft = _JFactor(Jt, p.rcond_min)
        if ft.status:
            return ERR_SINGULAR_JACOBIAN, zero
        thetadot_t = ft.solve(_task_vector(m.rhodot, rows))
        Jdot_t = _task_matrix(model.rigid_jacobian_dot(p.model, theta_t, thetadot_t), rows, NV)
        mu = float(p.mu)
        if full:
            if not NE:
                return ERR_BAD_PARAMETERS, zero   # a rigid arm has no elastic estimator
            q = np.concatenate([m.theta, mu * m.q_e[:NE]])
            rho_mu = self._tip_pose(p.model, q)   # the mu-scaled deflection's tip
            q = np.concatenate([m.theta, m.q_e[:NE]])
            Jth3, Je_full = model.jacobians(p.model, q)
            Jth3, Je_full = _rows(Jth3, NV, NJ), _rows(Je_full, NV, NE)
            rhodot_mu = _matvec(Jth3, [float(x) for x in m.thetadot])
            shift_dot = _matvec(Je_full, [float(x) for x in m.q_edot[:NE]])
            rhodot_mu = [rhodot_mu[i] + mu * shift_dot[i] for i in range(NV)]   # eq. 5
            shift = _matvec(Je_full, [float(x) for x in s.q_ed[:NE]])
            shift_dot = _matvec(Je_full, [float(x) for x in s.q_ed_dot[:NE]])
            if self.SPATIAL:   # the desired pose shifted by the estimate
                err = transform_error(rho_mu, d.rho)
                e = [err[r] + (1.0 - mu) * shift[r] for r in rows]
            else:
                e = [float(rho_mu[r]) - (float(d.rho[r]) - (1.0 - mu) * shift[r]) for r in rows]
            edot = [rhodot_mu[r] - (float(d.rhodot[r]) - (1.0 - mu) * shift_dot[r]) for r in rows]
            J = [Jth3[r] for r in rows]
            Je = [Je_full[r] for r in rows]
            fj = _JFactor(J, p.rcond_min)
            if fj.status:
                return ERR_SINGULAR_JACOBIAN, zero
        else:
            if sags:
                rho_r = self._tip_pose(p.model, q_static)
            else:
                rho_r = self._rigid_tip_pose(p.model, m.theta)
            J3 = _rows(model.rigid_jacobian(p.model, m.theta), NV, NJ)
            rhodot_r = _matvec(J3, [float(x) for x in m.thetadot])
            if self.SPATIAL:
                err = _blended_error(mu, m.rho, rho_r, d.rho)
                e = [err[r] for r in rows]
            else:
                e = [mu * float(m.rho[r]) + (1.0 - mu) * float(rho_r[r]) - float(d.rho[r]) for r in rows]
            edot = [mu * float(m.rhodot[r]) + (1.0 - mu) * rhodot_r[r] - float(d.rhodot[r]) for r in rows]
            J = [J3[r] for r in rows]
        rd_task = _task_vector(d.rhodot, rows)
        rdd_task = _task_vector(d.rhoddot, rows)
        Kp, Kd, Lam = (_rows(x, NT, NT) for x in (p.Kp, p.Kd, p.Lambda))
        # the estimates of the adapted parameters and, read at every step, the run-time values
        # p.alpha0 of the known ones
        alpha_hat = [float(s.alpha_hat[j]) if adaptive and p.adapt[j] else float(p.alpha0[j])
                     for j in range(NP)]
        if adaptive:   # eq. 29
            smu = []
            for i in range(NT):
                le = ledot = 0.0
                for j in range(NT):
                    le += Lam[i][j] * e[j]
                    ledot += Lam[i][j] * edot[j]
                rd_task[i] -= le
                rdd_task[i] -= ledot
                smu.append(edot[i] + le)
        # fictitious joint rates at theta_t: eqs. 25-26 (fixed) or 44-45 (adaptive, reference rates)
        v = ft.solve(rd_task)
        tmp = _matvec(Jdot_t, v)
        a = ft.solve([rdd_task[i] - tmp[i] for i in range(NT)])
        # M_tt a + C_t v = Y alpha_hat (eq. 47) in every mode, so known parameters set at run time
        # count; the fixed modes need only the product (one kernel), the adaptive law Y (eq. 49)
        if adaptive:
            Y = _rows(model.rigid_regressor(p.model, theta_t, thetadot_t, v, a), NJ, NP)
            u = _matvec(Y, alpha_hat)
            fb = _matvec(Kd, smu)
            w = ft.solve(smu)   # eq. 49
            alpha_next = []
            for j in range(NP):
                g = 0.0
                for i in range(NJ):
                    g += Y[i][j] * w[i]
                alpha_next.append(alpha_hat[j] - p.dt * p.Gamma[j] * g if p.adapt[j] else alpha_hat[j])
            edot = smu   # logged as s_mu
        else:
            u = [float(x) for x in model.rigid_regressor_product(p.model, theta_t, thetadot_t, v, a, alpha_hat)]
            fb = []
            for i in range(NT):
                s_ = 0.0
                for j in range(NT):
                    s_ += Kp[i][j] * e[j] + Kd[i][j] * edot[j]
                fb.append(s_)   # eq. 20
            alpha_next = alpha_hat
        z = ft.solve_transposed(u)
        tau_ff = _matvec_t(J, z)
        tau_fb = [-x for x in _matvec_t(J, fb)]
        if NT < NJ:   # the part of u no task force carries, (I - J_t^T J_t^+T) u, as it is
            row_part = _matvec_t(Jt, z)
            tau_ff = [tau_ff[i] + (u[i] - row_part[i]) for i in range(NJ)]
            if any(float(k) != 0.0 for k in p.Kn):
                status, tau_n = self._self_motion_damping(p, m, J)
                if status:
                    return status, zero
                tau_fb = [tau_fb[i] + tau_n[i] for i in range(NJ)]
        if sags and not adaptive:
            correction = self._rest_gravity(p, q_static, theta_t, ft, J, alpha_hat)
            tau_ff = [tau_ff[i] + correction[i] for i in range(NJ)]
        if not (_finite(tau_ff) and _finite(tau_fb) and _finite(alpha_next)):
            return ERR_NONFINITE_RESULT, zero
        if full:
            status, q_next, qd_next = self._estimator_step(p, s, m, fj, Je, tau_ff)
            if status:
                return status, zero
            s.q_ed, s.q_ed_dot = np.array(q_next), np.array(qd_next)
        tau = np.array([tau_ff[i] + tau_fb[i] for i in range(NJ)])
        s.tau_ff, s.tau_fb = np.array(tau_ff), np.array(tau_fb)
        s.theta_warm = np.array(theta_t)
        s.alpha_hat = np.array(alpha_next, dtype=float)
        s.error_mu, s.s_mu = np.array(e), np.array(edot)
        s.steps += 1
        return OK, tau

    @_status_on_arithmetic(ERR_NONFINITE_RESULT, lambda self: self.Desired())
    def trajectory_point(self, tr, t):
        """(status, Desired) of a trajectory at time t: TRAJ_TASK_QUINTIC rho_d between two poses
        (eq. 52), TRAJ_JOINT_QUINTIC rho_d = F_r(theta_bar) with its rates J theta_bar' and
        J theta_bar'' + Jdot theta_bar' (eqs. 53-54), theta_bar a joint quintic."""
        if not (tr.move_time > 0.0) or not (tr.rest_time >= 0.0) or tr.moves < 1 or not math.isfinite(t) \
                or not (_finite(tr.start) and _finite(tr.end)) or not _shaper_valid(tr):
            return ERR_BAD_PARAMETERS, self.Desired()
        lam, lamd, lamdd = _shaped_back_and_forth(t, tr)
        if tr.kind == TRAJ_TASK_QUINTIC and self.SPATIAL:
            # the position a quintic line, the orientation R_0 exp(lam w), w = log(R_0^T R_1),
            # whose angular rate is lam' R_0 w
            start, end = [float(x) for x in tr.start[:6]], [float(x) for x in tr.end[:6]]
            R0 = _so3_exp(start[3:])
            w = _so3_log(_t_mul(R0, _so3_exp(end[3:])))
            axis = _matvec(R0, w)
            delta = [end[i] - start[i] for i in range(3)]
            p_ = [start[i] + lam * delta[i] for i in range(3)]
            R = _mul(R0, _so3_exp([lam * w[i] for i in range(3)]))
            return _checked(self.Desired(_join(R, p_), [lamd * v for v in delta] + [lamd * v for v in axis],
                                         [lamdd * v for v in delta] + [lamdd * v for v in axis]))
        if tr.kind == TRAJ_TASK_QUINTIC:
            delta = tr.end[:3] - tr.start[:3]
            return _checked(Desired(tr.start[:3] + lam * delta, lamd * delta, lamdd * delta))
        if tr.kind == TRAJ_JOINT_QUINTIC:
            NJ, model = self.NJ, self.model
            delta = tr.end[:NJ] - tr.start[:NJ]
            th, thd, thdd = tr.start[:NJ] + lam * delta, lamd * delta, lamdd * delta
            # rigid kinematics: no runtime parameter enters them, so the spec's values serve
            spec = self.DEFAULT_MODEL
            J = model.rigid_jacobian(spec, th)
            Jd = model.rigid_jacobian_dot(spec, th, thd)
            return _checked(self.Desired(self._rigid_tip_pose(spec, th), J @ thd, J @ thdd + Jd @ thd))
        return ERR_BAD_PARAMETERS, self.Desired()

    def plant_dynamics(self, t, x, u, plant=None):
        """xdot = (qd, qdd) of the plant, x = (q, qd), u = tau, with the runtime parameters
        `plant` (the model's Params; default the spec's values); raises model.ModelError like
        forward_dynamics."""
        x = np.asarray(x, dtype=float)
        plant = self.DEFAULT_MODEL if plant is None else plant
        return np.concatenate([x[self.NQ:],
                               self.model.forward_dynamics(plant, x[:self.NQ], x[self.NQ:], u)])

    def measure_ideal(self, x):
        """Ideal sensing: the Measurement of the plant state x = (q, qd), with rhodot = J_theta
        thetadot + J_e q_edot (eq. 3)."""
        NJ, NE = self.NJ, self.NE
        x = np.asarray(x, dtype=float)
        q, qd = x[:self.NQ], x[self.NQ:]
        Jt, Je = self.model.jacobians(self.DEFAULT_MODEL, q)   # kinematics: no runtime parameter
        rhodot = Jt @ qd[:NJ] + (Je @ qd[NJ:] if NE else 0.0)
        pad = np.zeros(self.NE1 - NE)
        return self.Measurement(q[:NJ], qd[:NJ], self._tip_pose(self.DEFAULT_MODEL, q), rhodot,
                                np.concatenate([q[NJ:], pad]), np.concatenate([qd[NJ:], pad]))

    def gauges(self, beam_name, curvature):
        """np.array([u(L), u'(L)]) of a beam's tip from the curvatures u''(x_i) at its GAUGES gauges
        (strain = -(thickness / 2) u''), by the least-squares cubic of section 7.1 (eq. 51).
        A spatial arm's: np.array([v(L), v'(L), w(L), w'(L), phi(L)]) from GAUGES readings per
        family the beam has (v'', w'', phi'), each plane by eq. 51, the twist by b1 x + b2 x^2."""
        if self.SPATIAL:
            return self._gauges_spatial(beam_name, curvature)
        G = self.arm.gauge_fits[beam_name]
        c = [float(x) for x in curvature]
        tip = []
        for row in G:
            s = row[0] * c[0]
            for i in range(1, len(row)):
                s += row[i] * c[i]
            tip.append(s)
        return np.array(tip)

    def _gauges_spatial(self, beam_name, readings):
        """flexarm_control.c's gauge_tip_spatial: a family the beam lacks reads nothing, tip zero."""
        G, T = self.arm.gauge_fits[beam_name], self.arm.gauge_twist_fits[beam_name]
        r = [float(x) for x in readings]
        tip = [0.0] * 5
        k = 0
        for f, present in enumerate(self.arm.gauge_families[beam_name]):
            if not present:
                continue
            for row, at in ((G[0], 2 * f), (G[1], 2 * f + 1)) if f < 2 else ((T, 4),):
                s = row[0] * r[k]
                for i in range(1, GAUGES):
                    s += row[i] * r[k + i]
                tip[at] = s
            k += GAUGES
        return np.array(tip)
