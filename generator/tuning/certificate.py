"""The stability certificate of a controller on an arm: its sampled-data closed loop, linearised
about rest at a pose and a payload (grid_point, spectral_radius); certified over a region when
the largest spectral radius there is below 1. The region and the search for its worst case are
search.py's; a Grid is the table of points a synthesis screens its candidates on.

At rest at joint angles theta0 (q0 = (theta0, 0), qd = 0, the desired point held there) the plant
linearises to
    M0 dqdd + D dqd + (K + dg/dq) dq = B dtau,           B = [1 0]^T,
and every mode's controller to a static linear feedback of the sampled state dtau = -F (dq, dqd),
a redundant arm's self-motion damping -N^T Kn N thetadot (N = I - Jbar J) included:
* fixed (eqs. 27 and 20 with eq. 50; the full form with its estimator held at rest): the PD
  -J^T (K_p e + K_d edot) with e = C_mu dq, edot = C_mu dqd, C_mu = [J_t, mu J_e] (the task rows,
  J_t = J_theta(theta0, 0), J_e = J_e(theta0, 0)), and the feedforward's gravity term
  J_theta^T J_theta(theta_t, 0)^-T g_r(theta_t) at theta_t = F_r^-1(rho(q)), which moves with the
  measured tip (its derivative G_ff, by central differences; zero without gravity); with gravity
  and elastic coordinates the fixed modes' feedforward gravity at rest is the controller's
  g_theta(theta, q_es(theta)) of the measured joints instead, and eq. 50's rigid end is the tip
  statically deflected, so that e = [J_t + (1 - mu) J_e dq_es/dtheta, mu J_e] dq (_error_map);
* adaptive (eqs. 44-48): v = -J^+ Lambda e and a = -J^+ Lambda edot (second-order terms dropped),
  so dtau = -J^T [Lambda_t Lambda edot + K_d (edot + Lambda e)] + G_ff dq with
  Lambda_t = J^+T M_tt(alpha) J^+ at the estimates alpha: certified both at alpha = 0 (the paper's
  start) and at the plant's own values; without gravity the estimates move at second order only,
  with it they are states of the loop (closed_loop).
The controller's functions (F_r, g_r, M_tt at the known parameters) are the nominal arm's, the
plant's (M, K, D, g, rho) those of the payload variant. The emitted loop samples x(t_k), computes
tau at once and holds it over the period (zero-order hold, no one-sample delay):
x_{k+1} = (Phi - Gamma F) x_k with Phi = e^{A dt}, Gamma = int_0^dt e^{As} B ds.
A redundant arm's self-motion (joint motion that moves no controlled task row) is not held by a
task-space law: where the null-space damping Kn damps it, its nj - nt positions have eigenvalues at
1, marginal, reported apart and left out of the spectral radius; with Kn = 0 it drifts, and the
loop is not certified. With gravity the adaptive law's estimates move at first order and are states
of the loop (their directions gravity does not see stay at 1, marginal too). With realistic sensing the loop carries the rate filters' states and the
gauge tip (filtered_loop); the encoders' quantisation and the gauge noise are not linear and are
left out.

Reproducibility (docs/commands/generate.md): the plant's sampling (expm), the loop's products
and its eigenvalues go through LAPACK and the BLAS, whose kernels differ by CPU, so a spectral
radius is known to ~1e-14 only (at worst ~1e-11 on the bundled arms). Each radius is rounded to
RADIUS_DIGITS significant digits (`canonical_radius`) before it is compared, maximised or
printed, ties go to the first in the search's order, and the decay rate is the MP logarithm of
the rounded radius: every decision of the synthesis is then a discrete choice that differs
between machines only when a radius lies within that noise of a rounding boundary (a chance of
about 1e-6, 1e-3 for the worst-known radii). The inputs that set the gains themselves (the
task-space inertia, the bandwidth bound) are computed in MP (flexarm.reproducible).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import FlexarmError
from ..model.analysis import central_difference, resting_deflection, rigid_pose, sampled_plant
from ..reproducible import MP, matrix, mpf, to_array, to_float

MARGINAL = 1e-7       # |lambda - 1| below which an eigenvalue is a redundant arm's self-motion
# Spectral radii are rounded to this many significant digits before anything compares or prints
# them (module docstring, reproducibility): LAPACK's eigenvalues differ by CPU kernel by ~1e-14
# (at worst ~1e-11 on the bundled arms).
RADIUS_DIGITS = 8
DIFFERENCE_STEP = 1e-6  # rad (or modal coordinate) of the central differences of g and tau_ff
IK_ITERATIONS = 20


class CertificateError(FlexarmError):
    """The grid cannot be linearised (in words)."""


@dataclass(frozen=True)
class Gains:
    """A controller's gains as matrices of the task rows."""
    mode: str            # "fixed", "fixed_full" or "adaptive"
    mu: float
    Kp: np.ndarray
    Kd: np.ndarray
    Lambda: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    Kn: np.ndarray = field(default_factory=lambda: np.zeros(0))   # NJ, a redundant arm's
    Gamma: np.ndarray = field(default_factory=lambda: np.zeros(0))  # NP, 0 where not adapted
    lqg: object = None   # lqg.LqgDesign: the lqg mode's schedule

    @classmethod
    def of_lqg(cls, design) -> "Gains":
        """The lqg law's gains: its schedule (lqg.LqgDesign) and no task-space matrices."""
        empty = np.zeros((0, 0))
        return cls("lqg", 0.0, empty, empty, lqg=design)

    def as_dict(self) -> dict:
        if self.mode == "lqg":
            return {"mode": "lqg", "lqg": self.lqg.weights.as_dict()}
        out = {"mode": self.mode, "mu": float(self.mu), "Kd": self.Kd.tolist()}
        if self.Kn.size and np.any(self.Kn):
            out["null_damping"] = self.Kn.tolist()
        if self.mode == "adaptive":
            out["Lambda"] = self.Lambda.tolist()
        else:
            out["Kp"] = self.Kp.tolist()
        return out


