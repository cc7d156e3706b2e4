"""A URDF file read as XML, safely, and checked as a robot tree before anything is imported
(docs/commands/import-urdf.md, "What is refused").

URDFs are routinely downloaded from strangers, so nothing in the file is trusted:

* The XML is parsed with entities unresolved, no DTD loaded and no network; a document with a
  DTD (`<!DOCTYPE ...>`, where entities are declared) is refused, since no URDF needs one and
  entity tricks (external entities, billion laughs) live there. XInclude is never processed.
* The tree is checked as a tree: every link and joint named and named once, every joint of a
  known type with one parent and one child that are links of the file, one parent joint per
  link, one root, no cycle anywhere (side branches too). Each problem names the file, the
  element and its line, and every problem is reported at once.
* Every number the import uses (origins, axes, masses, inertias, limits) is finite and within
  the spec's bounds, so that nothing overflows downstream; every other number the parser reads
  must at least be a number.

All of it is O(size of the file). `urdf_problems` returns the messages; `read_urdf` raises them.
"""
from __future__ import annotations

import math
import re

from ..errors import capped
from .types import MAX_INERTIA, MAX_LENGTH, MAX_MASS, MAX_TORQUE

MAX_URDF_BYTES = 64 * 1024 * 1024     # a robot with meshes referenced, not inlined, is far smaller
MAX_PROBLEMS = 50                     # listed; the rest counted
MAX_ANGLE = 1e3                       # rad, as the spec's joint limits and the CLI's poses
MAX_RATE = 1e6                        # rad/s, as the spec's velocity_limit
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")

# the numbers the import uses: (element path below <link> or <joint>, attribute, count, bound, what)
# with bound (lo, hi); count 3 is an "x y z" triple
_USED = {
    "link": [("inertial/origin", "xyz", 3, (-MAX_LENGTH, MAX_LENGTH), "m"),
             ("inertial/origin", "rpy", 3, (-MAX_ANGLE, MAX_ANGLE), "rad"),
             ("inertial/mass", "value", 1, (0.0, MAX_MASS), "kg")]
    + [("inertial/inertia", key, 1, (-MAX_INERTIA, MAX_INERTIA), "kg m^2")
       for key in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")],
    "joint": [("origin", "xyz", 3, (-MAX_LENGTH, MAX_LENGTH), "m"),
              ("origin", "rpy", 3, (-MAX_ANGLE, MAX_ANGLE), "rad"),
              ("axis", "xyz", 3, (-1e6, 1e6), ""),
              ("limit", "lower", 1, (-MAX_ANGLE, MAX_ANGLE), "rad"),
              ("limit", "upper", 1, (-MAX_ANGLE, MAX_ANGLE), "rad"),
              ("limit", "effort", 1, (0.0, MAX_TORQUE), "N m"),
              ("limit", "velocity", 1, (0.0, MAX_RATE), "rad/s")],
}
# numbers the parser reads but the import does not use: they must parse, nothing more
_PARSED = {"origin": ("xyz", "rpy"), "box": ("size",), "cylinder": ("radius", "length"),
           "sphere": ("radius",), "mesh": ("scale",), "color": ("rgba",),
           "mimic": ("multiplier", "offset"), "dynamics": ("damping", "friction"),
           "calibration": ("rising", "falling"),
           "safety_controller": ("soft_lower_limit", "soft_upper_limit", "k_position",
                                 "k_velocity")}


class UrdfFileError(Exception):
    """The file's problems, each `file:line: element: message` (flexarm.spec.urdf wraps it)."""

    def __init__(self, problems):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


def shown(text) -> str:
    """`text` safe to print and to put in a YAML comment: printable ASCII only, everything else
    (line breaks, terminal escapes, non-ASCII) escaped as Python does."""
    text = str(text).encode("ascii", "backslashreplace").decode("ascii")
    return re.sub(r"[\x00-\x1f\x7f]", lambda m: f"\\x{ord(m.group()):02x}", text)


def read_urdf(path, source: str):
    """(the file's bytes, its root <robot> element), or UrdfFileError with every problem."""
    from lxml import etree

    with open(path, "rb") as f:
        data = f.read(MAX_URDF_BYTES + 1)
    if len(data) > MAX_URDF_BYTES:
        raise UrdfFileError([f"{source}: larger than {MAX_URDF_BYTES >> 20} MiB: not a URDF "
                             "flexarm reads (meshes belong in their own files)"])
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False,
                             dtd_validation=False, huge_tree=False, remove_comments=True)
    try:
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError as exc:
        raise UrdfFileError([f"{source}:{exc.lineno or 1}: not a URDF file: not well-formed "
                             f"XML ({shown(exc.msg)})"]) from None
    if root is None:
        raise UrdfFileError([f"{source}: not a URDF file (no <robot> element)"])
    tree = root.getroottree()
    if tree.docinfo.doctype or tree.docinfo.internalDTD is not None:
        raise UrdfFileError([f"{source}:1: <!DOCTYPE>: a URDF has no document type declaration; "
                             "entities and DTDs are refused"])
    if root.tag != "robot":
        raise UrdfFileError([f"{source}:{root.sourceline}: <{shown(root.tag)}>: not a URDF file "
                             "(the top element must be <robot>)"])
    problems = urdf_problems(root, source)
    if problems:
        raise UrdfFileError(problems)
    return data, root


