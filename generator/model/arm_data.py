"""What the later stages need of an arm beyond its equations, computed here once and handed on as
typed, frozen data: the controlled task rows, the rigid inverse kinematics' geometry, the
strain-gauge layout and fit of the paper's rig (section 7.1), the elastic blocks K_ee and D_ee,
and the names, sizes and parameter values. Lowering and emission read this, never the spec.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..spec.structure import task_rows

TASK_NAMES = ("x", "y", "phi")
# a spatial arm's end-effector twist: linear velocity, then angular (docs/physics.md)
SPATIAL_TASK_NAMES = ("x", "y", "z", "rx", "ry", "rz")
FULL_POSE_JOINTS = 6     # a spatial arm with this many joints or more controls the full pose
GAUGES_PER_BEAM = 3
GAUGE_POLYNOMIAL_POWERS = (2, 3)   # the cubic u = c2 x^2 + c3 x^3 of eq. 51
REACH_SLACK = 1e-9                 # |cos| of the 2R triangle allowed above 1 by rounding


@dataclass(frozen=True)
class TaskSpace:
    """The controlled rows of rho = (x, y, phi): all three from three joints on (redundant
    beyond, right pseudo-inverses), the position for two joints, the angle for one."""
    rows: tuple
    names: tuple
    redundant: bool


def task_space(nj: int, planar: bool = True) -> TaskSpace:
    """Planar: task_rows. Spatial: the full pose from six joints on, else the position."""
    if planar:
        rows = task_rows(nj)
        return TaskSpace(rows, tuple(TASK_NAMES[r] for r in rows), nj > len(rows))
    rows = tuple(range(6)) if nj >= FULL_POSE_JOINTS else (0, 1, 2)
    return TaskSpace(rows, tuple(SPATIAL_TASK_NAMES[r] for r in rows), nj > len(rows))


# the fields of the C runtime's flexarm_ik_planar, in its order
IK_PLANAR_FIELDS = ("bx", "by", "d1x", "d1y", "d2x", "d2y", "d3x", "d3y", "l1sq", "l2sq",
                    "two_l1l2", "a1", "a2", "reach_hi", "reach_lo")


@dataclass(frozen=True)
class InverseKinematics:
    """How theta = F_r^-1(rho) is solved: kind "angle" (one joint), "planar2" or "planar3"
    (closed forms, with the chain geometry in `planar`, IK_PLANAR_FIELDS order), or "newton"
    (damped least squares from the warm start)."""
    kind: str
    description: str
    planar: tuple = ()

    def planar_values(self) -> dict:
        return dict(zip(IK_PLANAR_FIELDS, self.planar))


def inverse_kinematics(nj: int, base_reach, link_reaches, ee_offset) -> InverseKinematics:
    """The closed form where the rigid chain allows it. Link i reaches from joint i to joint
    i + 1 (the last to the payload frame) in joint i's frame at zero angle."""
    if nj == 1:
        return InverseKinematics("angle", "phi = theta_1")
    if nj > 3:
        return InverseKinematics("newton", "damped least squares from the warm start (redundant arm)")
    reaches = [np.array(r, dtype=float) for r in link_reaches]
    ee = np.array(ee_offset, dtype=float)
    d1 = reaches[0]
    d2 = reaches[1] + (ee if nj == 2 else 0.0)
    d3 = reaches[2] + ee if nj == 3 else np.zeros(2)
    l1, l2 = float(np.hypot(*d1)), float(np.hypot(*d2))
    if l1 == 0.0 or l2 == 0.0:
        return InverseKinematics("newton", "damped least squares from the warm start (a zero-length link)")
    bx, by = base_reach
    values = (bx, by, d1[0], d1[1], d2[0], d2[1], d3[0], d3[1], l1 * l1, l2 * l2, 2 * l1 * l2,
              math.atan2(d1[1], d1[0]), math.atan2(d2[1], d2[0]), 1.0 + REACH_SLACK,
              -1.0 - REACH_SLACK)
    if nj == 3:
        return InverseKinematics("planar3", "closed form: wrist point, then the 2R triangle",
                                 tuple(float(v) for v in values))
    return InverseKinematics("planar2", "closed form (2R)", tuple(float(v) for v in values))


def gauge_positions(length: float) -> np.ndarray:
    """The paper's rig: k gauges evenly spaced, x_i = i L / (k + 1), i = 1..k."""
    return length * np.arange(1, GAUGES_PER_BEAM + 1) / (GAUGES_PER_BEAM + 1)


def tip_from_curvature(length: float) -> np.ndarray:
    """The 2 x k matrix G with (u(L), u'(L)) = G kappa, kappa_i = u''(x_i), of the least-squares
    fit of eq. 51's polynomial to the curvatures (n = 3 <= k + 1)."""
    x = gauge_positions(length)
    A = np.column_stack([p * (p - 1) * x ** (p - 2) for p in GAUGE_POLYNOMIAL_POWERS])
    tip = np.array([[length ** p for p in GAUGE_POLYNOMIAL_POWERS],
                    [p * length ** (p - 1) for p in GAUGE_POLYNOMIAL_POWERS]])
    return tip @ np.linalg.pinv(A)


