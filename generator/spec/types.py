"""The spec entities: one frozen dataclass each, every default written here.

Each field carries its schema in `metadata` (kind, bounds, choices, doc), the single table the
loader validates against and the JSON Schema is generated from. Physics and units follow
docs/physics.md: SI units, first moments in kg m and inertias in kg m^2 about the
body frame's origin (the body's inboard end), not about the centre of mass.
"""
from __future__ import annotations

from dataclasses import MISSING, dataclass, field
import math
from typing import Optional, Union

SHAPES = ("polynomial", "clamped_free", "clamped_mass")
MAX_MODES = 20          # beyond this the assumed-mode model is a typo, not an intent
MAX_POLYNOMIAL_MODES = 7   # monomials x^2..x^8: with 8 the beam's Gram matrix is no longer
                           # positive definite in double precision
# Hard bounds, orders of magnitude beyond any arm (plausibility.py warns far inside them), so that
# every value that validates keeps the model's arithmetic in double range: a typo is an error.
MAX_LENGTH, MIN_BEAM_LENGTH = 1e3, 1e-4        # m
MAX_MASS, MIN_BEAM_MASS = 1e6, 1e-6            # kg
MAX_FIRST_MOMENT = 1e9                          # kg m
MAX_INERTIA = 1e9                               # kg m^2
MIN_EI, MAX_EI = 1e-6, 1e12                     # N m^2
MAX_TORQUE = 1e9                                # N m
# The longest chain: 100 joints is more than any hyper-redundant arm flexarm's users build; the
# bound keeps a hostile or runaway spec (a 10,000-link URDF) a clear error, not an hour's work.
MAX_JOINTS = 100
MAX_CHAIN_ENTRIES = 1000


def spec_field(kind, doc, default=MISSING, *, minimum=None, exclusive_minimum=None,
               maximum=None, exclusive_maximum=None, choices=None, entity=None):
    """A dataclass field with its schema. kind: number | integer | string | identifier |
    vec2 | vec3 | vec23 (two or three numbers) | moment (a number or three) | inertia (a number
    or an Inertia mapping) | entity (a nested spec dataclass, given in `entity`)."""
    meta = dict(kind=kind, doc=doc, minimum=minimum, exclusive_minimum=exclusive_minimum,
                maximum=maximum, exclusive_maximum=exclusive_maximum, choices=choices,
                entity=entity)
    if default is MISSING:
        return field(metadata=meta)
    if isinstance(default, (list, dict)) or hasattr(default, "__dataclass_fields__"):
        return field(default_factory=lambda: default, metadata=meta)
    return field(default=default, metadata=meta)