@dataclass
class Certificate:
    """The spectral radius of the linearised sampled-data closed loop at every pose and payload
    scale of a table (radii[pose][payload]) and, where a search went beyond it (search.py), its
    worst point there; certified when the largest is below 1. region and method: what a search
    covered and how (None for a table alone)."""
    radii: list
    poses: list
    payload_scales: list
    sample_rate: float
    marginal_modes: int = 0          # eigenvalues at 1 left out (self-motion, unseen estimates)
    undamped_self_motion: bool = False   # a redundant arm without null_damping: it drifts
    beyond_table: tuple = None       # (pose, payload scale, radius): the worst point off the table
    region: object = None            # search.Region
    method: dict = None              # search's counts and words

    @property
    def max_spectral_radius(self) -> float:
        if not self.radii and not self.beyond_table:
            raise CertificateError("an empty certificate: no point was evaluated")
        table = max((max(row) for row in self.radii), default=0.0)
        return float(max(table, self.beyond_table[2]) if self.beyond_table else table)

    @property
    def certified(self) -> bool:
        complete = self.method is None or self.method.get("complete", True)
        return self.max_spectral_radius < 1.0 and not self.undamped_self_motion and complete

    @property
    def worst(self):
        """(pose, payload scale) of the largest spectral radius (the table's first on a tie)."""
        cells = [(i, j) for i in range(len(self.poses)) for j in range(len(self.payload_scales))]
        if not cells and not self.beyond_table:
            raise CertificateError("an empty certificate: no point was evaluated")
        if cells:
            i, j = max(cells, key=lambda ij: self.radii[ij[0]][ij[1]])
            if not self.beyond_table or self.radii[i][j] >= self.beyond_table[2]:
                return self.poses[i], self.payload_scales[j]
        return self.beyond_table[0], self.beyond_table[1]

    def claim_words(self) -> str:
        """The region the certificate claims, in words: the search's, or the table's points."""
        if self.region is not None:
            return self.region.words()
        return (f"a table of {len(self.poses)} poses x payloads "
                f"x{', x'.join(f'{s:g}' for s in self.payload_scales)}")

    def search_words(self) -> str:
        """How the region was searched, in words."""
        return self.method["words"] if self.method else "the table's points only, no search beyond them"

    @property
    def decay_rate(self) -> float:
        """The slowest mode's decay rate (1/s) at the worst point, -ln(rho) * sample rate:
        negative when a mode grows."""
        rho = self.max_spectral_radius
        return to_float(-MP.log(mpf(rho)) * mpf(self.sample_rate)) if rho > 0 else math.inf

    @property
    def decay_rate_json(self):
        """decay_rate, None where it is infinite (JSON has no Infinity)."""
        return self.decay_rate if math.isfinite(self.decay_rate) else None

    def as_dict(self) -> dict:
        pose, scale = self.worst
        return {"max_spectral_radius": self.max_spectral_radius, "certified": self.certified,
                "worst_pose": [float(v) for v in pose], "worst_payload_scale": float(scale),
                "decay_rate_per_s": self.decay_rate_json, "sample_rate_hz": self.sample_rate,
                "poses": [[float(v) for v in p] for p in self.poses],
                "payload_scales": [float(s) for s in self.payload_scales],
                "spectral_radii": [[float(r) for r in row] for row in self.radii],
                "marginal_modes": self.marginal_modes,
                "undamped_self_motion": self.undamped_self_motion,
                "region": self.region.as_dict() if self.region is not None else None,
                "method": self.method, "region_words": self.claim_words(),
                "method_words": self.search_words()}


