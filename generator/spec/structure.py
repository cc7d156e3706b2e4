"""Structural checks of a chain that parsed: arms the model cannot handle, found from the spec's
numbers alone, so that every spec that validates also generates finite code.

* A joint that moves nothing (no mass, inertia or rotor inertia outboard of it) makes the mass
  matrix singular at every pose.
* A joint that cannot move the controlled task coordinates (it sits on the end effector, or on
  another joint) makes the task Jacobian singular at every pose, so the controllers and the
  payload-dominated model of the arm have no inverse to work with.
The geometry is the rigid chain's (every beam straight) at a few generic joint angles.
"""
from __future__ import annotations

import difflib
import math

import numpy as np

from .geometry import axis_rotation, rigid_view, skew, spatial_inertia
from .types import FlexibleBody, Joint

POSES = 3            # generic joint angles tried: a structural singularity is singular at all
RANK_TOLERANCE = 1e-9  # singular value / chain length below which the task Jacobian is singular
SINGULAR_INERTIA = 1e-12  # least / largest eigenvalue of M below which M is singular


PLANAR_TASK = ("x", "y", "phi")
SPATIAL_TASK = ("x", "y", "z", "rx", "ry", "rz")
FULL_POSE_JOINTS = 6     # a spatial arm with this many joints or more controls the full pose


def task_rows(nj: int) -> tuple:
    """The default controlled rows of rho = (x, y, phi): all three from three joints on, the
    position for two joints, the angle for one."""
    return (0, 1, 2) if nj >= 3 else (0, 1) if nj == 2 else (2,)


def chosen_task_rows(nj: int, planar: bool, task=None) -> tuple:
    """The controlled rows of the task coordinates (PLANAR_TASK or SPATIAL_TASK): the spec's
    `task` (checked by task_problems), else the default: task_rows for a planar arm, a spatial
    one's full pose from FULL_POSE_JOINTS joints on and its position below."""
    names = PLANAR_TASK if planar else SPATIAL_TASK
    if task:
        return tuple(sorted(names.index(n) for n in task))
    if planar:
        return task_rows(nj)
    return tuple(range(6)) if nj >= FULL_POSE_JOINTS else (0, 1, 2)


def task_problems(task, nj: int, planar: bool) -> list:
    """[(index into task or None, message)] of a spec's `task`: names of its arm's coordinates,
    none twice, at least one and at most one per joint."""
    if task is None:
        return []
    names = PLANAR_TASK if planar else SPATIAL_TASK
    kind = "a planar" if planar else "a spatial"
    out, seen = [], set()
    for i, name in enumerate(task):
        if name not in names:
            hint = difflib.get_close_matches(str(name), names, n=1, cutoff=0.5)
            extra = f"did you mean '{hint[0]}'? " if hint else ""
            out.append((i, f"unknown task coordinate {name!r} of {kind} arm: {extra}valid: "
                        f"{', '.join(names)}"))
        elif name in seen:
            out.append((i, f"{name!r} is listed twice"))
        seen.add(name)
    if not task:
        out.append((None, "the task is empty: name at least one coordinate"))
    elif len(task) > nj:
        out.append((None, f"{len(task)} task coordinates for {nj} joint{'s' * (nj != 1)}: "
                    "at most one per joint"))
    return out


def _attachment(body):
    if isinstance(body, FlexibleBody):
        return (body.length, 0.0)
    return body.attachment


def _joint_points(entries, ee_offset, angles):
    """World positions of each joint and of the end effector at the given joint angles."""
    x = y = phi = 0.0
    joints, k = [], 0
    for entry in entries:
        if isinstance(entry, Joint):
            phi += angles[k]
            k += 1
            joints.append((x, y))
        else:
            ox, oy = _attachment(entry)
            x, y = x + math.cos(phi) * ox - math.sin(phi) * oy, y + math.sin(phi) * ox + math.cos(phi) * oy
    ex, ey = ee_offset
    return joints, (x + math.cos(phi) * ex - math.sin(phi) * ey, y + math.sin(phi) * ex + math.cos(phi) * ey)