PLANAR_AXIS = (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Joint:
    """Revolute joint about `axis`: the outboard frame is the inboard one turned by theta about it."""
    name: str = spec_field("identifier", "Joint name; becomes part of emitted C identifiers.")
    axis: Optional[tuple] = spec_field(
        "vec3", "Rotation axis [ax, ay, az] in the frame the joint sits in (normalised); default "
        "[0, 0, 1], the planar arm's.", None, minimum=-1e6, maximum=1e6)
    rotor_inertia: float = spec_field(
        "number", "Rotor inertia seen at the output shaft (kg m^2); T_rotor = 1/2 I_r thetadot^2.",
        0.0, minimum=0.0, maximum=MAX_INERTIA)
    torque_limit: Optional[float] = spec_field(
        "number", "Largest torque the joint's drive delivers (N m), optional: `flexarm tune` keeps "
        "its gains within it.", None, exclusive_minimum=0.0, maximum=MAX_TORQUE)
    lower_limit: Optional[float] = spec_field(
        "number", "Lowest joint angle (rad), optional (URDF import carries it).", None,
        minimum=-1e3, maximum=1e3)
    upper_limit: Optional[float] = spec_field(
        "number", "Highest joint angle (rad), optional.", None, minimum=-1e3, maximum=1e3)
    velocity_limit: Optional[float] = spec_field(
        "number", "Largest joint rate (rad/s), optional.", None, exclusive_minimum=0.0,
        maximum=1e6)

    @property
    def unit_axis(self) -> tuple:
        if self.axis is None:
            return PLANAR_AXIS
        norm = math.sqrt(sum(a * a for a in self.axis))
        if norm == 0.0:
            return tuple(self.axis)       # refused by the loader: no direction
        return tuple(a / norm for a in self.axis)


@dataclass(frozen=True)
class Flexible:
    """Assumed-mode discretisation of a uniform Euler-Bernoulli beam clamped at x = 0."""
    EI: float = spec_field("number", "Bending stiffness (N m^2).", minimum=MIN_EI, maximum=MAX_EI)
    modes: int = spec_field("integer", "Number of assumed modes.", minimum=1, maximum=MAX_MODES)
    shape: str = spec_field("string", "Shape-function family: polynomial (x^2, x^3, ...), "
                            "clamped_free (the clamped-free beam's modes) or clamped_mass (the "
                            "modes of the beam clamped with everything outboard lumped at its tip: "
                            "the clamped-free modes when nothing is outboard). The default, "
                            "clamped_mass, converges fastest for a beam that carries a load.",
                            "clamped_mass", choices=SHAPES)
    damping_ratio: float = spec_field(
        "number", "Modal damping ratio zeta of the isolated clamped beam's modes.", 0.0,
        minimum=0.0, exclusive_maximum=1.0)


@dataclass(frozen=True)
class Bending:
    """Bending in the beam's x-z plane: deflection w(x) = psi_z^T q_z along the body's z."""
    EI: float = spec_field("number", "Bending stiffness about the body's y-axis (N m^2).",
                           minimum=MIN_EI, maximum=MAX_EI)
    modes: int = spec_field("integer", "Number of assumed modes.", minimum=1, maximum=MAX_MODES)
    shape: str = spec_field("string", "Shape-function family, as for `flexible.shape`.",
                            "clamped_mass", choices=SHAPES)


@dataclass(frozen=True)
class Torsion:
    """Twist about the beam's x-axis: phi(x) = chi^T q_t."""
    GJ: float = spec_field("number", "Torsional stiffness (N m^2).", minimum=MIN_EI, maximum=MAX_EI)
    polar_inertia: float = spec_field(
        "number", "Mass moment of inertia per unit length about the beam's axis, rhoJ_p (kg m).",
        exclusive_minimum=0.0, maximum=MAX_INERTIA)
    modes: int = spec_field("integer", "Number of assumed modes.", minimum=1, maximum=MAX_MODES)
    shape: str = spec_field("string", "Shape-function family: polynomial ((x/L)^k), clamped_free "
                            "(the clamped-free shaft's sin((2k-1) pi x / 2L)) or clamped_mass (the "
                            "shaft with everything outboard lumped at its tip).",
                            "clamped_mass", choices=SHAPES)


@dataclass(frozen=True)
class Inertia:
    """An inertia tensor about the body frame's origin, in its axes (kg m^2); a product xy is
    -integral of x y dm, as in URDF. Missing entries are 0."""
    xx: float = spec_field("number", "I_xx.", 0.0, minimum=-MAX_INERTIA, maximum=MAX_INERTIA)
    yy: float = spec_field("number", "I_yy.", 0.0, minimum=-MAX_INERTIA, maximum=MAX_INERTIA)
    zz: float = spec_field("number", "I_zz.", 0.0, minimum=-MAX_INERTIA, maximum=MAX_INERTIA)
    xy: float = spec_field("number", "I_xy.", 0.0, minimum=-MAX_INERTIA, maximum=MAX_INERTIA)
    xz: float = spec_field("number", "I_xz.", 0.0, minimum=-MAX_INERTIA, maximum=MAX_INERTIA)
    yz: float = spec_field("number", "I_yz.", 0.0, minimum=-MAX_INERTIA, maximum=MAX_INERTIA)


class MassProperties:
    """The rigid body's mass, first-moment vector and inertia tensor, however the spec wrote them:
    `first_moment` and `inertia` hold s_x and I_zz (what a planar chain uses), `first_moment_z`
    and `inertia_products` = (xx, yy, xy, xz, yz) the rest (docs/physics.md)."""

    @property
    def moment3(self) -> tuple:
        return (self.first_moment, self.first_moment_y, self.first_moment_z)

    @property
    def tensor(self) -> tuple:
        """The 3 x 3 inertia about the frame's origin; a number written alone is zz alone."""
        xx, yy, xy, xz, yz = self.inertia_products or (0.0,) * 5
        zz = self.inertia
        return ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))

    def scaled(self, k: float):
        """The same body with mass, first moment and inertia times k."""
        import dataclasses
        products = (tuple(k * v for v in self.inertia_products)
                    if self.inertia_products is not None else None)
        return dataclasses.replace(self, mass=self.mass * k, first_moment=self.first_moment * k,
                                   first_moment_y=self.first_moment_y * k,
                                   first_moment_z=self.first_moment_z * k,
                                   inertia=self.inertia * k, inertia_products=products)


_MOMENT_DOC = ("First moment: the vector s = m c [sx, sy, sz] in the body frame (kg m), or a "
               "number for [s, 0, 0].")