@dataclass(frozen=True)
class RateFilter:
    """The realistic sensing's rates (flexarm_filter.h): (y_k - y_{k-1}) / dt through the
    second-order Butterworth biquad (b0, b1, b2, a1, a2) of flexarm_butter2_design."""
    b0: float
    b1: float
    b2: float
    a1: float
    a2: float

    @classmethod
    def design(cls, cutoff_hz, sample_hz):
        from ..filters import butter2_design
        return cls(*(float(c) for c in butter2_design(cutoff_hz, sample_hz)))


def rate_filter_of(sensing, sample_rate):
    """The RateFilter of a scenario's sensing, None for ideal sensing."""
    if sensing is None or sensing.model != "realistic":
        return None
    return RateFilter.design(sensing.rate_cutoff_hz, sample_rate)


def gauge_jacobian(model, theta) -> np.ndarray:
    """d rho_m / d q_e at (theta, 0) of the realistic sensing's tip (all 3 rows, or a spatial
    arm's 6 of its twist): each beam's tip values fitted to its gauges' readings (eq. 51 per
    bending plane, the twist's quadratic), then the forward kinematics from the beam tips; it
    differs from J_e where a fit misses a mode's shape."""
    import casadi as ca
    nj, ne = model.nj, model.ne
    sx = model.sx
    D = _tips_jacobian(model, theta) if not model.planar else ca.Function(
        "d", [sx.theta, sx.tips], [ca.jacobian(sx.rho_from_tips, sx.tips)])(
        theta, np.zeros(sx.tips.numel())).full()
    Jg = np.zeros((D.shape[0], ne))
    for b, gauge in enumerate(model.arm_data.gauges):
        tips_of_modes = gauge.tips_from_readings() @ np.array(gauge.curvature_from_modes)
        cols = [c - nj for c in gauge.coords]
        width = tips_of_modes.shape[0]        # 2 tip values per beam, a spatial one's 5
        Jg[:, cols] += D[:, width * b:width * (b + 1)] @ tips_of_modes
    return Jg


def _tips_jacobian(model, theta) -> np.ndarray:
    """6 x 5 NB: the twist of a spatial arm's tip transform per unit rate of each tip value at
    tips = 0, the position's rows dp/dtips and the angular ones vee(dR/dtips_j R^T)."""
    import casadi as ca
    sx = model.sx
    T = sx.rho_from_tips
    f = ca.Function("d", [sx.theta, sx.tips],
                    [T, ca.jacobian(T[:3, 3], sx.tips), ca.jacobian(ca.vec(T[:3, :3]), sx.tips)])
    T0, Dp, DR = (x.full() for x in f(theta, np.zeros(sx.tips.numel())))
    R = T0[:3, :3]
    out = np.zeros((6, Dp.shape[1]))
    out[:3] = Dp
    for j in range(Dp.shape[1]):
        W = DR[:, j].reshape(3, 3, order="F") @ R.T       # ca.vec is column-major
        out[3:, j] = (W[2, 1], W[0, 2], W[1, 0])
    return out


