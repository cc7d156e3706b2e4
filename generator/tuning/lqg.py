"""Elastic-state feedback (MODE_LQG): the design of its gain schedule from the arm's own sampled
model, and its closed loop for the certificate.

At each entry of the schedule (joint angles theta_k along the motion's path) the arm is
linearised about its actual equilibrium there, q0 = (theta_k, q_es(theta_k)) with q_es the static
deflection under gravity (zero without):
    M dqdd + D dqd + (K + dg/dq) dq = B dtau,      x = (q, qd),
and sampled exactly with a zero-order hold at the controller's rate: x' = Phi x + Gamma u.
* LQR (discrete, scipy.linalg.solve_discrete_are): cost sum x^T Q x + u^T R u with
      x^T Q x = w^2 (C_tip dq)^T Lambda_t (C_tip dq) + JOINT_WEIGHT w^2 dtheta^T M_tt dtheta
                + e dq_e^T K_ee dq_e + dqd^T M dqd (its elastic block times e),
      R = r (m / w^2) I,
  C_tip = [J_theta, J_e] the real tip's task rows and Lambda_t = (J M_tt^-1 J^T)^-1 the task-space
  inertia at the entry; w the `bandwidth` (rad/s): the tip's deviation weighed as a spring of that
  frequency on the task-space inertia (a hundredth of it on the joints themselves, which holds a
  redundant arm's self-motion); e the `elastic_weight`: the elastic strain and kinetic energy
  against the rest; r the `effort`, m the mean joint inertia (so R carries the units of Q over a
  torque squared and r is a pure number). Every term is an energy: the design is invariant to
  the units and scale of the arm.
* Kalman (steady state, the current estimator): under ideal sensing the whole state
  (theta, q_e, thetadot, q_edot) is measured without noise, and the filter's gain is L = I (the
  estimate is the measurement: full-state feedback); under realistic sensing the positions (theta, q_e) only (the encoders and the gauges' modal
  reconstruction: the filtered rates lag, and the filter makes its own), noise the encoders'
  quantisation (step^2 / 12) and the gauges' curvature noise through the modal fit, and L's
  columns of the rates are zero; process noise a torque disturbance of
  DISTURBANCE_ANGLE x m w^2 on every joint (the torque that would move the rigid arm by that
  angle at the bandwidth). L = P C^T (C P C^T + R_y)^-1 with P the a-priori covariance.
A step (runtime_c/flexarm_control.c, FX(lqg_step)) corrects dx = dx_pred + L (x_m - x_d - dx_pred)
with x_m the measured (theta, q_e, thetadot, q_edot),
applies tau = tau_ff - K dx and predicts dx_pred' = (Phi - Gamma K) dx, with the entry nearest the
desired joints. Its closed loop at rest at a pose and payload (closed_loop) is exact for that law:
the plant's Phi_p, Gamma_p and the entry's K, L, A = Phi - Gamma K, on the state (x, dx_pred):
    x'  = Phi_p x - Gamma_p K (L x + (I - L) dx_pred)
    dx' = A (L x + (I - L) dx_pred).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_discrete_are

from ..emit.api import LQG_ENTRIES
from ..errors import FlexarmError
from ..model.analysis import resting_deflection, sampled_plant

DISTURBANCE_ANGLE = 1e-3     # rad: the Kalman filter's process noise (module docstring)
MEASUREMENT_FLOOR = 1e-7     # rad (or modal coordinate): a floor under the sensors' own noise
JOINT_WEIGHT = 0.01          # the joints' own deviation, against the tip's: holds a redundant arm's
#                              self-motion and leaves the tip the thing the feedback controls


class LqgError(FlexarmError):
    """An LQG design that cannot be made (in words)."""


@dataclass(frozen=True)
class LqgWeights:
    bandwidth: float = 5.0       # rad/s
    elastic_weight: float = 1.0
    effort: float = 1.0
    entries: int = 1

    def as_dict(self) -> dict:
        return {"bandwidth": float(self.bandwidth), "elastic_weight": float(self.elastic_weight),
                "effort": float(self.effort), "entries": int(self.entries)}


@dataclass
class LqgDesign:
    """The gain schedule: per entry its joint angles, K (nj x 2n), L (2n x n), A = Phi - Gamma K."""
    weights: LqgWeights
    sample_rate: float
    poses: np.ndarray            # entries x nj
    K: np.ndarray                # entries x nj x 2n
    L: np.ndarray                # entries x 2n x 2n
    A: np.ndarray                # entries x 2n x 2n

    def entry_at(self, theta) -> int:
        """The entry the controller uses at desired joints theta: the nearest (the first of ties)."""
        d = np.sum((self.poses - np.asarray(theta, dtype=float)) ** 2, axis=1)
        return int(np.argmin(d))

    def params(self) -> dict:
        """The control_params fields, flat and row-major, padded to LQG_ENTRIES entries."""
        entries = len(self.poses)

        def padded(a):
            flat = np.zeros(LQG_ENTRIES * a[0].size)
            flat[:a.size] = np.ravel(a)
            return flat
        return {"lqg_entries": entries, "lqg_theta": padded(self.poses), "lqg_K": padded(self.K),
                "lqg_L": padded(self.L), "lqg_A": padded(self.A)}


def equilibrium(model, theta) -> np.ndarray:
    """q0 = (theta, q_es(theta)): the arm at rest at theta, deflected by its weight."""
    theta = np.asarray(theta, dtype=float)
    return np.concatenate([theta, resting_deflection(model, theta)])


def _measurement(model, sensing):
    """(C, R_y): what the filter reads of x and its noise (module docstring); None for ideal
    sensing, whose filter is the state itself."""
    n, nj = model.n, model.nj
    if sensing is None or sensing.model != "realistic":
        return None
    R = np.eye(n) * MEASUREMENT_FLOOR ** 2
    step = 2 * np.pi / sensing.encoder_counts
    R[:nj, :nj] += np.eye(nj) * step ** 2 / 12
    sigma = sensing.curvature_noise
    for beam in model.arm_data.gauges:
        F = np.array(beam.modes_from_curvature)
        P = F @ np.array(beam.curvature_from_modes)
        if not np.allclose(P, np.eye(len(P)), atol=1e-9):
            raise LqgError(f"the gauges of beam {beam.name!r} do not determine its modes "
                           f"({F.shape[1]} readings for {len(P)} modes): MODE_LQG reads q_e from "
                           "them; give the beam fewer modes, or use ideal sensing")
        at = np.asarray(beam.coords)
        R[np.ix_(at, at)] += sigma ** 2 * F @ F.T
    return np.eye(n, 2 * n), R


def _entry(model, theta, dt, weights, measurement):
    n, nj = model.n, model.nj
    q0 = equilibrium(model, theta)
    Phi, Gamma, M = sampled_plant(model, q0, dt)
    w, e, r = weights.bandwidth, weights.elastic_weight, weights.effort
    m = float(np.trace(M[:nj, :nj])) / nj
    Jt, Je = model.numeric().jacobians(q0)
    rows = list(model.task.rows)
    C_tip = np.hstack([Jt[rows], Je[rows]])            # the real tip's deviation, task rows
    Mtt = M[:nj, :nj]
    Lambda = np.linalg.inv(Jt[rows] @ np.linalg.solve(Mtt, Jt[rows].T))   # task-space inertia
    Q = np.zeros((2 * n, 2 * n))
    Q[:n, :n] = w ** 2 * C_tip.T @ Lambda @ C_tip
    Q[:nj, :nj] += JOINT_WEIGHT * w ** 2 * Mtt
    Q[nj:n, nj:n] += e * model.K[nj:, nj:]
    Q[n:, n:] = M
    Q[n + nj:, n + nj:] *= e
    R = r * m / w ** 2 * np.eye(nj)
    try:
        P = solve_discrete_are(Phi, Gamma, Q, R)
        K = np.linalg.solve(R + Gamma.T @ P @ Gamma, Gamma.T @ P @ Phi)
        if measurement is None:   # the whole state measured without noise: the gain is I
            L = np.eye(2 * n)
        else:
            C, R_y = measurement
            sigma = DISTURBANCE_ANGLE * m * w ** 2
            W = sigma ** 2 * Gamma @ Gamma.T + 1e-12 * sigma ** 2 * np.eye(2 * n)
            S = solve_discrete_are(Phi.T, C.T, W, R_y)
            L = np.zeros((2 * n, 2 * n))    # the columns of the rates zero: they are not read
            L[:, :len(C)] = S @ C.T @ np.linalg.inv(C @ S @ C.T + R_y)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise LqgError(f"the Riccati equations have no stabilising solution at joints "
                       f"{np.round(theta, 4).tolist()}: {exc}") from None
    return K, L, Phi - Gamma @ K


def schedule_poses(path, entries) -> np.ndarray:
    """`entries` poses spread evenly along the motion's joint path (its middle for one)."""
    path = np.asarray(path, dtype=float)
    if entries == 1:
        return path[[len(path) // 2]]
    at = np.round(np.linspace(0, len(path) - 1, entries)).astype(int)
    return path[at]


def design(model, path, sample_rate, sensing, weights: LqgWeights) -> LqgDesign:
    """The schedule of `weights.entries` entries along `path` (joint poses of the motion)."""
    if not 1 <= weights.entries <= LQG_ENTRIES:
        raise LqgError(f"an LQG schedule has 1 to {LQG_ENTRIES} entries, not {weights.entries}")
    if not (weights.bandwidth > 0 and weights.elastic_weight > 0 and weights.effort > 0):
        raise LqgError("the LQG weights (bandwidth, elastic_weight, effort) must be > 0")
    dt = 1.0 / float(sample_rate)
    measurement = _measurement(model, sensing)
    poses = schedule_poses(path, weights.entries)
    Ks, Ls, As = zip(*(_entry(model, theta, dt, weights, measurement) for theta in poses))
    return LqgDesign(weights, float(sample_rate), poses, np.array(Ks), np.array(Ls), np.array(As))


def closed_loop(Phi_p, Gamma_p, design: LqgDesign, entry: int) -> np.ndarray:
    """The sampled closed loop on (x, dx_pred) of the plant (Phi_p, Gamma_p) under `entry` of
    the schedule (module docstring). The plant may have the controller's coordinates only."""
    n2 = Phi_p.shape[0]
    assert design.K.shape[2] == n2, "the plant has the controller's coordinates"
    K, L, A = design.K[entry], design.L[entry], design.A[entry]
    LC = L    # the filter reads the whole state; the columns it ignores are zero
    I_LC = np.eye(n2) - LC
    return np.block([[Phi_p - Gamma_p @ K @ LC, -Gamma_p @ K @ I_LC],
                     [A @ LC, A @ I_LC]])
