"""Gain synthesis for an arm, as a control engineer does it from the model:

1. Shape: the task-space PD acts through the rigid robot's task-space inertia Lambda_t at the
   nominal pose (the payload-dominated inertia the feedforward of eq. 27 already carries):
   K_p = w^2 Lambda_t, K_d = 2 zeta w Lambda_t, so every task direction gets the bandwidth w and
   the damping zeta whatever its inertia (the payload's included).
2. Place: w at most the first elastic mode of the joints-free arm over the payload range divided
   by PLACEMENT ("well below" it), w dt at most NYQUIST_FRACTION, and, where the spec gives
   `torque_limit`s, small enough that a task error of ERROR_FOR_LIMIT asks no joint for more
   than its limit. Candidates span BANDWIDTH_FRACTIONS of that bound.
3. Decay: every candidate (w, zeta, mu in [0, 1)) is screened on a table of poses of the
   region (search.screening_poses) x payloads over the range (certificate.Grid); its worst decay
   rate there is -ln(max spectral radius) x the sample rate. The worst-case decay is flat in mu near its
   best, while the tip's tracking error is not (the mu-tip output leaves (1 - mu) of the
   deflection uncontrolled): among the candidates within DECAY_SLACK of the fastest worst-case
   decay the most tip-like one (largest mu) is taken, the fastest of those. mu >= 1 is not
   passive even when the payload dominates, mu = 0 leaves the modes undamped by the feedback: the
   grid spans [0, 1).
4. Round: gains to GAIN_DIGITS significant digits (what a user reads and types); the chosen
   rounded gains are certified by the worst-case search over the whole region (search.py). Where
   the search finds them unstable, its worst point joins the table and the choice is made again
   (SEARCH_ROUNDS at most): the certificate reported is always the search's, never the table's.
Reproducible on every machine (docs/commands/generate.md): the gains are the rounded products of the
bandwidth bound and the task-space inertia, both computed in MP (flexarm.reproducible); the
choice among candidates compares spectral radii rounded canonically (certificate.py), the
first in the search's order winning a tie.
A redundant arm's self-motion, which no task error sees, gets a joint damping c w_max M_tt,ii in
the task's dynamically consistent null space, c searched over NULL_DAMPINGS with the rest (with
none it drifts, and the certificate, which leaves its marginal modes out, would not see it).
The adaptive law gets the same shape: Lambda = lam I and K_d = (2 zeta w - lam) Lambda_t, whose
linearisation at rest with converged estimates is the PD of w and zeta (lam^2 - 2 zeta w lam + w^2
= 0, zeta >= 1), and Gamma from the regressor's energy (every estimate moves at a rate of its own
size).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..reproducible import MP, matmul, mpf, to_float
from . import motion, search, shaping
from .search import payload_scales
from .certificate import Certificate, CertificateError, Gains, Grid, Linearisation, task_inertia

MUS = (0.0, 0.3, 0.5, 0.7, 0.8, 0.85, 0.9, 0.92, 0.95, 0.97, 0.98)
ZETAS = (0.3, 0.5, 0.7, 1.0)
ADAPTIVE_ZETAS = (1.0, 1.25, 1.5, 2.0)
BANDWIDTH_FRACTIONS = (1.0, 0.8, 0.63, 0.5, 0.4, 0.3, 0.2, 0.1, 0.05)
PLACEMENT = 5.0            # w at most the first elastic mode / 5: "well below" it
NYQUIST_FRACTION = 0.1     # w dt at most 0.1: 63 samples per closed-loop period at least
ERROR_FOR_LIMIT = 0.01     # m (or rad) of task error that may ask a joint's torque limit
GAIN_DIGITS = 4
DEFAULT_PAYLOAD_RANGE = (0.5, 2.0)
NULL_DAMPINGS = (0.05, 0.1, 0.2, 0.5)   # x w_max M_tt,ii, a redundant arm's (0 would let it drift)
DECAY_SLACK = 0.5          # candidates whose worst decay is at least half the fastest one
ADAPTATION_SPEED = 1.0     # 1/s: an estimate's rate of change, relative to its own size
SEARCH_ROUNDS = 5          # choose, search the chosen gains' worst case, screen there too: at most


class NoCertifiedGains(Exception):
    """No candidate of the search certifies (message in words)."""


@dataclass
class Tuned:
    gains: Gains
    omega: float               # rad/s, the task bandwidth
    zeta: float
    bandwidth_bound: float     # rad/s, what the placement rules allowed
    bound_reason: str
    certificate: Certificate
    sample_rate: float
    payload_range: tuple
    trajectory: object         # the TrajectorySpec whose workspace was certified
    Gamma: np.ndarray = None   # adaptive only, per parameter (parameter_names order)
    candidates: int = 0        # candidates tried
    fastest_decay: float = 0.0  # 1/s, the fastest worst-case decay of any candidate
    shaper: object = None      # shaping.ShaperDesign where one was asked for

    def as_dict(self, parameter_names=()) -> dict:
        out = self.gains.as_dict()
        out.update({"bandwidth_rad_s": self.omega, "damping_ratio": self.zeta,
                    "bandwidth_bound_rad_s": self.bandwidth_bound, "bandwidth_bound_reason": self.bound_reason,
                    "sample_rate_hz": self.sample_rate, "payload_range": list(self.payload_range),
                    "candidates": self.candidates, "fastest_decay_rate_per_s": self.fastest_decay,
                    "certificate": self.certificate.as_dict(),
                    "shaper": self.shaper.as_dict() if self.shaper is not None else None})
        if self.Gamma is not None:   # the parameters the regressor sees, as the scenario adapts them
            adapted = [(n, float(g)) for n, g in zip(parameter_names, self.Gamma) if g > 0]
            out["adapt"] = [n for n, _ in adapted]
            out["Gamma"] = [g for _, g in adapted]
        return out


def bandwidth_bound(spec, grid: Grid, model, theta, sample_rate):
    """(w_max in rad/s, why): the placement rules of the module docstring."""
    from ..model.analysis import arm_frequencies
    bound = NYQUIST_FRACTION * sample_rate
    reason = f"w dt <= {NYQUIST_FRACTION:g} at {sample_rate:g} Hz"
    if model.ne:
        lowest = min(min(arm_frequencies(plant, theta)["joints_free"]) for plant in grid.plants)
        w = 2 * math.pi * lowest / PLACEMENT
        if w < bound:
            bound, reason = w, f"the first elastic mode ({lowest:.3g} Hz, joints free) / {PLACEMENT:g}"
    limits = [j.torque_limit for j in spec.joints]
    if any(limits):
        num = model.numeric()
        rows = list(model.task.rows)
        L = task_inertia(num, theta, rows, model.parameter_values)
        J = num.jacobians(np.concatenate([theta, np.zeros(model.ne)]))[0][rows]
        # |tau_i| / w^2 for |e| = ERROR_FOR_LIMIT
        per_w2 = np.abs(matmul(J.T, L)).max(axis=1) * ERROR_FOR_LIMIT
        for joint, limit, k in zip(spec.joints, limits, per_w2):
            if limit and k > 0 and math.sqrt(limit / k) < bound:
                bound = math.sqrt(limit / k)
                reason = (f"{joint.name}'s torque limit ({limit:g} N m) at a task error of "
                          f"{ERROR_FOR_LIMIT * 1e3:g} mm")
    return bound, reason


def _round(x):
    return float(f"{x:.{GAIN_DIGITS}g}")


def rounded(g: Gains) -> Gains:
    r = np.vectorize(_round, otypes=[float])
    return Gains(g.mode, g.mu, r(g.Kp), r(g.Kd), r(g.Lambda) if g.Lambda.size else g.Lambda,
                 r(g.Kn) if g.Kn.size else g.Kn)


def shaped_gains(mode, mu, omega, zeta, L, Kn=None) -> Gains:
    """Step 1 of the module docstring (and its adaptive form); Kn: a redundant arm's self-motion
    damping (None when not redundant)."""
    Kn = np.zeros(0) if Kn is None else Kn
    if mode == "adaptive":
        lam = omega * (zeta - math.sqrt(max(zeta * zeta - 1.0, 0.0)))
        return Gains(mode, mu, np.zeros_like(L), (2 * zeta * omega - lam) * L, lam * np.eye(len(L)), Kn)
    return Gains(mode, mu, omega * omega * L, 2 * zeta * omega * L, Kn=Kn)


def tune(spec, model, sample_rate, mode="fixed", payload_range=DEFAULT_PAYLOAD_RANGE,
         trajectory=None, progress=None, sensing=None, region="box",
         margin=motion.WORKSPACE_MARGIN, shaper="none") -> Tuned:
    """The gains of the module docstring for `spec` (derived as `model`) at `sample_rate` Hz,
    certified over the `region` ("box" or "path", search.Region) of `trajectory` (default:
    motion.default_trajectory) with the scenario's `sensing` (None: ideal); `shaper`: the kind of
    input shaper to design for the certified loop's ringing modes (shaping.design_for_loop)."""
    rows = model.task.rows
    if len(rows) > model.nj:
        names = ", ".join(model.task.names)
        raise CertificateError(
            f"{model.name} has {model.nj} joint(s) and its task {len(rows)} rows ({names}): a "
            "task-space controller moves at most one task row per joint, so no gains can hold it; "
            f"give the spec a `task:` of at most {model.nj} of the rows its joints move")
    trajectory = trajectory or motion.default_trajectory(model)
    theta0 = np.array(trajectory.start, dtype=float)
    lin = Linearisation(spec, model, sample_rate, mode, sensing)
    claimed = search.region_of(model, trajectory, payload_range, region, margin)
    grid = Grid(spec, model, sample_rate, search.screening_poses(model, claimed),
                payload_scales(payload_range), mode, linearisation=lin)
    if progress:
        progress(f"linearised the sampled plant at {len(grid.poses)} poses x "
                 f"{len(grid.payload_scales)} payloads")
    top, reason = bandwidth_bound(spec, grid, model, theta0, sample_rate)
    L = task_inertia(model.numeric(), theta0, list(model.task.rows), model.parameter_values)
    redundant = len(model.task.rows) < model.nj
    inertia = np.diag(model.numeric().rigid_mass_matrix(theta0))
    dampings = [c * top * inertia for c in NULL_DAMPINGS] if redundant else [None]
    Gamma = adaptation_gains(model, theta0) if mode == "adaptive" else None
    tried, chosen = 0, []
    for _ in range(SEARCH_ROUNDS):
        certified, count = _screen(grid, mode, model, top, L, dampings, Gamma)
        tried += count
        if not certified:
            break
        fastest = max(c[0].decay_rate for c in certified)
        near = [c for c in certified if c[0].decay_rate >= DECAY_SLACK * fastest]
        screened, g, omega, zeta = max(near, key=lambda c: (c[1].mu, c[0].decay_rate))
        if any(_same(g, other) for other in chosen):    # the table already holds where it fails
            break
        chosen.append(g)
        cert = search.worst_case(lin, g, claimed)
        if progress:
            progress(f"searched the worst case of the chosen gains: {cert.method['evaluations']} "
                     f"evaluations, largest spectral radius {cert.max_spectral_radius:.6f}")
        if cert.certified:
            design = shaping.design_for_loop(lin, g, cert, shaper) if shaper != "none" else None
            return Tuned(g, omega, zeta, top, reason, cert, float(sample_rate), tuple(payload_range),
                         trajectory, Gamma, tried, fastest, design)
        # the screening table missed where the chosen gains fail: screen every candidate there too
        pose, scale = cert.worst
        grid.add(pose, scale)
    if chosen:
        raise NoCertifiedGains(
            f"on {model.name} at {sample_rate:g} Hz the search found each of {len(chosen)} chosen "
            f"gains unstable somewhere in {claimed.words()} (the last at theta = "
            f"({', '.join(f'{v:.3g}' for v in pose)}) rad, payload x{scale:g}, spectral radius "
            f"{cert.max_spectral_radius:.6f}): try a higher --sample-rate, a narrower "
            "--payload-range or --region path")
    raise NoCertifiedGains(
        f"no gains of the search certify on {model.name} at {sample_rate:g} Hz over payloads "
        f"x{payload_range[0]:g} to x{payload_range[1]:g}: try a higher --sample-rate or a "
        "narrower --payload-range")