@dataclass
class GridPoint:
    """The sampled plant at one pose and payload, and what the controller's linearisation needs
    there; every candidate's closed loop at this point costs one eigenvalue problem."""
    theta: np.ndarray
    payload_scale: float
    Phi: np.ndarray
    Gamma: np.ndarray
    Jt: np.ndarray               # task rows of J_theta(theta0, 0)
    Je: np.ndarray               # task rows of J_e(theta0, 0)
    feedforwards: list           # (Lambda_t, G_ff, null-space inertia): per estimate the law may hold
    self_motion: int             # eigenvalue pairs of a redundant arm's self-motion
    dt: float                    # s, the sample period
    null_projector: np.ndarray = None   # N^T = I - J^T Jbar^T, the self-motion damping's (redundant)
    gravity_regressor: np.ndarray = None  # Y(theta0, 0, 0, 0) = Y_g, nj x np, with gravity
    rate_filter: RateFilter = None      # realistic sensing, None for ideal
    Jg: np.ndarray = None               # task rows of the gauge tip's d rho_m / d q_e (realistic)
    sag: np.ndarray = None              # task rows of d/dtheta F(theta, q_es(theta)) - J_t: how the
    #                                     static tip of eq. 50 (gravity) moves beyond the rigid one,
    #                                     its Jacobians taken at the sagging arm, nt x nj


def task_inertia(num, theta, rows, alpha=None):
    """Lambda_t = J^+T M_tt(alpha) J^+ of the rigid robot, J^+ the right pseudo-inverse the
    controllers use (J^-1 for a square J): the task-space inertia the feedforward of eqs. 27 and
    48 applies. In MP, rounded once: it sets the tuned gains."""
    J = matrix(num.jacobians(np.concatenate([theta, np.zeros(num.ne)]))[0][rows])
    try:
        J_plus = J.T * MP.inverse(J * J.T)
    except ZeroDivisionError:
        raise np.linalg.LinAlgError("task_inertia: the task Jacobian is singular") from None
    return to_array(J_plus.T * matrix(num.rigid_mass_matrix(theta, alpha)) * J_plus)


def _feedforward_gravity_stiffness(controller_num, plant_num, theta0, rows, alpha):
    """G_ff = d tau_ff / dq at rest: tau_ff(q) = J_theta(theta, 0)^T J_t^+T g_r(theta_t; alpha)
    (+ (I - J_t^T J_t^+T) g_r for a redundant arm) with theta_t the rigid inverse kinematics of
    the measured tip, nearest theta0."""
    nj, ne = len(theta0), plant_num.ne

    def jac(theta):
        return controller_num.jacobians(np.concatenate([theta, np.zeros(controller_num.ne)]))[0][rows]

    def tau_ff(q):
        # to rounding (tolerance 0): the central differences divide by 2 DIFFERENCE_STEP
        theta_t = rigid_pose(controller_num, plant_num.tip_pose(q), theta0, rows, tolerance=0.0,
                             iterations=IK_ITERATIONS)
        if theta_t is None:
            raise CertificateError("the rigid inverse kinematics of the measured tip does not "
                                   "converge at a pose of the grid")
        Jt = jac(theta_t)
        Jt_plus = np.linalg.pinv(Jt)
        g = controller_num.rigid_gravity(theta_t, alpha)
        # a redundant arm's feedforward applies the part of u no task force carries as it is
        return jac(q[:nj]).T @ (Jt_plus.T @ g) + (g - Jt.T @ (Jt_plus.T @ g))

    return central_difference(tau_ff, np.concatenate([theta0, np.zeros(ne)]))


def _static_sag(controller_model, theta):
    """dq_es/dtheta at theta, q_es the controller's static deflection (analysis.
    resting_deflection), ne x nj, by central differences."""
    return central_difference(lambda th: resting_deflection(controller_model, th),
                               np.asarray(theta, dtype=float))


def _rest_gravity_stiffness(controller_model, theta0, n):
    """G_ff of the fixed modes with gravity and elastic coordinates: their feedforward's gravity at
    rest is the controller's g_theta(theta, q_es(theta)) of the measured joints (FX(rest_gravity)
    of the controller library), so G_ff = its derivative in theta, zero in q_e."""
    num, nj = controller_model.numeric(), controller_model.nj

    def g_rest(th):
        return num.gravity(np.concatenate([th, resting_deflection(controller_model, th)]))[:nj]

    G = np.zeros((nj, n))
    G[:, :nj] = central_difference(g_rest, np.asarray(theta0, dtype=float))
    return G


