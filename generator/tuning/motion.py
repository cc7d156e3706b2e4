"""The motion a controller is tuned and certified for: the default motion of an arm (the paper's
on its own arm, generalised to any number of joints), the joint path a trajectory sweeps, and the
certificate's poses over that workspace."""
from __future__ import annotations

import math

import numpy as np

from ..model.analysis import rigid_pose, task_segment
from ..model.arm_data import spatial_start
from ..spec.scenario import TrajectorySpec

MOVE_TIME = 3.0            # s, the paper's
SETTLE_TIME = 3.0          # s after the move, the paper's (6 s in all)
WORKSPACE_MARGIN = 0.2     # rad beyond the motion's joint range on every side
PATH_SAMPLES = 9


def default_start(nj: int) -> np.ndarray:
    """The paper's start (-pi/8, pi/4, 0) on three joints, generalised: -pi/8 at the base, pi/4
    at the middle joints, 0 at the last one (of three or more)."""
    if nj == 1:
        return np.array([-math.pi / 8])
    if nj == 2:
        return np.array([-math.pi / 8, math.pi / 4])
    return np.array([-math.pi / 8] + [math.pi / 4] * (nj - 2) + [0.0])


def default_move(nj: int) -> np.ndarray:
    """The paper's joint displacement (pi/4, 3 pi/16, pi/3), generalised the same way."""
    if nj == 1:
        return np.array([math.pi / 4])
    if nj == 2:
        return np.array([math.pi / 4, 3 * math.pi / 16])
    return np.array([math.pi / 4] + [3 * math.pi / 16] * (nj - 2) + [math.pi / 3])


def spatial_move(nj: int) -> np.ndarray:
    """pi/4 at the base, -pi/8 at every other joint: the base turns, the shoulder lifts and the
    joints beyond open a little."""
    return np.array([math.pi / 4] + [-math.pi / 8] * (nj - 1))


def default_trajectory(model) -> TrajectorySpec:
    """The paper's fixed-gain motion (a task quintic from F_r(-pi/8, pi/4, 0) to
    F_r(pi/8, 7 pi/16, pi/3) in 3 s) on three joints; on other arms the same displacement pattern,
    a task quintic where the task is square and a joint quintic where the arm is redundant. A
    spatial arm moves from spatial_start by spatial_move, away from its straight-elbow
    singularities."""
    if model.planar:
        start = default_start(model.nj)
        end = start + default_move(model.nj)
    else:
        start = spatial_start(model.nj)
        end = start + spatial_move(model.nj)
    kind = "task_quintic" if len(model.task.rows) == model.nj else "joint_quintic"
    return TrajectorySpec(kind=kind, start=tuple(float(v) for v in start),
                          end=tuple(float(v) for v in end), move_time=MOVE_TIME)


def joint_path(model, trajectory: TrajectorySpec, samples=PATH_SAMPLES) -> list:
    """Joint angles along the motion: the joint segment of a joint quintic; for a task quintic
    the rigid inverse kinematics of the straight task segment, continued from the start (its
    quintic timing only moves along that segment)."""
    start, end = np.array(trajectory.start, float), np.array(trajectory.end, float)
    s_values = np.linspace(0.0, 1.0, samples)
    if trajectory.kind == "joint_quintic":
        return [start + s * (end - start) for s in s_values]
    num = model.numeric()
    rows = list(model.task.rows)
    zeros = np.zeros(model.ne)
    point, _ = task_segment(num.tip_pose(np.concatenate([start, zeros])),
                            num.tip_pose(np.concatenate([end, zeros])))
    path, theta = [], start.copy()
    for s in s_values:
        solved = rigid_pose(num, point(s), theta, rows)
        theta = solved if solved is not None else theta   # out of reach: the last pose that was not
        path.append(theta.copy())
    path[-1] = end
    return path


def workspace_box(model, trajectory: TrajectorySpec, margin=WORKSPACE_MARGIN, path=None):
    """(lo, hi): the motion's joint range widened by `margin` on every side, every joint. (Without
    gravity a turn of the first joint turns the arm rigidly, but not the gains: K_p and K_d are
    matrices in the base frame, so the loop changes with it.)"""
    path = joint_path(model, trajectory) if path is None else path
    return np.min(path, axis=0) - margin, np.max(path, axis=0) + margin


def regular(model, theta, condition_limit=1e6) -> bool:
    """A pose where the task Jacobian is invertible (the controllers need J_t^-1 there)."""
    J = model.numeric().jacobians(np.concatenate([theta, np.zeros(model.ne)]))[0][list(model.task.rows)]
    return bool(np.all(np.isfinite(J)) and np.linalg.cond(J) < condition_limit)
