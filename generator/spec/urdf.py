"""URDF import (CONVENTIONS 7, docs/commands/import-urdf.md): a serial chain of a URDF robot, from
a base link to a tip link, as spec YAML text.

* The spec's base frame is the base link's frame, its end effector the tip link's frame
  (position and orientation): the last rigid body's offset and rotation put the payload frame on
  it; the payload is massless and the end-effector offset 0.
* Revolute and continuous joints on the path become spec joints (rotor inertia 0, URDF has none);
  a prismatic, floating or planar joint on the path is refused.
* Everything rigidly attached to the moving link between two consecutive joints (fixed joints on
  the path and fixed side branches) is ONE rigid body in that link's frame; links hanging off by
  a movable joint are merged with that joint at 0, with a warning; a link without <inertial> is
  massless. The links before the first joint are the fixed base: a massless body carries the
  first joint's placement.
* `--flexible LINK:...` turns a moving link into a uniform beam along the link axis (x, y or z,
  sign included) that carries the largest component of the offset to the next joint (or to the
  tip): a massless body turns the frame so the beam's x lies along it, the beam of that length
  follows, and a massless body turns back and adds the rest of the offset and the next joint's
  rotation. The beam replaces the link's own rigid inertia (its mass is kept unless mass= says
  otherwise); fixed attachments of the link stay rigid in the body before the beam.

`import_urdf(robot, ...)` is pure (a parsed URDF in, YAML text out); `load_urdf(path)` parses a file
with yourdfpy.
"""
from __future__ import annotations

import difflib
import math
import re
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from ..errors import FlexarmError, SpecError
from .loader import identifier_problem
from .types import MAX_JOINTS, MIN_BEAM_LENGTH, SHAPES
from .urdf_xml import UrdfFileError, read_urdf, shown

MOVABLE = ("revolute", "continuous")
REFUSED = ("prismatic", "floating", "planar")
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)

# --flexible keys: key -> (kind, meaning) (docs/commands/import-urdf.md lists them)
FLEXIBLE_KEYS = {
    "EI": ("number", "bending stiffness in the beam's x-y plane (N m^2), required"),
    "modes": ("integer", "assumed modes per bending family (default 2)"),
    "shape": ("shape", "shape family of every family: " + ", ".join(SHAPES) + " (default clamped_mass)"),
    "damping_ratio": ("number", "modal damping ratio (default 0)"),
    "EIz": ("number", "bending stiffness in the x-z plane (N m^2): adds bending_z"),
    "GJ": ("number", "torsional stiffness (N m^2): adds torsion, with polar_inertia"),
    "polar_inertia": ("number", "rhoJ_p, mass moment of inertia per unit length about the beam (kg m)"),
    "torsion_modes": ("integer", "torsion modes (default 1)"),
    "foreshortening": ("boolean", "true or false (default false)"),
    "mass": ("number", "beam mass (kg); default the URDF link's mass"),
}


class UrdfImportError(SpecError):
    """A URDF the importer cannot take, or an import option that does not fit it (exit 2): one
    message, or the list of every problem of the file."""

    def __init__(self, message):
        # URDF names go into these messages: shown() keeps their line breaks and escapes inert
        super().__init__([shown(m) for m in ([message] if isinstance(message, str) else message)])


# -- a small model of the parsed URDF ----------------------------------------------------------


@dataclass(frozen=True)
class UrdfInertial:
    mass: float
    com: tuple                 # xyz of the inertial origin in the link frame
    rotation: np.ndarray       # 3 x 3 of the inertial origin's rpy
    inertia: np.ndarray        # 3 x 3 about the centre of mass, in the inertial frame


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray         # 4 x 4: parent link frame -> joint frame (before its motion)
    axis: tuple
    lower: float | None = None
    upper: float | None = None
    effort: float | None = None
    velocity: float | None = None
    mimic: str | None = None   # the joint this one mimics, if any


@dataclass
class UrdfRobot:
    name: str
    links: dict                # name -> UrdfInertial or None, in file order
    joints: list               # UrdfJoint, in file order
    source: str = "robot.urdf"

    def __post_init__(self):
        self.parent_joint = {j.child: j for j in self.joints}
        self.child_joints = {name: [] for name in self.links}
        for j in self.joints:
            self.child_joints.setdefault(j.parent, []).append(j)