def grid_point(controller_model, plant_model, theta, payload_scale, dt, mode, rate_filter=None) -> GridPoint:
    """The sampled plant_model at rest at theta, for a controller of controller_model in `mode`
    that measures as `rate_filter` says (None: ideal sensing)."""
    if mode == "lqg":   # about the actual equilibrium, the static deflection (lqg.py)
        from .lqg import equilibrium
        Phi, Gamma, _ = sampled_plant(plant_model, equilibrium(plant_model, theta), dt)
        return GridPoint(np.asarray(theta, dtype=float), float(payload_scale), Phi, Gamma, None, None,
                         [None], 0, dt)
    cnum, num = controller_model.numeric(), plant_model.numeric()
    n, nj, ne = plant_model.n, plant_model.nj, plant_model.ne
    rows = list(plant_model.task.rows)
    theta = np.asarray(theta, dtype=float)
    q0 = np.concatenate([theta, np.zeros(ne)])
    Phi, Gamma, _ = sampled_plant(plant_model, q0, dt)
    gravity = plant_model.spec.has_gravity
    Jt_full, Je_full = num.jacobians(q0)
    estimates = [controller_model.parameter_values]
    if mode == "adaptive":   # the paper's start (no estimate) and converged on this plant's values
        estimates = [np.zeros(len(plant_model.parameter_names)), plant_model.parameter_values]
    feedforwards = []
    sags = controller_model.spec.has_gravity and controller_model.ne > 0
    for alpha in estimates:
        if sags and mode != "adaptive":
            G = _rest_gravity_stiffness(controller_model, theta, n)
        elif gravity and np.any(alpha):
            G = _feedforward_gravity_stiffness(cnum, num, theta, rows, alpha)
        else:
            G = np.zeros((nj, n))
        Lt = null_inertia = None
        if mode == "adaptive":
            Lt = task_inertia(cnum, theta, rows, alpha)
            if nj > len(rows):   # the null-space part of u = -M_tt J^+ Lambda edot, applied as it is
                J = Jt_full[rows]
                J_plus = J.T @ np.linalg.inv(J @ J.T)
                null_inertia = (np.eye(nj) - J.T @ J_plus.T) @ cnum.rigid_mass_matrix(theta, alpha) @ J_plus
        feedforwards.append((Lt, G, null_inertia))
    null_projector = None
    if nj > len(rows):   # the controller's dynamically consistent projector, its M_tt(theta, 0)
        J = Jt_full[rows]
        Mtt = cnum.mass_matrix(np.concatenate([theta, np.zeros(controller_model.ne)]))[:nj, :nj]
        MiJt = np.linalg.solve(Mtt, J.T)
        null_projector = np.eye(nj) - J.T @ np.linalg.solve(J @ MiJt, MiJt.T)
    Jg = gauge_jacobian(controller_model, theta)[rows] if rate_filter is not None and ne else None
    zeros = np.zeros(nj)
    Yg = cnum.rigid_regressor(theta, zeros, zeros, zeros) if gravity and mode == "adaptive" else None
    sag = None
    if sags and mode != "fixed_full":   # d/dtheta F(theta, q_es(theta)) - J_t: at the sagging arm
        q_static = np.concatenate([theta, resting_deflection(controller_model, theta)])
        Jt_static, Je_static = cnum.jacobians(q_static)
        sag = Jt_static[rows] - Jt_full[rows] + Je_static[rows] @ _static_sag(controller_model, theta)
    return GridPoint(theta, float(payload_scale), Phi, Gamma,
                     Jt_full[rows], Je_full[rows], feedforwards, nj - len(rows), dt, null_projector,
                     Yg, rate_filter, Jg, sag)


def _error_map(point: GridPoint, mu) -> np.ndarray:
    """C_e with e = C_e dq: [J_t, mu J_e], the rigid end of eq. 50's blend moving with the static
    sag where gravity gives one ([J_t + (1 - mu) sag, mu J_e]); the rate error keeps [J_t, mu J_e]
    (the controller's rigid rate is J_theta(theta, 0) thetadot)."""
    Jt = point.Jt if point.sag is None else point.Jt + (1 - mu) * point.sag
    return np.hstack([Jt, mu * point.Je])


