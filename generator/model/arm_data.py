"""What the later stages need of an arm beyond its equations, computed here once and handed on as
typed, frozen data: the controlled task rows, the rigid inverse kinematics' geometry, the
strain-gauge layout and fit of the paper's rig (section 7.1), the elastic blocks K_ee and D_ee,
and the names, sizes and parameter values. Lowering and emission read this, never the spec.
Every number computed here that the emitted code carries (fits, pseudo-inverses, the closed
forms' geometry, the example's gains) is computed by flexarm.reproducible's routines: the same
on every machine.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..reproducible import MP, matmul, mpf, pinv, to_float
from ..spec.structure import PLANAR_TASK as TASK_NAMES
from ..spec.structure import SPATIAL_TASK as SPATIAL_TASK_NAMES   # a spatial twist: v, then omega
from ..spec.structure import chosen_task_rows
GAUGES_PER_BEAM = 3
GAUGE_POLYNOMIAL_POWERS = (2, 3)   # the cubic u = c2 x^2 + c3 x^3 of eq. 51
# a spatial beam's twist phi = b1 x + b2 x^2 (phi(0) = 0 at the clamp), fitted to phi'(x_i)
TWIST_POLYNOMIAL_POWERS = (1, 2)
SPATIAL_FAMILIES = ("y", "z", "t")  # bending along y, along z, torsion: a beam's q order
SPATIAL_TIPS = 5                    # per beam (v(L), v'(L), w(L), w'(L), phi(L))
REACH_SLACK = 1e-9                 # |cos| of the 2R triangle allowed above 1 by rounding


@dataclass(frozen=True)
class TaskSpace:
    """The controlled rows of rho = (x, y, phi): all three from three joints on (redundant
    beyond, right pseudo-inverses), the position for two joints, the angle for one."""
    rows: tuple
    names: tuple
    redundant: bool


def task_space(nj: int, planar: bool = True, task=None) -> TaskSpace:
    """The spec's `task` (names), else the default (structure.chosen_task_rows)."""
    rows = chosen_task_rows(nj, planar, task)
    names = TASK_NAMES if planar else SPATIAL_TASK_NAMES
    return TaskSpace(rows, tuple(names[r] for r in rows), nj > len(rows))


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
    l1, l2 = _hypot(d1), _hypot(d2)
    if l1 == 0.0 or l2 == 0.0:
        return InverseKinematics("newton", "damped least squares from the warm start (a zero-length link)")
    bx, by = base_reach
    values = (bx, by, d1[0], d1[1], d2[0], d2[1], d3[0], d3[1], l1 * l1, l2 * l2, 2 * l1 * l2,
              _atan2(d1[1], d1[0]), _atan2(d2[1], d2[0]), 1.0 + REACH_SLACK,
              -1.0 - REACH_SLACK)
    if nj == 3:
        return InverseKinematics("planar3", "closed form: wrist point, then the 2R triangle",
                                 tuple(float(v) for v in values))
    return InverseKinematics("planar2", "closed form (2R)", tuple(float(v) for v in values))


def _hypot(v) -> float:
    return to_float(MP.sqrt(mpf(v[0]) ** 2 + mpf(v[1]) ** 2))


def _atan2(y, x) -> float:
    return to_float(MP.atan2(mpf(y), mpf(x)))


def gauge_positions(length: float) -> np.ndarray:
    """The paper's rig: k gauges evenly spaced, x_i = i L / (k + 1), i = 1..k."""
    return length * np.arange(1, GAUGES_PER_BEAM + 1) / (GAUGES_PER_BEAM + 1)


def _fit_matrix(length: float, rows_of, tip_rows) -> np.ndarray:
    """tip_rows (MP) times the least-squares inverse (A^T A)^-1 A^T of A[i] = rows_of(x_i) at
    the gauge stations, in MP and rounded once."""
    A = MP.matrix([rows_of(mpf(x)) for x in gauge_positions(length)])
    fit = MP.matrix(tip_rows) * MP.inverse(A.T * A) * A.T
    return np.array([[to_float(fit[i, j]) for j in range(fit.cols)] for i in range(fit.rows)])


