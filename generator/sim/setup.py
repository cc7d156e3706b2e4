"""A scenario turned into numbers both backends use: gains as task-space matrices, the adapted
parameters as flags and gains, the trajectory's end points, the sensing configuration."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.arm_data import GAUGES_PER_BEAM

MODES = {"fixed": 0, "fixed_full": 1, "adaptive": 2}
TRAJECTORIES = {"task_quintic": 0, "joint_quintic": 1}


@dataclass
class Setup:
    mode: int
    Kp: np.ndarray
    Kd: np.ndarray
    Lambda: np.ndarray
    mu: float
    Gamma: np.ndarray
    adapt: np.ndarray
    alpha0: np.ndarray
    dt: float
    n_steps: int
    substeps: int
    trajectory_kind: int
    trajectory_start: np.ndarray   # NJ3 values (rho for a task quintic, theta for a joint one)
    trajectory_end: np.ndarray
    move_time: float
    rest_time: float
    moves: int
    theta0: np.ndarray
    realistic: bool
    encoder_step: float
    cutoff_hz: float
    noise: np.ndarray              # n_steps x (NB * gauges) curvature noise, zeros when ideal


def _matrix(value, n, default_identity):
    if not value:
        return np.eye(n) if default_identity else np.zeros((n, n))
    value = np.array(value, dtype=float)
    return np.diag(value) if value.ndim == 1 else value


def make_setup(scenario, model, mu=None, duration=None) -> Setup:
    nt = len(model.task.rows)
    ctl, tr, sensing = scenario.controller, scenario.trajectory, scenario.sensing
    adapt = np.array([1 if n in ctl.adapt else 0 for n in model.parameter_names], dtype=int)
    gamma = np.zeros(len(model.parameter_names))
    for name, g in zip(ctl.adapt, ctl.Gamma):
        gamma[model.parameter_names.index(name)] = g
    alpha0 = model.parameter_values.copy()
    if ctl.mode == "adaptive" and ctl.initial == "zero":
        alpha0[adapt == 1] = 0.0
    start, end = np.array(tr.start), np.array(tr.end)
    nj3 = max(model.nj, 3)
    if tr.kind == "task_quintic":
        num = model.numeric()
        start = num.tip_pose(np.concatenate([start, np.zeros(model.ne)]))
        end = num.tip_pose(np.concatenate([end, np.zeros(model.ne)]))
    dt = 1.0 / scenario.sample_rate
    n_steps = int(round((scenario.duration if duration is None else duration) / dt))
    nb = len(model.beam_names)
    rng = np.random.default_rng(sensing.seed)
    realistic = sensing.model == "realistic"
    noise = (rng.normal(0.0, sensing.curvature_noise, (n_steps, nb * GAUGES_PER_BEAM))
             if realistic and sensing.curvature_noise > 0 else np.zeros((n_steps, nb * GAUGES_PER_BEAM)))
    return Setup(
        mode=MODES[ctl.mode], Kp=_matrix(ctl.Kp, nt, False), Kd=_matrix(ctl.Kd, nt, False),
        Lambda=_matrix(ctl.Lambda, nt, True), mu=ctl.mu if mu is None else mu, Gamma=gamma,
        adapt=adapt, alpha0=alpha0, dt=dt, n_steps=n_steps, substeps=scenario.substeps,
        trajectory_kind=TRAJECTORIES[tr.kind], trajectory_start=np.pad(start, (0, nj3 - len(start))),
        trajectory_end=np.pad(end, (0, nj3 - len(end))),
        move_time=tr.move_time, rest_time=tr.rest_time, moves=tr.moves,
        theta0=np.array(tr.start), realistic=realistic,
        encoder_step=2 * np.pi / sensing.encoder_counts, cutoff_hz=sensing.rate_cutoff_hz,
        noise=noise)


def last_move_end(setup: Setup) -> float:
    return (setup.moves - 1) * (setup.move_time + setup.rest_time) + setup.move_time