def feedback_matrix(point: GridPoint, gains: Gains, feedforward) -> np.ndarray:
    """F with dtau = -F (dq, dqd) at rest (module docstring), nj x 2n."""
    Lt, G, null_inertia = feedforward
    C_mu = np.hstack([point.Jt, gains.mu * point.Je])
    C_e = _error_map(point, gains.mu)
    if gains.mode == "adaptive":
        Kp_eff = gains.Kd @ gains.Lambda
        Kd_eff = Lt @ gains.Lambda + gains.Kd
    else:
        Kp_eff, Kd_eff = gains.Kp, gains.Kd
    F = point.Jt.T @ np.hstack([Kp_eff @ C_e, Kd_eff @ C_mu])
    if null_inertia is not None:
        F[:, G.shape[1]:] += null_inertia @ gains.Lambda @ C_mu
    F[:, :G.shape[1]] -= G
    if point.self_motion and gains.Kn.size:   # -N^T Kn N thetadot
        nj, n = point.Jt.shape[1], G.shape[1]
        F[:, n:n + nj] += null_damping(point, gains)
    return F


def null_damping(point: GridPoint, gains: Gains) -> np.ndarray:
    """N^T Kn N, the self-motion damping's gain on thetadot (tau_n = -N^T Kn N thetadot): positive
    semidefinite, as the emitted controller's."""
    P = point.null_projector
    return P @ np.diag(gains.Kn) @ P.T


def closed_loop(point: GridPoint, gains: Gains, feedforward_index=-1) -> np.ndarray:
    """Phi - Gamma F of the sampled-data loop at the grid point (ideal sensing), or the loop
    augmented with the rate filters' states (realistic sensing, filtered_loop)."""
    if gains.mode == "lqg":    # exact for that law, whatever the sensing (lqg.py)
        from .lqg import closed_loop as lqg_loop
        return lqg_loop(point.Phi, point.Gamma, gains.lqg, gains.lqg.entry_at(point.theta))
    feedforward = point.feedforwards[feedforward_index]
    if point.rate_filter is not None:
        return filtered_loop(point, gains, feedforward)
    A = point.Phi - point.Gamma @ feedback_matrix(point, gains, feedforward)
    adapted = _adapted(point, gains)
    if not adapted.size:
        return A
    # with gravity the adaptive law's estimates move at first order (eq. 49 at rest: Y = Y_g):
    # alpha' = alpha - dt Gamma Y_g^T J^+ s_mu, s_mu = Lambda e + edot, and tau gains Y_g dalpha
    # (J^T J^-T Y_g dalpha, and the null-space part of u for a redundant arm: Y_g dalpha in all)
    J = point.Jt
    J_plus = J.T @ np.linalg.inv(J @ J.T)
    C_mu = np.hstack([J, gains.mu * point.Je])
    S = np.hstack([gains.Lambda @ _error_map(point, gains.mu), C_mu])
    Yg = point.gravity_regressor[:, adapted]
    rate = point.dt * gains.Gamma[adapted][:, None] * (Yg.T @ J_plus @ S)
    return np.block([[A, point.Gamma @ Yg], [-rate, np.eye(len(adapted))]])


def _adapted(point: GridPoint, gains: Gains) -> np.ndarray:
    """Indices of the parameters whose estimates the closed loop carries as states: adapted ones,
    where gravity makes them move at first order (ideal sensing)."""
    if gains.mode != "adaptive" or point.gravity_regressor is None or not gains.Gamma.size \
            or point.rate_filter is not None:
        return np.zeros(0, dtype=int)
    return np.flatnonzero(gains.Gamma > 0)