def robot_from_yourdfpy(urdf, source: str) -> UrdfRobot:
    """The UrdfRobot of a yourdfpy.URDF (its `robot` dataclasses)."""
    robot = urdf.robot
    links = {}
    for link in robot.links:
        inertial = link.inertial
        if inertial is None or inertial.mass is None:
            links[link.name] = None
            continue
        origin = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, dtype=float)
        inertia = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia,
                                                                              dtype=float)
        links[link.name] = UrdfInertial(float(inertial.mass), tuple(origin[:3, 3]), origin[:3, :3],
                                        inertia)
    joints = []
    for j in robot.joints:
        limit = j.limit
        joints.append(UrdfJoint(
            name=j.name, type=j.type, parent=j.parent, child=j.child,
            origin=np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float),
            axis=tuple(float(a) for a in (j.axis if j.axis is not None else (1.0, 0.0, 0.0))),
            lower=None if limit is None else limit.lower,
            upper=None if limit is None else limit.upper,
            effort=None if limit is None else limit.effort,
            mimic=None if getattr(j, "mimic", None) is None else j.mimic.joint,
            velocity=None if limit is None else limit.velocity))
    return UrdfRobot(robot.name or "robot", links, joints, source)


def load_urdf(path) -> UrdfRobot:
    """Parse a URDF file: read safely and checked as a robot tree (flexarm.spec.urdf_xml), then
    its values through yourdfpy (no meshes); UrdfImportError with every problem otherwise."""
    import io
    import logging

    import yourdfpy

    path = Path(path)
    if not path.is_file():
        raise UrdfImportError(f"{path}: no such file" if not path.exists()
                              else f"{path}: not a file")
    try:
        data, _ = read_urdf(path, shown(path.name))
    except UrdfFileError as exc:
        raise UrdfImportError(exc.problems) from None
    except OSError as exc:
        raise UrdfImportError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    logger = logging.getLogger("yourdfpy.urdf")
    saved, logger.disabled = logger.disabled, True    # it logs parse errors before recovering
    try:
        urdf = yourdfpy.URDF.load(io.BytesIO(data), build_scene_graph=False, load_meshes=False,
                                  build_collision_scene_graph=False, load_collision_meshes=False)
    except Exception as exc:          # a shape of element the tree check does not look at
        raise UrdfImportError(f"{path}: not a URDF file yourdfpy can read "
                              f"({type(exc).__name__}: {shown(exc)})") from None
    finally:
        logger.disabled = saved
    return robot_from_yourdfpy(urdf, path.name)


# -- the --flexible option ---------------------------------------------------------------------


@dataclass(frozen=True)
class FlexibleOption:
    link: str
    values: dict = field(default_factory=dict)
    text: str = ""


def parse_flexible(text: str) -> FlexibleOption:
    """LINK:key=value,key=value,... (FLEXIBLE_KEYS); UrdfImportError naming what is wrong."""
    where = f"--flexible {text!r}"
    link, colon, rest = text.partition(":")
    link = link.strip()
    if not colon or not link:
        raise UrdfImportError(f"{where}: expected LINK:key=value,... (e.g. "
                              "upper_arm_link:EI=4e4,modes=2)")
    values = {}
    for item in rest.split(","):
        key, eq, value = (s.strip() for s in item.partition("="))
        if not eq or not key or not value:
            raise UrdfImportError(f"{where}: expected key=value, got {item.strip()!r} "
                                  f"(keys: {', '.join(FLEXIBLE_KEYS)})")
        if key not in FLEXIBLE_KEYS:
            hint = difflib.get_close_matches(key, list(FLEXIBLE_KEYS), n=1)
            extra = f"did you mean '{hint[0]}'? " if hint else ""
            raise UrdfImportError(f"{where}: unknown key {key!r}: {extra}valid keys: "
                                  + ", ".join(FLEXIBLE_KEYS))
        if key in values:
            raise UrdfImportError(f"{where}: key {key!r} given twice")
        values[key] = _flexible_value(where, key, value)
    if "EI" not in values:
        raise UrdfImportError(f"{where}: EI is required (the bending stiffness, N m^2)")
    if ("GJ" in values) != ("polar_inertia" in values):
        raise UrdfImportError(f"{where}: torsion needs both GJ and polar_inertia")
    if "torsion_modes" in values and "GJ" not in values:
        raise UrdfImportError(f"{where}: torsion_modes without GJ and polar_inertia")
    return FlexibleOption(link, values, text)