def urdf_problems(root, source: str) -> list:
    """Every problem of the <robot> element `root` as a robot tree (module docstring)."""
    problems = _Problems(source)
    links = _named(root, "link", problems)
    joints = _named(root, "joint", problems)
    if not links:
        problems.add(root, "robot", "no <link>: a URDF robot has at least one")
    for kind, elements in (("link", links), ("joint", joints)):
        for element in elements.values():
            _check_numbers(element, kind, problems)
    parent_of = {}                  # child link -> the joint element whose child it is
    for name, joint in joints.items():
        where = f"joint {shown(name)!r}"
        kind = joint.get("type")
        if kind is None:
            problems.add(joint, where, f"no type: give one of {', '.join(JOINT_TYPES)}")
        elif kind not in JOINT_TYPES:
            problems.add(joint, where, f"type {shown(kind)!r} is not a URDF joint type: "
                         + ", ".join(JOINT_TYPES))
        ends = {}
        for role in ("parent", "child"):
            found = joint.findall(role)
            if len(found) != 1 or found[0].get("link") is None:
                problems.add(found[1] if len(found) > 1 else joint, where,
                             f"needs exactly one <{role} link=\"...\"/>, has "
                             f"{len(found) if found else 'none'}")
                continue
            link = found[0].get("link")
            if link not in links:
                problems.add(found[0], where, f"its {role} link {shown(link)!r} is not a <link> "
                             "of the robot")
                continue
            ends[role] = link
        if len(ends) < 2:
            continue
        if ends["parent"] == ends["child"]:
            problems.add(joint, where, f"joins link {shown(ends['child'])!r} to itself: a cycle")
            continue
        child = ends["child"]
        if child in parent_of:
            first = parent_of[child]
            problems.add(joint, where, f"link {shown(child)!r} already has a parent joint, "
                         f"{shown(first.get('name'))!r} (line {first.sourceline}): a URDF link "
                         "has one parent")
            continue
        parent_of[child] = joint
    if not problems.items:
        _check_tree(links, parent_of, problems)
    return problems.lines()


class _Problems:
    def __init__(self, source):
        self.source, self.items = source, []

    def add(self, element, where, message):
        self.items.append((element.sourceline or 0, f"{where}: {message}"))

    def lines(self) -> list:
        ordered = sorted(self.items, key=lambda item: item[0])
        return capped([f"{self.source}:{line}: {text}" for line, text in ordered], MAX_PROBLEMS)


def _named(root, tag, problems) -> dict:
    """{name: element} of the robot's <tag> children, in file order; each unnamed or
    twice-named one a problem (the first of a name is kept)."""
    out = {}
    for element in root.iterchildren(tag):
        name = element.get("name")
        if not name:
            problems.add(element, f"<{tag}>", "has no name")
        elif name in out:
            problems.add(element, f"{tag} {shown(name)!r}", f"is defined twice (first on line "
                         f"{out[name].sourceline}): {tag} names must be unique")
        else:
            out[name] = element
    return out


def _check_tree(links, parent_of, problems):
    """One root and no cycle: walking up from every link ends at the root (each link visited
    a bounded number of times, O(n) in all)."""
    roots = [name for name in links if name not in parent_of]
    state = {}                       # link -> "on the current walk" or "reaches a root"
    for start in links:
        walk, link = [], start
        while link not in state and link in parent_of:
            state[link] = "walking"
            walk.append(link)
            link = parent_of[link].find("parent").get("link")
        if state.get(link) == "walking":         # came back onto this walk: a cycle
            cycle = walk[walk.index(link):]
            joints = [parent_of[name] for name in cycle]
            problems.add(joints[0], f"joint {shown(joints[0].get('name'))!r}",
                         f"the joints form a cycle through the links {_first(cycle)} (joints "
                         f"{_first([j.get('name') for j in joints])}): a URDF is a tree")
        for name in walk:
            state[name] = "done"
    if len(roots) > 1:
        problems.add(links[roots[1]], f"link {shown(roots[1])!r}",
                     f"the robot has {len(roots)} root links ({_first(roots)}): every link but "
                     "one must be the child of a joint")
    elif not roots and not problems.items:
        problems.add(next(iter(links.values())), "robot", "no root link: every link is a "
                     "joint's child, so the joints form a cycle")


def _first(names, count=5) -> str:
    shown_names = ", ".join(repr(shown(n)) for n in names[:count])
    return shown_names + (f", ... ({len(names)} in all)" if len(names) > count else "")


def _check_numbers(element, kind, problems):
    """The numbers under a <link> or <joint> (module docstring)."""
    where = f"{kind} {shown(element.get('name'))!r}"
    used = set()
    for path, attribute, count, (lo, hi), unit in _USED[kind]:
        for node in element.findall(path):
            used.add((node, attribute))
            text = node.get(attribute)
            if text is None:
                continue
            values = _numbers(text)
            tag = f"{where}: <{node.tag} {attribute}=\"{shown(text)[:60]}\">"
            if values is None or len(values) != count:
                problems.add(node, tag, f"expected {_count(count)}")
            elif not all(math.isfinite(v) for v in values):
                problems.add(node, tag, "is not finite: every number of a URDF the import "
                             "uses must be")
            elif not all(lo <= v <= hi for v in values):
                problems.add(node, tag, f"is outside {lo:g} .. {hi:g}"
                             + (f" {unit}" if unit else "") + ": beyond any arm flexarm models")
    for node in element.iter():
        for attribute in _PARSED.get(node.tag, ()):
            text = node.get(attribute)
            if text is not None and (node, attribute) not in used and _numbers(text) is None:
                problems.add(node, f"{where}: <{node.tag} {attribute}=\"{shown(text)[:60]}\">",
                             "expected numbers")


def _count(count) -> str:
    return "a number" if count == 1 else f"{count} numbers separated by spaces"


def _numbers(text):
    """The whitespace-separated numbers of `text`, or None when one is not a number."""
    try:
        return [float(part) for part in text.split()]
    except ValueError:
        return None