def filtered_loop(point: GridPoint, gains: Gains, feedforward) -> np.ndarray:
    """The realistic sensing's loop: the controller sees theta (encoders, their quantisation
    dropped to first order) and the gauge tip rho_m = F_r(theta) + J_g q_e, and their rates
    through RateFilter; each of the nj + nt channels carries (previous sample, z1, z2). With
    y = C_y x, raw = (y - prev) / dt and out = b0 raw + z1 the filtered rates,
        e = J_t dtheta + mu J_g dq_e,   edot = mu out_rho + (1 - mu) J_t out_theta,
    tau = -J_t^T (K_p e + K_d edot) + G_ff dq (and the self-motion damping on out_theta), and
        x' = Phi x + Gamma tau,  prev' = y,  z1' = b1 raw - a1 out + z2,  z2' = b2 raw - a2 out."""
    Lt, G, null_inertia = feedforward
    f, dt = point.rate_filter, point.dt
    n2 = point.Phi.shape[0]
    n = n2 // 2
    nt, nj = point.Jt.shape
    Jg = point.Jg if point.Jg is not None else np.zeros((nt, n - nj))
    mu = gains.mu
    channels = nj + nt
    Cy = np.zeros((channels, n2))
    Cy[:nj, :nj] = np.eye(nj)
    Cy[nj:, :nj] = point.Jt
    Cy[nj:, nj:n] = Jg
    E = np.zeros((nt, n2))
    E[:, :nj] = point.Jt if point.sag is None else point.Jt + (1 - mu) * point.sag
    E[:, nj:n] = mu * Jg
    rate_of = np.hstack([(1 - mu) * point.Jt, mu * np.eye(nt)])     # edot = rate_of @ out
    if gains.mode == "adaptive":
        Kp_eff, Kd_eff = gains.Kd @ gains.Lambda, Lt @ gains.Lambda + gains.Kd
    else:
        Kp_eff, Kd_eff = gains.Kp, gains.Kd
    # tau = Tx x + Tout out
    Tx = -point.Jt.T @ Kp_eff @ E
    Tx[:, :G.shape[1]] += G
    Tout = -point.Jt.T @ Kd_eff @ rate_of
    if null_inertia is not None:
        Tout -= null_inertia @ gains.Lambda @ rate_of
    if point.self_motion and gains.Kn.size:
        Tout[:, :nj] -= null_damping(point, gains)
    # out = (b0/dt) Cy x - (b0/dt) prev + z1; state (x, prev, z1, z2)
    I = np.eye(channels)
    out_x, out_prev, out_z1 = f.b0 / dt * Cy, -f.b0 / dt * I, I
    raw_x, raw_prev = Cy / dt, -I / dt
    tau_x, tau_prev, tau_z1 = Tx + Tout @ out_x, Tout @ out_prev, Tout @ out_z1
    size = n2 + 3 * channels
    A = np.zeros((size, size))
    X, P, Z1, Z2 = (slice(0, n2), slice(n2, n2 + channels), slice(n2 + channels, n2 + 2 * channels),
                    slice(n2 + 2 * channels, size))
    A[X, X] = point.Phi + point.Gamma @ tau_x
    A[X, P] = point.Gamma @ tau_prev
    A[X, Z1] = point.Gamma @ tau_z1
    A[P, X] = Cy
    A[Z1, X] = f.b1 * raw_x - f.a1 * out_x
    A[Z1, P] = f.b1 * raw_prev - f.a1 * out_prev
    A[Z1, Z1] = -f.a1 * out_z1
    A[Z1, Z2] = I
    A[Z2, X] = f.b2 * raw_x - f.a2 * out_x
    A[Z2, P] = f.b2 * raw_prev - f.a2 * out_prev
    A[Z2, Z1] = -f.a2 * out_z1
    return A


def marginal_count(point: GridPoint, gains: Gains) -> int:
    """Eigenvalues at 1 that are no loop's: a redundant arm's self-motion positions (where it is
    damped: with Kn = 0 nothing is left out, and the certificate says the self-motion drifts), and
    the estimates gravity does not see (the directions of alpha in the null space of Y_g)."""
    count = point.self_motion if point.self_motion and np.any(gains.Kn) else 0
    adapted = _adapted(point, gains)
    if adapted.size:
        Yg = point.gravity_regressor[:, adapted]
        count += len(adapted) - int(np.linalg.matrix_rank(Yg, tol=1e-9 * max(np.abs(Yg).max(), 1e-300)))
    return count


def canonical_radius(rho: float) -> float:
    """rho rounded to RADIUS_DIGITS significant digits (module docstring)."""
    return float(f"{rho:.{RADIUS_DIGITS - 1}e}") if math.isfinite(rho) else rho


def spectral_radius(point: GridPoint, gains: Gains) -> float:
    """The largest |eigenvalue| over the estimates the law may hold, the marginal ones of
    marginal_count left out, rounded canonically (canonical_radius)."""
    worst = 0.0
    marginal = marginal_count(point, gains)
    for k in range(len(point.feedforwards)):
        eig = np.linalg.eigvals(closed_loop(point, gains, k))
        if marginal:
            order = np.argsort(np.abs(eig - 1.0))
            at_one = int(np.sum(np.abs(eig - 1.0) < MARGINAL))
            eig = eig[order[min(at_one, marginal):]]
        worst = max(worst, float(np.abs(eig).max()))
    return canonical_radius(worst)