def tip_from_curvature(length: float) -> np.ndarray:
    """The 2 x k matrix G with (u(L), u'(L)) = G kappa, kappa_i = u''(x_i), of the least-squares
    fit of eq. 51's polynomial to the curvatures (n = 3 <= k + 1)."""
    L, powers = mpf(length), GAUGE_POLYNOMIAL_POWERS
    return _fit_matrix(length, lambda x: [p * (p - 1) * x ** (p - 2) for p in powers],
                       [[L ** p for p in powers], [p * L ** (p - 1) for p in powers]])


def twist_from_rate(length: float) -> np.ndarray:
    """The 1 x k row T with phi(L) = T phi', phi'_i = phi'(x_i) the shear gauges' twist rates, of
    the least-squares fit of phi = b1 x + b2 x^2 (TWIST_POLYNOMIAL_POWERS) to them."""
    L, powers = mpf(length), TWIST_POLYNOMIAL_POWERS
    return _fit_matrix(length, lambda x: [p * x ** (p - 1) for p in powers],
                       [[L ** p for p in powers]])


def cubic_foreshortening(length: float) -> np.ndarray:
    """The 2 x 2 Q with int_0^L u'^2 dx = t^T Q t for the cubic of eq. 51 through the tip values
    t = (u(L), u'(L)): how the tip kernel foreshortens a beam from its tips alone."""
    L, powers = mpf(length), GAUGE_POLYNOMIAL_POWERS
    A = MP.matrix([[L ** p for p in powers], [p * L ** (p - 1) for p in powers]])
    H = MP.matrix([[MP.mpf(p * r) * L ** (p + r - 1) / (p + r - 1) for r in powers] for p in powers])
    Ainv = MP.inverse(A)
    Q = Ainv.T * H * Ainv
    return np.array([[to_float(Q[i, j]) for j in range(2)] for i in range(2)])


def _block_diagonal(blocks) -> np.ndarray:
    """The blocks (2-D arrays) along the diagonal of one matrix, zero elsewhere."""
    blocks = [np.atleast_2d(np.asarray(b, dtype=float)) for b in blocks]
    out = np.zeros((sum(b.shape[0] for b in blocks), sum(b.shape[1] for b in blocks)))
    r = c = 0
    for b in blocks:
        out[r:r + b.shape[0], c:c + b.shape[1]] = b
        r, c = r + b.shape[0], c + b.shape[1]
    return out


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

    @property
    def readings(self) -> int:
        """Gauge readings of the beam per sample."""
        return len(self.positions)

    def tips_from_readings(self) -> np.ndarray:
        """The linear map of the beam's readings to its tip values: the fit G (2 x k)."""
        return np.array(self.fit)


@dataclass(frozen=True)
class SpatialGaugeBeam(GaugeBeam):
    """A spatial beam's gauges: at each station a bending gauge per bending plane it has (the
    curvature v'' or w'') and, if it twists, a shear gauge (the twist rate phi'). Its readings
    are k per family, in `families` order (SPATIAL_FAMILIES, q's). `fit` is eq. 51's for both
    planes (it depends on L alone), `twist_fit` the 1 x k T of phi(L) = T phi';
    curvature_from_modes maps the beam's modes to all its readings (block diagonal over the
    families) and modes_from_curvature is its pseudo-inverse, family by family."""
    families: tuple = ("y",)
    twist_fit: tuple = ()

    @property
    def readings(self) -> int:
        return len(self.families) * len(self.positions)

    def tips_from_readings(self) -> np.ndarray:
        """SPATIAL_TIPS x readings: (v, v', w, w', phi)(L), zero rows for a family it lacks."""
        k = len(self.positions)
        out = np.zeros((SPATIAL_TIPS, self.readings))
        for n, family in enumerate(self.families):
            cols = slice(n * k, (n + 1) * k)
            if family == "t":
                out[4, cols] = self.twist_fit
            else:
                at = 2 * SPATIAL_FAMILIES.index(family)
                out[at:at + 2, cols] = self.fit
        return out


def gauge_beam(name, length, coords, shapes) -> GaugeBeam:
    x = gauge_positions(length)
    psi2 = shapes.exact(x, 2).T               # gauges x modes
    return GaugeBeam(name, float(length), tuple(coords), tuple(float(v) for v in x),
                     _rows(tip_from_curvature(length)), _rows(psi2), _rows(pinv(psi2)))