def _flexible_value(where, key, value):
    kind = FLEXIBLE_KEYS[key][0]
    if kind == "shape":
        if value not in SHAPES:
            raise UrdfImportError(f"{where}: shape {value!r}: pick one of {', '.join(SHAPES)}")
        return value
    if kind == "boolean":
        if value.lower() not in ("true", "false"):
            raise UrdfImportError(f"{where}: {key} must be true or false, got {value!r}")
        return value.lower() == "true"
    try:
        number = int(value) if kind == "integer" else float(value)
    except ValueError:
        raise UrdfImportError(f"{where}: {key} must be {'an integer' if kind == 'integer' else 'a number'}, "
                              f"got {value!r}") from None
    if not math.isfinite(number) or number < 0 or (number == 0 and key != "damping_ratio"):
        raise UrdfImportError(f"{where}: {key} must be a positive number, got {value!r}")
    return number


# -- geometry ------------------------------------------------------------------------------


def _rpy_matrix(rpy):
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y),
                              math.sin(y))
    return (np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
            @ np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
            @ np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]]))


def matrix_rpy(R) -> tuple:
    """[roll, pitch, yaw] with Rz(yaw) Ry(pitch) Rx(roll) = R, accurate to rounding even near
    pitch = +-pi/2: the yaw from the first column, then roll and pitch from Rz(yaw)^T R, whose
    well-scaled entries absorb an inaccurate yaw into the roll."""
    R = np.asarray(R, dtype=float)
    yaw = math.atan2(R[1, 0], R[0, 0]) if math.hypot(R[1, 0], R[0, 0]) > 1e-300 else 0.0
    c, s = math.cos(yaw), math.sin(yaw)
    M = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ R    # Ry(pitch) Rx(roll)
    roll = math.atan2(-M[1, 2], M[1, 1])
    pitch = math.atan2(-M[2, 0], math.hypot(M[0, 0], M[1, 0]) if M[0, 0] >= 0 else M[0, 0])
    best = (_clean(roll), _clean(pitch), _clean(yaw))
    # the same rotation as (roll + pi, pi - pitch, yaw + pi): taken when it turns less about x and z
    # (a pitch beyond pi/2, e.g. a turn back from a beam composed with a joint's pitch)
    other = (_wrap(roll - math.pi), _wrap(math.pi - pitch), _wrap(yaw - math.pi))
    if abs(other[0]) + abs(other[2]) < abs(best[0]) + abs(best[2]):
        error = np.abs(_rpy_matrix(best) - R).max()
        if np.abs(_rpy_matrix(other) - R).max() <= max(error, 4e-16):
            return other
    return best


def _wrap(x):
    """x in (-pi, pi], exactly 0 for an exact multiple of math.pi."""
    if x > math.pi:
        x -= 2 * math.pi
    elif x <= -math.pi:
        x += 2 * math.pi
    return _clean(x)


def _clean(x):
    return float(x) + 0.0      # no -0.0 in the output


def _transform(R=None, p=None):
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if p is not None:
        T[:3, 3] = p
    return T


@dataclass
class _Mass:
    """Mass, first moment and inertia about a frame's origin, in that frame."""
    m: float = 0.0
    s: np.ndarray = field(default_factory=lambda: np.zeros(3))
    I: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def add(self, inertial: UrdfInertial, T: np.ndarray):
        """Add a link's inertial, the link frame placed at T in this frame."""
        if inertial is None or inertial.mass == 0.0:
            return
        m = inertial.mass
        R = T[:3, :3] @ inertial.rotation
        c = T[:3, :3] @ np.array(inertial.com) + T[:3, 3]
        self.m += m
        self.s = self.s + m * c
        self.I = self.I + R @ inertial.inertia @ R.T + m * (c @ c * np.eye(3) - np.outer(c, c))