class Linearisation:
    """grid_point of the controller `model` in `mode` at any pose and payload scale, on the plant
    of that scale (plants.PayloadFamily), each point built once and shared by every candidate
    gain a synthesis or a search tries."""

    def __init__(self, spec, model, sample_rate, mode, sensing=None):
        self.spec, self.model, self.mode = spec, model, mode
        self.sample_rate = float(sample_rate)
        self.rate_filter = rate_filter_of(sensing, self.sample_rate)
        self._family = None
        self._points = {}

    def plant(self, scale):
        """The plant at payload `scale` (the model itself at 1)."""
        from .plants import PayloadFamily
        if scale == 1.0:
            return self.model
        if self._family is None:
            self._family = PayloadFamily(self.spec, self.model)
        return self._family.at(scale)

    def point(self, theta, scale) -> GridPoint:
        theta = np.asarray(theta, dtype=float)
        key = (theta.tobytes(), float(scale))
        if key not in self._points:
            self._points[key] = grid_point(self.model, self.plant(float(scale)), theta, scale,
                                           1.0 / self.sample_rate, self.mode, self.rate_filter)
        return self._points[key]


class Grid:
    """A table of points (poses x payload scales) and points added beyond it (add): what a
    synthesis screens its candidates on before it searches the chosen one's worst case."""

    def __init__(self, spec, model, sample_rate, poses, payload_scales, mode, sensing=None,
                 linearisation=None):
        self.linearisation = linearisation or Linearisation(spec, model, sample_rate, mode, sensing)
        self.sample_rate = self.linearisation.sample_rate
        self.poses = [np.asarray(p, dtype=float) for p in poses]
        self.payload_scales = [float(s) for s in payload_scales]
        if not self.poses:
            raise CertificateError("no pose of the motion's workspace is regular (every one is a "
                                   "kinematic singularity of the task)")
        self.points = [[self.linearisation.point(theta, s) for s in self.payload_scales]
                       for theta in self.poses]
        self.plants = [self.linearisation.plant(s) for s in self.payload_scales]
        self.extra = []           # GridPoints beyond the table

    def add(self, theta, payload_scale):
        """Screen every later candidate at this point too (a search's worst)."""
        self.extra.append(self.linearisation.point(theta, payload_scale))

    def certify(self, gains: Gains, stop_above=None) -> Certificate | None:
        """The certificate of `gains` on the table and the added points; None as soon as one
        radius exceeds stop_above (a search that only wants candidates better than one it has)."""
        radii = []
        point = self.points[0][0]
        undamped = bool(point.self_motion and not np.any(gains.Kn))
        for row in self.points:
            radii.append([])
            for p in row:
                rho = spectral_radius(p, gains)
                if stop_above is not None and rho > stop_above:
                    return None
                radii[-1].append(rho)
        beyond = None
        for p in self.extra:
            rho = spectral_radius(p, gains)
            if stop_above is not None and rho > stop_above:
                return None
            if beyond is None or rho > beyond[2]:
                beyond = (list(map(float, p.theta)), p.payload_scale, rho)
        return Certificate(radii, [list(map(float, p)) for p in self.poses], list(self.payload_scales),
                           self.sample_rate, marginal_count(point, gains), undamped, beyond)


def limits(model, mode, sensing=None) -> list:
    """What the certificate of this arm, mode and sensing leaves out, in words (module docstring)."""
    out = []
    realistic = sensing is not None and sensing.model == "realistic"
    if mode == "lqg":
        out.append("each pose is certified with the schedule entry the controller uses there; the "
                   "switch between entries during a motion is not in it")
    if model.spec.has_gravity and model.ne and mode != "lqg":
        out.append("it linearises about the undeflected rest: under gravity the beams' static sag "
                   "is the rest of the plant, not its linearisation point (the controllers' "
                   "static tip and rest gravity are in it, to first order)")
    if realistic:
        out.append("the encoders' quantisation and the gauges' noise are not linear and not in it")
        if mode == "adaptive" and model.spec.has_gravity:
            out.append("with realistic sensing the adaptive estimates' first-order motion under "
                       "gravity is not in it")
    return out


def certify(spec, model, gains: Gains, sample_rate, poses, payload_scales, sensing=None) -> Certificate:
    """The certificate of `gains` on `spec` at every pose and payload scale."""
    return Grid(spec, model, sample_rate, poses, payload_scales, gains.mode, sensing).certify(gains)