def _rigid_mass_matrix(entries, payload, angles) -> np.ndarray:
    """M_thetatheta of the chain held rigid (beams straight) at the joint angles: sum over bodies
    of J_b^T M_b J_b with J_b the body frame's velocity Jacobian, plus the rotors (section 3)."""
    nj = len(angles)
    M = np.zeros((nj, nj))
    x = y = phi = 0.0
    joints = []                      # (index, x, y) of the joints inboard of the current body
    k = 0
    for entry in list(entries) + [payload]:
        if isinstance(entry, Joint):
            phi += angles[k]
            joints.append((k, x, y))
            M[k, k] += entry.rotor_inertia
            k += 1
            continue
        if isinstance(entry, FlexibleBody):
            m, cx, cy, inertia = entry.mass, entry.mass * entry.length / 2, 0.0, \
                entry.mass * entry.length ** 2 / 3
        else:
            m, cx, cy, inertia = entry.mass, entry.first_moment, entry.first_moment_y, entry.inertia
        c, s_ = math.cos(phi), math.sin(phi)
        wx, wy = c * cx - s_ * cy, s_ * cx + c * cy            # first moment in the world frame
        Mb = np.array([[m, 0.0, -wy], [0.0, m, wx], [-wy, wx, inertia]])
        J = np.zeros((3, nj))
        for i, xi, yi in joints:
            J[:, i] = (-(y - yi), x - xi, 1.0)
        M += J.T @ Mb @ J
        if entry is not payload:
            ox, oy = _attachment(entry)
            x, y = x + c * ox - s_ * oy, y + s_ * ox + c * oy
    return M


def _spatial_rigid_mass_matrix(entries, payload, angles) -> np.ndarray:
    """M_thetatheta of a spatial chain held rigid: sum over bodies of J_b^T M_b J_b in the world
    frame, J_b's columns the joints' twists (a_i x (p - p_i); a_i) at the body's origin."""
    nj = len(angles)
    M = np.zeros((nj, nj))
    R, p = np.eye(3), np.zeros(3)
    joints, k = [], 0
    for entry in list(entries) + [payload]:
        if isinstance(entry, Joint):
            R = R @ axis_rotation(entry.unit_axis, angles[k])
            joints.append((k, R @ np.array(entry.unit_axis), p.copy()))
            M[k, k] += entry.rotor_inertia
            k += 1
            continue
        if entry is payload:
            m, s, I_o = entry.mass, np.array(entry.moment3), np.array(entry.tensor)
            offset, R_offset = np.zeros(3), np.eye(3)
        else:
            m, s, I_o, offset, R_offset = rigid_view(entry)
        J = np.zeros((6, nj))
        for i, a, p_i in joints:
            J[:3, i], J[3:, i] = np.cross(a, p - p_i), a
        M += J.T @ spatial_inertia(m, R @ s, R @ I_o @ R.T) @ J
        p, R = p + R @ offset, R @ R_offset
    return M


def rigid_pivots(entries, payload, angles):
    """(pivots, diagonal) of M_thetatheta of the chain held rigid at the joint angles, in O(n),
    both from the last joint to the first; the pivots stop at the first that is not positive.
    The pivots D_i of its factorisation by the articulated-body recursion (tip to base: D_i =
    S_i^T I^A_i S_i + I_r,i, I^A_{i-1} = I^A_i - U U^T / D_i + the bodies between, U = I^A_i S_i)
    are all positive exactly when M is positive definite, and the smallest is M's nearest
    approach to singular: a joint (or joints on one axis) moving no inertia makes one zero. They
    are those of M's LDL^T with the last joint first (its Cholesky factor's squared diagonal, of
    M with rows and columns reversed), and the diagonal is M's. Planar chains are the spatial case with every axis z. Everything is in the base frame, inertias
    about its origin (twists S_i = (p_i x a_i; a_i))."""
    segments, joints = [[]], []        # the bodies' 6 x 6 inertias after each joint; (S, rotor)
    R, p, k = np.eye(3), np.zeros(3), 0
    for entry in list(entries) + [payload]:
        if isinstance(entry, Joint):
            R = R @ axis_rotation(entry.unit_axis, angles[k])
            a = R @ np.array(entry.unit_axis, dtype=float)
            joints.append((np.concatenate([np.cross(p, a), a]), entry.rotor_inertia))
            segments.append([])
            k += 1
            continue
        if entry is payload:
            m, s, I_o = entry.mass, np.array(entry.moment3, dtype=float), np.array(entry.tensor)
            offset, R_offset = np.zeros(3), np.eye(3)
        else:
            m, s, I_o, offset, R_offset = rigid_view(entry)
        X = np.block([[np.eye(3), -skew(p)], [np.zeros((3, 3)), np.eye(3)]])  # base twist -> at p
        segments[-1].append(X.T @ spatial_inertia(m, R @ s, R @ I_o @ R.T) @ X)
        p, R = p + R @ offset, R @ R_offset
    articulated, composite = np.zeros((6, 6)), np.zeros((6, 6))
    pivots, diagonal = [], []
    for (S, rotor), bodies in zip(reversed(joints), reversed(segments[1:])):
        outboard = sum(bodies, np.zeros((6, 6)))
        articulated, composite = articulated + outboard, composite + outboard
        U = articulated @ S
        D = float(S @ U) + rotor
        pivots.append(D)
        diagonal.append(float(S @ composite @ S) + rotor)
        if not D > 0.0:
            break                  # not positive definite: the remaining pivots mean nothing
        articulated = articulated - np.outer(U, U) / D
    return pivots, diagonal