# -- names ---------------------------------------------------------------------------------


class _Names:
    """Safe, unique (case-insensitively, as the loader compares them) C identifiers; every URDF
    name written otherwise is kept in `renamed` (kind, URDF name, spec name) to be said."""

    def __init__(self):
        self.seen = set()
        self.renamed = []

    def __call__(self, text: str, kind: str = "link") -> str:
        name = re.sub(r"[^A-Za-z0-9_]", "_", text) or "x"
        if name[0].isdigit():
            name = "n" + name
        if name.startswith("__") or (name.startswith("_") and name[1:2].isupper()):
            name = "x" + name
        if identifier_problem(name):
            name = name + "_"
        base, k = name, 2
        while name.upper() in self.seen:
            name, k = f"{base}_{k}", k + 1
        self.seen.add(name.upper())
        if name != text:
            self.renamed.append((kind, text, name))
        return name


# -- the import ----------------------------------------------------------------------------


@dataclass
class ImportResult:
    text: str                  # the spec YAML
    warnings: list             # lines for stderr
    merged: dict               # moving link -> names of the links merged into its body
    joints: list               # URDF names of the spec's joints, in order


def _did_you_mean(kind, name, choices, source):
    hint = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.5)
    extra = f"did you mean '{shown(hint[0])}'? " if hint else ""
    listed = ", ".join(shown(c) for c in choices[:20]) + (f", ... ({len(choices)} links)"
                                                          if len(choices) > 20 else "")
    return UrdfImportError(f"{kind}: no link '{shown(name)}' in {source}: {extra}links: {listed}")