def _rows(a) -> tuple:
    return tuple(tuple(float(v) for v in row) for row in np.atleast_2d(a))


@dataclass(frozen=True)
class GaugeBeam:
    """One flexible link's strain gauges: stations, the fit G of eq. 51, and (for simulated
    gauges) the curvatures psi_k''(x_i) of its modes and their least-squares inverse."""
    name: str
    length: float
    coords: tuple                   # indices of the beam's modes in q
    positions: tuple                # x_i (m)
    fit: tuple                      # 2 x k
    curvature_from_modes: tuple     # k x modes
    modes_from_curvature: tuple     # modes x k


def gauge_beam(name, length, coords, shapes) -> GaugeBeam:
    x = gauge_positions(length)
    psi2 = shapes.evaluate(x, 2).T            # gauges x modes
    return GaugeBeam(name, float(length), tuple(coords), tuple(float(v) for v in x),
                     _rows(tip_from_curvature(length)), _rows(psi2), _rows(np.linalg.pinv(psi2)))


@dataclass(frozen=True)
class ArmData:
    """Everything about one arm that lowering, emission and simulation read besides its
    expressions. Matrices are tuples of row tuples."""
    name: str
    source: str                     # the spec's file name (base name only)
    spec_sha256: str
    nq: int
    nj: int
    ne: int
    np: int
    joint_names: tuple
    beam_names: tuple
    coordinate_names: tuple
    beam_coords: tuple              # ((beam name, (coordinate indices)), ...)
    parameter_names: tuple
    parameter_values: tuple
    K: tuple
    D: tuple
    task: TaskSpace
    ik: InverseKinematics
    gauges: tuple                   # GaugeBeam per flexible link, from the base
    example: "ExampleLoop" = None   # the emitted example_main.c's move and gains
    planar: bool = True             # False: a spatial arm (6-row Jacobians, tip transform)
    runtime: tuple = ()             # spec.runtime.RuntimeValue per runtime parameter

    @property
    def runtime_elastic(self) -> bool:
        """K or D depends on a runtime value (a beam's stiffness, mass or damping ratio)."""
        return any(r.owner in self.beam_names for r in self.runtime)

    @property
    def nb(self) -> int:
        return len(self.beam_names)

    @property
    def K_ee(self) -> tuple:
        return tuple(row[self.nj:] for row in self.K[self.nj:])

    @property
    def D_ee(self) -> tuple:
        return tuple(row[self.nj:] for row in self.D[self.nj:])

    @property
    def task_dimension(self) -> int:
        """Rows of the Jacobians: (x, y, phi), or a spatial arm's (v; omega)."""
        return 3 if self.planar else 6

    @property
    def coordinate_macros(self) -> tuple:
        """(macro suffix, index): ("Q_J2", 1), ("MODE_B5_1", 5), from the spec's own names."""
        macros = [(f"Q_{j.upper()}", i) for i, j in enumerate(self.joint_names)]
        for beam, coords in self.beam_coords:
            # the coordinate's name after q_<beam>_: the mode number, or a spatial family's y1, t1
            prefix = f"q_{beam}_"
            macros += [(f"MODE_{beam.upper()}_{self.coordinate_names[idx][len(prefix):].upper()}", idx)
                       for idx in coords]
        return tuple(macros)


# The example loop's move: 0.3 rad per joint in 2 s from the pose `flexarm check` analyses, with a
# task-space PD of 1 Hz and damping ratio 0.7 on the rigid robot's task-space inertia there. A
# starting point that runs on every arm, not a tuned or certified controller.
EXAMPLE_MOVE_RAD, EXAMPLE_MOVE_S, EXAMPLE_HZ, EXAMPLE_ZETA = 0.3, 2.0, 1.0, 0.7


@dataclass(frozen=True)
class ExampleLoop:
    start: tuple                    # joint angles (rad)
    end: tuple
    move_time: float                # s
    Kp: tuple                       # NT x NT
    Kd: tuple


def example_loop(num, nj, ne, rows) -> ExampleLoop:
    """The example loop of EXAMPLE_* above, from the model's numeric evaluators."""
    start = np.array([0.0] + [math.pi / 4] * (nj - 1))
    J = num.jacobians(np.concatenate([start, np.zeros(ne)]))[0][list(rows)]
    J_plus = np.linalg.pinv(J)          # the start pose may be singular for an odd arm
    L = J_plus.T @ num.rigid_mass_matrix(start) @ J_plus    # the task-space inertia
    w = 2 * math.pi * EXAMPLE_HZ
    return ExampleLoop(tuple(start), tuple(start + EXAMPLE_MOVE_RAD), EXAMPLE_MOVE_S,
                       _rows(w * w * L), _rows(2 * EXAMPLE_ZETA * w * L))


def source_name(source: str) -> str:
    return Path(source).name