def _mass_matrix_singular(entries, payload, angles) -> bool:
    """Whether the smallest of rigid_pivots is below SINGULAR_INERTIA times the largest diagonal
    entry of M (or not positive)."""
    pivots, diagonal = rigid_pivots(entries, payload, angles)
    scale = max(diagonal)
    return not (scale > 0.0 and min(pivots) > SINGULAR_INERTIA * scale)


def structural_problems(entries, payload, ee_offset, planar=True, task=None) -> list:
    """[(chain index, message)] for the chain `entries` (Joint and body dataclasses in order).
    A spatial chain is checked for a singular mass matrix; a planar one also for a task
    Jacobian (of the spec's `task`, or the default rows) singular at every pose."""
    joint_index = [i for i, e in enumerate(entries) if isinstance(e, Joint)]
    nj = len(joint_index)
    if nj == 0:
        return []
    problems = []
    rng = np.random.default_rng(1)
    null = None
    for _ in range(POSES):
        angles = rng.uniform(-math.pi, math.pi, nj)
        if not _mass_matrix_singular(entries, payload, angles):
            break
        # singular (rare, and a chain of at most MAX_JOINTS): the dense M names the joints
        mass_matrix = _rigid_mass_matrix if planar else _spatial_rigid_mass_matrix
        null = np.linalg.eigh(mass_matrix(entries, payload, angles))[1][:, 0]
    if null is not None:
        moved = [entries[joint_index[k]].name for k in range(nj) if abs(null[k]) > 1e-6]
        names = ", ".join(f"'{n}'" for n in moved)
        problems.append((joint_index[int(np.argmax(np.abs(null)))],
                         f"{'joint ' + names + ' moves no inertia' if len(moved) == 1 else 'joints ' + names + ' move no inertia together'}: "
                         "the mass matrix is singular at every pose (a joint "
                         "with nothing away from its axis, or joints on one axis with no inertia "
                         "between them); give a rotor_inertia, or the bodies a length or a mass"))
    if not planar:
        return problems
    rows = list(chosen_task_rows(nj, True, task))
    scale = max([math.hypot(*_attachment(e)) for e in entries if not isinstance(e, Joint)]
                + [math.hypot(*ee_offset), 1e-12])
    rng = np.random.default_rng(1)
    singular_everywhere, blamed = True, None
    for _ in range(POSES):
        joints, (ex, ey) = _joint_points(entries, ee_offset, rng.uniform(-math.pi, math.pi, nj))
        J = np.array([[-(ey - y) for x, y in joints], [ex - x for x, y in joints], [1.0] * nj])[rows]
        if np.linalg.svd(J, compute_uv=False).min() > RANK_TOLERANCE * scale:
            singular_everywhere = False
            break
        for k, (x, y) in enumerate(joints):
            on_tip = math.hypot(ex - x, ey - y) <= RANK_TOLERANCE * scale and len(rows) == 2
            on_previous = k > 0 and math.hypot(x - joints[k - 1][0], y - joints[k - 1][1]) \
                <= RANK_TOLERANCE * scale
            if on_tip:
                blamed = (k, "the end effector", "give the bodies after it a length or the end "
                          "effector an offset")
                break
            if on_previous:
                blamed = (k, f"joint '{entries[joint_index[k - 1]].name}'",
                          "give the bodies between the two joints a length")
                break
    if singular_everywhere:
        task = ", ".join(("x", "y", "phi")[r] for r in rows)
        if blamed is not None:
            k, where, fix = blamed
            problems.append((joint_index[k], f"joint '{entries[joint_index[k]].name}' sits on {where} "
                             f"at every pose, so it cannot move the controlled ({task}) independently "
                             f"and the task Jacobian is singular everywhere; {fix}"))
        else:
            problems.append((joint_index[-1], f"the task Jacobian of ({task}) is singular at every "
                             "pose: the joints cannot move the end effector in every task direction"))
    return problems