def _same(a: Gains, b: Gains) -> bool:
    return a.mode == b.mode and a.mu == b.mu and all(
        np.array_equal(getattr(a, k), getattr(b, k)) for k in ("Kp", "Kd", "Lambda", "Kn", "Gamma"))


def _screen(grid, mode, model, top, L, dampings, Gamma=None):
    """(certified candidates as (certificate, gains, w, zeta), candidates tried) on the screening
    table, with the adaptation gains Gamma where given (their estimates are loop states under
    gravity): a candidate slower than DECAY_SLACK x the fastest so far is dropped at once."""
    certified, tried, bar = [], 0, 1.0
    for fraction in BANDWIDTH_FRACTIONS:
        for zeta in (ADAPTIVE_ZETAS if mode == "adaptive" else ZETAS):
            for mu in (MUS if model.ne else (0.0,)):   # mu scales elastic coordinates only
                for Kn in dampings:
                    tried += 1
                    g = rounded(shaped_gains(mode, mu, fraction * top, zeta, L, Kn))
                    if Gamma is not None:
                        g = dataclasses.replace(g, Gamma=Gamma)
                    cert = grid.certify(g, stop_above=bar)
                    if cert is not None and cert.certified:
                        certified.append((cert, g, fraction * top, zeta))
                        slack = MP.power(mpf(cert.max_spectral_radius), mpf(DECAY_SLACK))
                        bar = min(bar, to_float(slack))
    return certified, tried


def adaptation_gains(model, theta, speed=ADAPTATION_SPEED):
    """Gamma_i = speed * alpha_i^2 / E_i with E_i the mean square of the regressor's column i
    over random unit-scale motions at theta: each estimate then moves at about `speed` times its
    own size per second; parameters the regressor cannot see get 0."""
    num = model.numeric()
    rng = np.random.default_rng(3)
    Y = np.vstack([num.rigid_regressor(theta, rng.standard_normal(model.nj), rng.standard_normal(model.nj),
                                       rng.standard_normal(model.nj)) for _ in range(20)])
    # the mean square by math.fsum, not numpy's reduction
    energy = np.array([math.fsum((c * c).tolist()) / Y.shape[0] for c in Y.T])
    alpha = np.abs(model.parameter_values)
    typical = np.median(alpha[alpha > 0]) if np.any(alpha > 0) else 1.0
    size = np.where(alpha > 0, alpha, typical)
    seen = energy > 1e-12 * energy.max()
    return np.array([_round(speed * s * s / e) if ok else 0.0 for s, e, ok in zip(size, energy, seen)])