def spatial_gauge_beam(name, length, coords, shapes: dict) -> SpatialGaugeBeam:
    """shapes: family -> its shapes (psi_y, psi_z: bending, read as curvatures; chi: torsion,
    read as the twist rate), those of the families the beam has."""
    x = gauge_positions(length)
    families = tuple(f for f in SPATIAL_FAMILIES if f in shapes)
    blocks = [shapes[f].exact(x, 1 if f == "t" else 2).T for f in families]   # gauges x modes
    return SpatialGaugeBeam(
        name, float(length), tuple(coords), tuple(float(v) for v in x),
        _rows(tip_from_curvature(length)), _rows(_block_diagonal(blocks)),
        _rows(_block_diagonal([pinv(b) for b in blocks])), families,
        tuple(float(v) for v in twist_from_rate(length)[0]))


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
    gauges: tuple                   # GaugeBeam (SpatialGaugeBeam) per flexible link, from the base
    example: "ExampleLoop" = None   # the emitted example_main.c's move and gains
    planar: bool = True             # False: a spatial arm (6-row Jacobians, tip transform)
    runtime: tuple = ()             # spec.runtime.RuntimeValue per runtime parameter
    gravity: bool = False           # the spec has gravity (the controllers' static sag)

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
    def pose_size(self) -> int:
        """Values of a pose: (x, y, phi), or a spatial arm's 4 x 4 transform, row-major."""
        return 3 if self.planar else 16

    @property
    def trajectory_size(self) -> int:
        """Values of a trajectory's end point: its task coordinates or its joint angles."""
        return max(self.nj, self.task_dimension)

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
    substeps: int = 5               # RK4 steps of the plant per 200 Hz period


EXAMPLE_SAMPLE_HZ = 200.0
EXAMPLE_STEPS_PER_PERIOD = 10       # RK4 steps per period of the fastest mode (the project's rule)
# The example's gains come through CasADi's evaluation of J and M at the start pose, whose sines
# are the C library's: rounded to this many significant digits they do not move with its last bit
EXAMPLE_GAIN_DIGITS = 10


def spatial_start(nj: int) -> np.ndarray:
    """A spatial arm's start: -pi/8 at the base, -pi/4 at the shoulder (raised, for a pitching
    shoulder), pi/2 at every joint beyond, so that no elbow or wrist is near straight, nor the tip
    over the base's axis: where a task Jacobian is singular and a gravity-loaded arm cannot be
    held by task-space gains."""
    return np.array(([-math.pi / 8, -math.pi / 4] + [math.pi / 2] * (nj - 2))[:nj])


def example_start(nj: int, planar: bool = True) -> np.ndarray:
    """The example loop's start: (0, pi/4, ...) on a planar arm, spatial_start on a spatial one."""
    return np.array([0.0] + [math.pi / 4] * (nj - 1)) if planar else spatial_start(nj)


def example_loop(num, nj, ne, rows, fastest_hz=0.0, planar=True) -> ExampleLoop:
    """The example loop of EXAMPLE_* above, from the model's numeric evaluators; fastest_hz: the
    arm's fastest mode at the start pose, which sets the plant's substeps."""
    start = example_start(nj, planar)
    J = num.jacobians(np.concatenate([start, np.zeros(ne)]))[0][list(rows)]
    J_plus = pinv(J)                    # the start pose may be singular for an odd arm
    L = matmul(J_plus.T, num.rigid_mass_matrix(start), J_plus)    # the task-space inertia
    w = 2 * math.pi * EXAMPLE_HZ
    substeps = max(5, math.ceil(EXAMPLE_STEPS_PER_PERIOD * fastest_hz / EXAMPLE_SAMPLE_HZ))
    def gains(a):
        return tuple(tuple(float(f"{v:.{EXAMPLE_GAIN_DIGITS}g}") for v in row) for row in _rows(a))
    return ExampleLoop(tuple(start), tuple(start + EXAMPLE_MOVE_RAD), EXAMPLE_MOVE_S,
                       gains(w * w * L), gains(2 * EXAMPLE_ZETA * w * L), substeps)


def source_name(source: str) -> str:
    return Path(source).name