def import_urdf(robot: UrdfRobot, tip: str, base: str | None = None, flexible=(),
                gravity=DEFAULT_GRAVITY, name: str | None = None, command: str | None = None
                ) -> ImportResult:
    """The spec YAML of the chain base -> tip of `robot` (module docstring)."""
    links = list(robot.links)
    if tip not in robot.links:
        raise _did_you_mean("--tip", tip, links, robot.source)
    if base is not None and base not in robot.links:
        raise _did_you_mean("--base", base, links, robot.source)
    # the path, tip up to the base (or the root)
    path, link = [], tip
    while link != base and link in robot.parent_joint:
        j = robot.parent_joint[link]
        path.append(j)
        link = j.parent         # load_urdf checked the tree: no cycle
    if base is None:
        base = link
    elif link != base:
        raise UrdfImportError(f"--tip {tip} is not downstream of --base {base} in {robot.source}: "
                              f"the links from {tip} up to its root are "
                              + ", ".join([tip] + [j.parent for j in path]))
    path.reverse()
    if tip == base:
        raise UrdfImportError(f"--tip {tip} is the base: give a tip link downstream of it")
    for j in path:
        if j.type in REFUSED:
            raise UrdfImportError(f"{robot.source}: joint '{j.name}' on the path from {base} to "
                                  f"{tip} is {j.type}: flexarm arms have revolute joints only "
                                  "(revolute or continuous); pick a --base or --tip that leaves "
                                  "it out")
    moving = [k for k, j in enumerate(path) if j.type in MOVABLE]
    if not moving:
        raise UrdfImportError(f"{robot.source}: no revolute or continuous joint between {base} "
                              f"and {tip}: the path has only fixed joints")
    if len(moving) > MAX_JOINTS:
        raise UrdfImportError(f"{robot.source}: the chain from {base} to {tip} has {len(moving)} "
                              f"revolute or continuous joints; a spec has at most {MAX_JOINTS}: "
                              "pick a --base or --tip closer together")
    path_links = [path[k].child for k in moving]
    options = {}
    for option in flexible:
        if option.link not in path_links:
            hint = difflib.get_close_matches(option.link, path_links, n=1, cutoff=0.5)
            extra = f"did you mean '{hint[0]}'? " if hint else ""
            raise UrdfImportError(f"--flexible {option.text!r}: '{option.link}' is not a moving link "
                                  f"of the chain from {base} to {tip}: {extra}moving links: "
                                  + ", ".join(path_links))
        if option.link in options:
            raise UrdfImportError(f"--flexible: link '{option.link}' given twice")
        options[option.link] = option

    on_path = {j.name for j in path}
    warnings, merged = [], {}
    for j in path:
        if j.mimic is not None and j.type in MOVABLE:
            warnings.append(f"{robot.source}: warning: joint '{j.name}' mimics '{j.mimic}' in the "
                            "URDF: imported as an independent joint (a spec has no coupled joints)")
    names = _Names()
    spec_name = names(name if name is not None else robot.name, "robot")
    entries = []        # (kind, dict, comment)

    # the fixed base: base -> the first joint's frame
    T0 = _chain_transform(path[:moving[0]]) @ path[moving[0]].origin
    if not np.allclose(T0, np.eye(4), rtol=0.0, atol=0.0):
        entries.append(("body", _rigid(names(base), _Mass(), T0),
                        f"the fixed base {base}" + (f" through {', '.join(j.child for j in path[:moving[0]])}"
                                                     if moving[0] else "") + " (massless: it does not move)"))
    for n, k in enumerate(moving):
        j = path[k]
        entries.append(("joint", _joint(names(j.name, "joint"), j), None))
        stop = moving[n + 1] if n + 1 < len(moving) else len(path)
        segment = path[k + 1:stop]             # the fixed joints to the next moving one (or the tip)
        T_next = _chain_transform(segment)
        if n + 1 < len(moving):
            T_next = T_next @ path[stop].origin
        cluster = _cluster(robot, j.child, on_path, warnings)
        merged[j.child] = [link for link, _ in cluster[1:]]
        option = options.get(j.child)
        if option is None:
            mass = _Mass()
            for link, T in cluster:
                mass.add(robot.links[link], T)
            entries.append(("body", _rigid(names(j.child), mass, T_next), _merged_note(j.child, cluster)))
        else:
            entries += _beam(robot, names, j.child, cluster, T_next, option)
    warnings += [f"{robot.source}: {kind} '{urdf}' is named {spec} in the spec (spec names are C "
                 "identifiers, unique without regard to case)" for kind, urdf, spec in names.renamed
                 if not (kind == "robot" and name is not None)]
    warnings = [shown(w) for w in warnings]      # URDF names in them: printed and in comments
    if command is None:
        command = f"flexarm import-urdf {robot.source} --tip {tip}"
    data = {"name": spec_name, "chain": [{kind: body} for kind, body, _ in entries],
            "payload": {"mass": 0.0}, "end_effector": {"offset": [0.0, 0.0, 0.0]},
            "gravity": [float(g) for g in gravity]}
    header = _header(robot, base, tip, command, merged, warnings, set(options))
    text = spec_text(data, header, [comment for _, _, comment in entries])
    return ImportResult(text, warnings, merged, [path[k].name for k in moving])


def _chain_transform(joints):
    T = np.eye(4)
    for j in joints:
        T = T @ j.origin
    return T


def _cluster(robot, anchor, on_path, warnings):
    """[(link, T)]: the anchor link and everything attached to it but the path's next joint: fixed
    joints as they are, movable ones at 0 (warned). Below the tip (the last segment) every joint
    is off the path."""
    out = [(anchor, np.eye(4))]
    stack = deque([(anchor, np.eye(4), None)])
    while stack:
        link, T, locked = stack.popleft()
        for j in robot.child_joints.get(link, []):
            if j.name in on_path and j.type in MOVABLE:
                continue                        # the next moving joint of the chain
            if j.name in on_path:
                pass                            # a fixed joint on the path
            elif j.type != "fixed" and locked is None:
                warnings.append(f"{robot.source}: warning: joint '{j.name}' ({j.type}) hangs off "
                                f"the chain at link '{link}': '{j.child}' and what hangs from it "
                                f"are merged into '{anchor}' with the joint at 0")
            T_child = T @ j.origin
            out.append((j.child, T_child))
            stack.append((j.child, T_child, locked if locked is not None
                          else (j.name if j.type != "fixed" and j.name not in on_path else None)))
    return out