_INERTIA_DOC = ("Inertia about the body frame's origin (not the centre of mass), kg m^2: a mapping "
                "{xx, yy, zz, xy, xz, yz}, or a number for zz alone (planar chains only).")


@dataclass(frozen=True)
class RigidBody(MassProperties):
    """Rigid body with its frame at its inboard end, x along the body."""
    name: str = spec_field("identifier", "Body name; becomes part of emitted C identifiers.")
    length: float = spec_field("number", "Length l (m); the next body attaches at (l, 0).",
                               minimum=0.0, maximum=MAX_LENGTH)
    mass: float = spec_field("number", "Mass m (kg).", minimum=0.0, maximum=MAX_MASS)
    first_moment: float = spec_field("moment", _MOMENT_DOC, 0.0,
                                     minimum=-MAX_FIRST_MOMENT, maximum=MAX_FIRST_MOMENT)
    first_moment_y: float = spec_field("number", "First moment c_y across the body (kg m), with "
                                       "a number first_moment.", 0.0,
                                       minimum=-MAX_FIRST_MOMENT, maximum=MAX_FIRST_MOMENT)
    inertia: float = spec_field("inertia", _INERTIA_DOC, 0.0, minimum=0.0, maximum=MAX_INERTIA)
    offset: Optional[tuple] = spec_field(
        "vec23", "Where the next body's frame sits, [ox, oy] or [ox, oy, oz] in this body's frame "
        "(m); default [length, 0, 0].", None, minimum=-MAX_LENGTH, maximum=MAX_LENGTH)
    rotation: Optional[tuple] = spec_field(
        "vec3", "The next frame's rotation [roll, pitch, yaw] (rad): R Rz(yaw) Ry(pitch) Rx(roll), "
        "URDF's origin rpy; default none.", None, minimum=-1e3, maximum=1e3)
    first_moment_z: float = field(default=0.0, metadata=dict(kind="internal"))
    inertia_products: Optional[tuple] = field(default=None, metadata=dict(kind="internal"))

    @property
    def attachment(self) -> tuple:
        """(ox, oy): the planar chain's attachment."""
        return tuple(self.offset[:2]) if self.offset is not None else (self.length, 0.0)

    @property
    def attachment3(self) -> tuple:
        if self.offset is None:
            return (self.length, 0.0, 0.0)
        return tuple(self.offset) + (0.0,) * (3 - len(self.offset))

    @property
    def rotation3(self) -> tuple:
        return tuple(self.rotation) if self.rotation is not None else (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class FlexibleBody:
    """Uniform flexible beam; the next body's frame sits at its deflected, rotated tip."""
    name: str = spec_field("identifier", "Body name; becomes part of emitted C identifiers.")
    length: float = spec_field("number", "Beam length L (m).", minimum=MIN_BEAM_LENGTH,
                               maximum=MAX_LENGTH)
    mass: float = spec_field("number", "Beam mass m (kg); rhoA = m / L.", minimum=MIN_BEAM_MASS,
                             maximum=MAX_MASS)
    flexible: Flexible = spec_field("entity", "Beam stiffness and modes (bending in the body's "
                                    "x-y plane, deflection along y).", entity=Flexible)
    bending_z: Optional[Bending] = spec_field(
        "entity", "Optional bending in the x-z plane (deflection along z).", None, entity=Bending)
    torsion: Optional[Torsion] = spec_field("entity", "Optional twist about the beam's axis.",
                                            None, entity=Torsion)
    foreshortening: bool = spec_field(
        "boolean", "Shorten the beam's axis by its bending (u = -1/2 int v'^2 + w'^2): the geometric "
        "stiffness of a spinning or axially loaded beam.", False)

    @property
    def families(self) -> tuple:
        """(family, EI or GJ, modes, shape) per deformation family, in coordinate order."""
        out = [("y", self.flexible.EI, self.flexible.modes, self.flexible.shape)]
        if self.bending_z is not None:
            out.append(("z", self.bending_z.EI, self.bending_z.modes, self.bending_z.shape))
        if self.torsion is not None:
            out.append(("t", self.torsion.GJ, self.torsion.modes, self.torsion.shape))
        return tuple(out)

    @property
    def modes(self) -> int:
        """Elastic coordinates of the beam, every family."""
        return sum(f[2] for f in self.families)


@dataclass(frozen=True)
class Payload(MassProperties):
    """Rigid payload clamped to the last body's outboard end (its frame is the last frame)."""
    mass: float = spec_field("number", "Mass (kg).", 0.0, minimum=0.0, maximum=MAX_MASS)
    first_moment: float = spec_field("moment", _MOMENT_DOC, 0.0,
                                     minimum=-MAX_FIRST_MOMENT, maximum=MAX_FIRST_MOMENT)
    first_moment_y: float = spec_field("number", "First moment c_y (kg m), with a number "
                                       "first_moment.", 0.0,
                                       minimum=-MAX_FIRST_MOMENT, maximum=MAX_FIRST_MOMENT)
    inertia: float = spec_field("inertia", _INERTIA_DOC, 0.0, minimum=0.0, maximum=MAX_INERTIA)
    first_moment_z: float = field(default=0.0, metadata=dict(kind="internal"))
    inertia_products: Optional[tuple] = field(default=None, metadata=dict(kind="internal"))


@dataclass(frozen=True)
class EndEffector:
    """The controlled point: the payload frame's origin moved by `offset`."""
    offset: tuple = spec_field("vec23", "[ex, ey] or [ex, ey, ez] in the payload frame (m).",
                               (0.0, 0.0), minimum=-MAX_LENGTH, maximum=MAX_LENGTH)

    @property
    def offset3(self) -> tuple:
        return tuple(self.offset) + (0.0,) * (3 - len(self.offset))


Body = Union[RigidBody, FlexibleBody]
ChainEntry = Union[Joint, RigidBody, FlexibleBody]


@dataclass(frozen=True)
class Spec:
    """A serial arm: joints and bodies from the base outwards, then a payload."""
    name: str = spec_field("identifier", "Arm name; prefixes every emitted C identifier.")
    chain: tuple = spec_field("chain", "Joints and bodies in order from the base.")
    payload: Payload = spec_field("entity", "Payload at the last frame.", Payload(),
                                  entity=Payload)
    end_effector: EndEffector = spec_field("entity", "End-effector point.", EndEffector(),
                                           entity=EndEffector)
    gravity: tuple = spec_field("vec23", "Gravity [gx, gy] or [gx, gy, gz] in the base frame "
                                "(m/s^2).", (0.0, 0.0), minimum=-1e3, maximum=1e3)
    runtime: Optional[tuple] = spec_field(
        "names", "Values that stay parameters of the emitted code instead of constants, by key "
        "path: payload.mass, payload.first_moment, payload.inertia (payload: all three), a body's "
        "NAME.mass, NAME.first_moment, NAME.inertia, a beam's NAME.mass, NAME.EI, "
        "NAME.bending_z.EI, NAME.GJ, NAME.damping_ratio; [] folds every value. Default: the "
        "payload's values.", None)
    task: Optional[tuple] = spec_field(
        "names", "The controlled task coordinates, at most one per joint: a subset of [x, y, phi] "
        "on a planar arm, of [x, y, z, rx, ry, rz] on a spatial one (r: the rotation vector of the "
        "orientation). Default: (x, y, phi) from three joints on (the position for two, phi for "
        "one); a spatial arm's full pose from six joints on, else its position.", None)
    source: str = field(default="<string>", metadata=dict(kind="internal"))
    sha256: str = field(default="", metadata=dict(kind="internal"))
    # plausibility warnings (plausibility.py), each "file:line: warning: key: message"
    warnings: tuple = field(default=(), metadata=dict(kind="internal"))

    @property
    def joints(self) -> tuple:
        return tuple(e for e in self.chain if isinstance(e, Joint))

    @property
    def bodies(self) -> tuple:
        return tuple(e for e in self.chain if not isinstance(e, Joint))

    @property
    def beams(self) -> tuple:
        return tuple(e for e in self.chain if isinstance(e, FlexibleBody))

    @property
    def has_gravity(self) -> bool:
        return any(g != 0.0 for g in self.gravity)

    @property
    def gravity3(self) -> tuple:
        return tuple(self.gravity) + (0.0,) * (3 - len(self.gravity))

    @property
    def is_planar(self) -> bool:
        """True when the chain is the planar arm of docs/physics.md: every joint about +z, nothing
        out of the x-y plane, no rotated frames, no out-of-plane bending or torsion
        (foreshortening lives in the plane: a planar beam may have it). Such a chain keeps the
        planar model (task (x, y, phi), five rigid-robot parameters per joint); every other is
        spatial."""
        for e in self.chain:
            if isinstance(e, Joint) and e.unit_axis != PLANAR_AXIS:
                return False
            if isinstance(e, RigidBody) and (e.attachment3[2] != 0.0 or e.first_moment_z != 0.0
                                             or any(e.rotation3)):
                return False
            if isinstance(e, FlexibleBody) and (e.bending_z is not None or e.torsion is not None):
                return False
        return (self.payload.first_moment_z == 0.0 and self.gravity3[2] == 0.0
                and self.end_effector.offset3[2] == 0.0)