def _merged_note(anchor, cluster):
    if len(cluster) == 1:
        return f"link {anchor}"
    return f"link {anchor}, merged with " + ", ".join(link for link, _ in cluster[1:])


def _joint(name, j: UrdfJoint) -> dict:
    out = {"name": name, "axis": [float(a) for a in j.axis], "rotor_inertia": 0.0}
    if j.type == "revolute":
        if j.lower is not None:
            out["lower_limit"] = float(j.lower)
        if j.upper is not None:
            out["upper_limit"] = float(j.upper)
    if j.effort is not None and j.effort > 0:
        out["torque_limit"] = float(j.effort)
    if j.velocity is not None and j.velocity > 0:
        out["velocity_limit"] = float(j.velocity)
    return out


ROUNDING = 1e-14   # m or rad: an offset or angle below it is the rounding of a turn, written 0


def _snap(x):
    return 0.0 if abs(x) < ROUNDING else _clean(x)


def _rigid(name, mass: _Mass, T) -> dict:
    offset = [_snap(v) for v in T[:3, 3]]
    out = {"name": name, "length": math.sqrt(sum(v * v for v in offset)), "mass": float(mass.m),
           "first_moment": [float(v) for v in mass.s]}
    I = mass.I
    out["inertia"] = {"xx": I[0, 0], "yy": I[1, 1], "zz": I[2, 2], "xy": I[0, 1], "xz": I[0, 2],
                      "yz": I[1, 2]}
    out["offset"] = offset
    rotation = [_snap(v) for v in matrix_rpy(T[:3, :3])]
    if any(rotation):
        out["rotation"] = rotation
    return out


# the beam's turn [roll, pitch, yaw] per link axis (index, sign): its x onto that axis
_AXIS_RPY = {(0, +1): (0.0, 0.0, 0.0), (0, -1): (0.0, 0.0, math.pi), (1, +1): (0.0, 0.0, math.pi / 2),
             (1, -1): (0.0, 0.0, -math.pi / 2), (2, +1): (0.0, -math.pi / 2, 0.0),
             (2, -1): (0.0, math.pi / 2, 0.0)}
_AXIS_NAMES = {(0, +1): "+x", (0, -1): "-x", (1, +1): "+y", (1, -1): "-y", (2, +1): "+z",
               (2, -1): "-z"}


def _beam(robot, names, link, cluster, T_next, option):
    """Bodies of a flexible link: a massless (or fixed-attachment) body turning the frame, the
    beam, a massless body turning back with the rest of the offset (module docstring)."""
    d = T_next[:3, 3]
    axis = int(np.argmax(np.abs(d)))
    sign = 1 if d[axis] >= 0 else -1
    L = abs(float(d[axis]))
    where = f"--flexible {option.text!r}"
    if L < MIN_BEAM_LENGTH:
        raise UrdfImportError(f"{where}: the next joint of link '{link}' is at its origin "
                              f"(offset {[float(v) for v in d]}): there is no length for a beam")
    key = (axis, sign)
    R_turn = _rpy_matrix(_AXIS_RPY[key])      # what the spec's rotation makes of the rpy written
    values = option.values
    inertial = robot.links[link]
    beam_mass = values.get("mass", inertial.mass if inertial is not None else 0.0)
    if not beam_mass > 0:
        raise UrdfImportError(f"{where}: link '{link}' has no mass in {robot.source}: give the "
                              "beam's as mass=...")
    attached = _Mass()
    for other, T in cluster[1:]:
        attached.add(robot.links[other], T)
    out = []
    root_name, beam_name, tip_name = names(link + "_root"), names(link), names(link + "_tip")
    root = _rigid(root_name, attached, _transform(R_turn))
    root["rotation"] = list(_AXIS_RPY[key])
    attached_note = (f", carrying the rigid {', '.join(l for l, _ in cluster[1:])}"
                     if len(cluster) > 1 else "")
    out.append(("body", root, f"turns {link}'s frame so the beam's x is its {_AXIS_NAMES[key]} "
                f"axis{attached_note}"))
    modes = values.get("modes", 2)
    shape = values.get("shape", "clamped_mass")
    flexible = {"EI": values["EI"], "modes": modes, "shape": shape}
    if "damping_ratio" in values:
        flexible["damping_ratio"] = values["damping_ratio"]
    beam = {"name": beam_name, "length": L, "mass": float(beam_mass), "flexible": flexible}
    if "EIz" in values:
        beam["bending_z"] = {"EI": values["EIz"], "modes": modes, "shape": shape}
    if "GJ" in values:
        beam["torsion"] = {"GJ": values["GJ"], "polar_inertia": values["polar_inertia"],
                           "modes": values.get("torsion_modes", 1), "shape": shape}
    if "foreshortening" in values:
        beam["foreshortening"] = values["foreshortening"]
    mass_note = ("its mass from the URDF" if "mass" not in values else "mass from --flexible")
    out.append(("body", beam, f"link {link} as a uniform beam along its {_AXIS_NAMES[key]} axis, "
                f"{mass_note}; the URDF's rigid inertia of {link} is replaced by the beam's"))
    T_tip = _transform(R_turn, L * R_turn[:, 0])           # the straight beam's tip in the link frame
    T_rest = np.linalg.solve(T_tip, T_next)
    tip = _rigid(tip_name, _Mass(), T_rest)
    out.append(("body", tip, "turns back from the beam's tip to the next frame"))
    return out


# -- YAML text -----------------------------------------------------------------------------


def _header(robot, base, tip, command, merged, warnings, beams) -> list:
    """The spec's top comment lines (without '# '): where it came from and what was merged."""
    lines = [f"Made by: {command}",
             f"from the URDF {robot.source} (robot '{robot.name}'): base frame {base}, end "
             f"effector the frame of {tip};",
             "revolute joints as spec joints (rotor inertia 0: URDF has none), the links rigidly "
             "attached to each",
             "moving link merged into one rigid body in its frame (mass, first moment, inertia "
             "about its origin):"]
    for link, others in merged.items():
        beam = " (a flexible beam; the rest rigid)" if link in beams else ""
        lines.append(f"  {link}{beam}: " + (", ".join(others) if others else "alone"))
    return lines + list(warnings)


def spec_text(data: dict, header: list, chain_comments: list) -> str:
    """The spec `data` as YAML written by PyYAML's emitter (every scalar quoted or escaped as
    YAML requires), with comment lines: `header` at the top and one per chain entry. The
    comments hold URDF names, so each goes through shown(): no line break or control character
    can leave the comment. The text is read back and compared with `data` before it is
    returned."""
    def dump(value, flow=None):
        for number in _floats(value):
            if not math.isfinite(number):
                raise UrdfImportError(f"a value of the import is not finite ({number}): "
                                      f"{shown(value)[:200]}")
        return yaml.safe_dump(value, default_flow_style=flow, sort_keys=False, width=1 << 30,
                              allow_unicode=False)

    data = _plain(data)
    lines = ["# " + shown(line) for line in header]
    lines.append(dump({"name": data["name"]}, flow=True).rstrip()[1:-1])
    lines.append("chain:")
    for entry, comment in zip(data["chain"], chain_comments):
        if comment:
            lines.append("  # " + shown(comment))
        (kind, body), = entry.items()
        if kind == "joint":        # one line a joint, as a person writes it
            lines.append(f"  - joint: {dump(body, flow=True).rstrip()}")
        else:
            lines.append("  - body:")
            lines += ["      " + line for line in dump(body).splitlines()]
    for key in ("payload", "end_effector", "gravity"):
        lines.append(dump({key: data[key]}, flow=True).rstrip()[1:-1])
    text = "\n".join(lines) + "\n"
    if yaml.safe_load(text) != data:                   # the emitter's promise, checked
        raise FlexarmError("the imported spec does not read back as the data it was written "
                           "from (a flexarm bug: please report it with the URDF)")
    return text


def _floats(value):
    if isinstance(value, dict):
        for v in value.values():
            yield from _floats(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _floats(v)
    elif isinstance(value, float):
        yield value


def _plain(value):
    """`value` as safe_load returns it: tuples as lists, numpy's floats as floats, no -0.0."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float) and not isinstance(value, bool):
        return float(value) + 0.0
    return value
