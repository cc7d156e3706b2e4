"""YAML spec -> Spec, collecting every problem with its file, line and key path.

PyYAML's composed node tree keeps line marks, so the loader walks nodes (never plain dicts)
and converts each scalar itself. All problems are gathered and raised once as a SpecError.
"""
from __future__ import annotations

import dataclasses
import difflib
import hashlib
import math
import re
from pathlib import Path

import yaml

from ..errors import SpecError
from .expressions import number_expression
from .types import MAX_POLYNOMIAL_MODES, FlexibleBody, Joint, Payload, RigidBody, Spec

IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
# C99/C11 keywords, and C++ keywords too: names reach the emitted C++ wrapper as well.
RESERVED_WORDS = frozenset("""
auto break case char const continue default do double else enum extern float for goto if
inline int long register restrict return short signed sizeof static struct switch typedef union
unsigned void volatile while _Alignas _Alignof _Atomic _Bool _Complex _Generic _Imaginary
_Noreturn _Static_assert _Thread_local alignas alignof and and_eq asm bitand bitor bool catch
char16_t char32_t char8_t class compl concept consteval constexpr constinit const_cast co_await
co_return co_yield decltype delete dynamic_cast explicit export false friend mutable namespace
new noexcept not not_eq nullptr operator or or_eq private protected public reinterpret_cast
requires static_assert static_cast template this thread_local throw true try typeid typename
using virtual wchar_t xor xor_eq NULL
""".split())
# A plain YAML 1.1 scalar such as 1e-3 (no dot) is resolved as a string by PyYAML.
FLOAT_TEXT = re.compile(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\Z")
PHYSICAL_TOLERANCE = 1e-12  # relative slack on I >= c^2/m, so an exact point mass passes


class _Problems:
    def __init__(self, source: str):
        self.source = source
        self.items: list[tuple[int, str]] = []

    def add(self, node, path: str, message: str):
        line = node.start_mark.line + 1 if node is not None else 0
        self.items.append((line, f"{self.source}:{line}: {path}: {message}" if path
                           else f"{self.source}:{line}: {message}"))

    def raise_if_any(self):
        if self.items:
            raise SpecError([m for _, m in sorted(self.items, key=lambda t: t[0])])


def read_file(path, what: str) -> str:
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SpecError([f"{path}: cannot read the {what}: {exc}"]) from None


def read_document(text: str, source: str, what: str):
    """(root node, reader, problems) of a YAML document; malformed or empty YAML is a SpecError."""
    problems = _Problems(source)
    loader = yaml.SafeLoader(text)
    try:
        root = loader.get_single_node()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else 0
        raise SpecError([f"{source}:{line}: malformed YAML: "
                         f"{getattr(exc, 'problem', None) or exc}"]) from None
    finally:
        loader.dispose()
    if root is None:
        raise SpecError([f"{source}:1: the {what} is empty"])
    return root, _Reader(loader, problems), problems


def load_spec(path) -> Spec:
    """Read and validate a spec file; raise SpecError naming file, line and key for each problem."""
    return load_spec_text(read_file(path, "spec"), str(path))


def load_spec_text(text: str, source: str = "<string>") -> Spec:
    """Validate spec text; `source` names it in messages."""
    root, reader, problems = read_document(text, source, "spec")
    spec = reader.entity(Spec, root, "")
    _check_semantics(reader, root, problems)  # on whatever parsed, so all problems show at once
    problems.raise_if_any()
    return dataclasses.replace(spec, source=source,
                               sha256=hashlib.sha256(text.encode("utf-8")).hexdigest())


class _Reader:
    """Turns nodes into dataclass instances by each field's schema metadata."""

    def __init__(self, loader, problems: _Problems):
        self.loader = loader
        self.problems = problems
        self.chain_nodes = []   # (entry, node, path) of each parsed entry, for semantic checks
        self.chain_keys = None  # the keys of the chain's entries, once a chain list was read
        self.lines = {}         # key path -> line, for checks made after loading

    def mapping(self, node, path):
        if not isinstance(node, yaml.MappingNode):
            self.problems.add(node, path or "(top level)", f"expected a mapping, got {_describe(node)}")
            return None
        items = {}
        for key_node, value_node in node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            if key is None:
                self.problems.add(key_node, path, "keys must be plain names")
            elif key in items:
                self.problems.add(key_node, _join(path, key), "duplicate key")
            else:
                items[key] = (key_node, value_node)
        return items

    def entity(self, cls, node, path, exclude=()):
        items = self.mapping(node, path)
        if items is None:
            return None
        fields = {f.name: f for f in dataclasses.fields(cls)
                  if f.metadata.get("kind") != "internal" and f.name not in exclude}
        for key, (key_node, _) in items.items():
            if key not in fields:
                self.problems.add(key_node, _join(path, key), _unknown(key, fields, cls.__name__))
        values, ok = {}, True
        for key, (key_node, _) in items.items():
            self.lines[_join(path, key)] = key_node.start_mark.line + 1
        for name, f in fields.items():
            if name not in items:
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                    self.problems.add(node, _join(path, name), "missing required key")
                    ok = False
                continue
            value = self.value(f, items[name][1], _join(path, name))
            if value is _BAD:
                ok = False
            else:
                values[name] = value
        return cls(**values) if ok else None

    def entity_quiet(self, cls, node):
        """Parse again without reporting (the problems were reported on the first pass)."""
        saved, self.problems = self.problems, _Problems("")
        try:
            return self.entity(cls, node, "")
        finally:
            self.problems = saved

    def value(self, f, node, path):
        meta = f.metadata
        kind = meta["kind"]
        if kind == "entity":
            result = self.entity(meta["entity"], node, path)
            return _BAD if result is None else result
        if kind == "chain":
            return self.chain(node, path)
        if kind == "vec2":
            if not isinstance(node, yaml.SequenceNode) or len(node.value) != 2:
                self.problems.add(node, path, f"expected a list of two numbers, got {_describe(node)}")
                return _BAD
            pair = [self.number(n, f"{path}[{i}]") for i, n in enumerate(node.value)]
            return _BAD if _BAD in pair else tuple(pair)
        if kind in ("vector", "names"):
            if not isinstance(node, yaml.SequenceNode):
                self.problems.add(node, path, f"expected a list, got {_describe(node)}")
                return _BAD
            if kind == "vector":
                items = [self.number(n, f"{path}[{i}]") for i, n in enumerate(node.value)]
            else:
                items = [self.scalar(n, f"{path}[{i}]", "a name") for i, n in enumerate(node.value)]
                for i, (n, v) in enumerate(zip(node.value, items)):
                    if v is not _BAD and not isinstance(v, str):
                        self.problems.add(n, f"{path}[{i}]", f"expected a name, got {n.value!r}")
                        items[i] = _BAD
            return _BAD if _BAD in items else tuple(items)
        if kind == "matrix":
            if not isinstance(node, yaml.SequenceNode):
                self.problems.add(node, path, "expected a list (the diagonal) or a list of rows, "
                                  f"got {_describe(node)}")
                return _BAD
            if all(isinstance(n, yaml.SequenceNode) for n in node.value) and node.value:
                rows = [tuple(self.number(x, f"{path}[{i}][{j}]") for j, x in enumerate(n.value))
                        for i, n in enumerate(node.value)]
                return _BAD if any(_BAD in r for r in rows) else tuple(rows)
            items = [self.number(n, f"{path}[{i}]") for i, n in enumerate(node.value)]
            return _BAD if _BAD in items else tuple(items)
        if kind in ("number", "integer"):
            number = self.number(node, path, integer=(kind == "integer"))
            if number is _BAD:
                return _BAD
            return number if self.bounds(meta, number, node, path) else _BAD
        text = self.scalar(node, path, "a string")
        if text is _BAD or not isinstance(text, str):
            if text is not _BAD:
                self.problems.add(node, path, f"expected a string, got {_describe(node)}")
            return _BAD
        if kind == "identifier":
            message = identifier_problem(text)
            if message:
                self.problems.add(node, path, message)
                return _BAD
        if meta.get("choices") and text not in meta["choices"]:
            hint = difflib.get_close_matches(text, meta["choices"], n=1)
            extra = f"did you mean '{hint[0]}'? " if hint else ""
            self.problems.add(node, path, f"unknown choice '{text}': {extra}pick one of: "
                              + ", ".join(meta["choices"]))
            return _BAD
        return text

    def scalar(self, node, path, expected):
        if not isinstance(node, yaml.ScalarNode):
            self.problems.add(node, path, f"expected {expected}, got {_describe(node)}")
            return _BAD
        return self.loader.construct_object(node)

    def number(self, node, path, integer=False):
        expected = "an integer" if integer else "a number"
        value = self.scalar(node, path, expected)
        if value is _BAD:
            return _BAD
        if isinstance(value, str) and node.style is None and not integer:
            # PyYAML reads 1e-3 (no dot) as text; angles may be written as 7*pi/16
            parsed = float(value) if FLOAT_TEXT.match(value) else number_expression(value)
            value = value if parsed is None else parsed
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (
                integer and not isinstance(value, int)):
            self.problems.add(node, path, f"expected {expected}, got {node.value!r}")
            return _BAD
        if not math.isfinite(value):
            self.problems.add(node, path, f"expected a finite number, got {node.value!r}")
            return _BAD
        return value if integer else float(value)

    def bounds(self, meta, value, node, path):
        checks = [("minimum", lambda b: value >= b, ">="), ("exclusive_minimum", lambda b: value > b, ">"),
                  ("maximum", lambda b: value <= b, "<="), ("exclusive_maximum", lambda b: value < b, "<")]
        for key, holds, sign in checks:
            bound = meta.get(key)
            if bound is not None and not holds(bound):
                what = "an integer" if meta["kind"] == "integer" else "a number"
                self.problems.add(node, path, f"expected {what} {sign} {bound:g}, got {node.value}")
                return False
        return True

    def chain(self, node, path):
        if not isinstance(node, yaml.SequenceNode):
            self.problems.add(node, path, f"expected a list of joint/body entries, got {_describe(node)}")
            return _BAD
        entries, ok = [], True
        self.chain_keys = []
        for i, item in enumerate(node.value):
            item_path = f"{path}[{i}]"
            items = self.mapping(item, item_path)
            if items is None:
                ok = False
                continue
            if len(items) != 1:
                self.problems.add(item, item_path, "each chain entry is one key, 'joint' or 'body', "
                                  f"got {', '.join(items) or 'none'}")
                ok = False
                continue
            (key, (key_node, value_node)), = items.items()
            self.chain_keys.append(key)
            entry = None
            if key == "joint":
                entry = self.entity(Joint, value_node, f"{item_path}.joint")
            elif key == "body":
                body_items = self.mapping(value_node, f"{item_path}.body")
                if body_items is None:
                    ok = False
                    continue
                cls = FlexibleBody if "flexible" in body_items else RigidBody
                entry = self.entity(cls, value_node, f"{item_path}.body")
            else:
                self.problems.add(key_node, f"{item_path}.{key}",
                                  _unknown(key, {"joint": 0, "body": 0}, "chain entry"))
            if entry is None:
                ok = False
            else:
                entries.append(entry)
                self.chain_nodes.append((entry, value_node, f"{item_path}.{key}"))
        return tuple(entries) if ok else _BAD


_BAD = object()


def identifier_problem(text: str):
    """Why `text` cannot be a C identifier in emitted code, or None."""
    if not IDENTIFIER.match(text):
        return f"'{text}' is not a safe C identifier: use letters, digits and '_', not starting with a digit"
    if text in RESERVED_WORDS:
        return f"'{text}' is a C/C++ keyword and cannot name anything in emitted code"
    if text.startswith("__") or (text.startswith("_") and text[1:2].isupper()):
        return f"'{text}' is reserved in C (a leading '__' or '_' + capital)"
    return None


def _check_semantics(reader: _Reader, root, problems: _Problems):
    """Checks across fields (physical bodies, a joint present, unique names), run on every entry
    that parsed even when others did not."""
    if reader.chain_keys is not None and "joint" not in reader.chain_keys:
        problems.add(_key_node(root, "chain"), "chain", "the chain has no joint: add at least one "
                     "'- joint: {name: j1}'")
    seen = {}
    for entry, node, path in reader.chain_nodes:
        folded = entry.name.upper()  # emitted macros are upper-case, so j2 and J2 would collide
        if folded in seen:
            problems.add(_key_node(node, "name"), f"{path}.name",
                         f"duplicate name '{entry.name}' (also {seen[folded]}; names are compared "
                         "case-insensitively since they become upper-case C macros)")
        else:
            seen[folded] = path
        if isinstance(entry, RigidBody):
            _check_physical(entry.mass, entry.first_moment, entry.first_moment_y, entry.inertia,
                            node, path, problems)
        if isinstance(entry, FlexibleBody) and entry.flexible.shape == "polynomial" \
                and entry.modes > MAX_POLYNOMIAL_MODES:
            problems.add(_key_node(_key_node(node, "flexible", value=True), "modes", value=True),
                         f"{path}.flexible.modes",
                         f"polynomial shapes allow at most {MAX_POLYNOMIAL_MODES} modes (monomials "
                         "beyond that are numerically dependent); use clamped_free or clamped_mass")
    payload_node = _key_node(root, "payload", value=True)
    if payload_node is not root:
        payload = reader.entity_quiet(Payload, payload_node)
        if payload is not None:
            _check_physical(payload.mass, payload.first_moment, payload.first_moment_y,
                            payload.inertia, payload_node, "payload", problems)


def _check_physical(m, cx, cy, inertia, node, path, problems):
    c2 = cx * cx + cy * cy
    if m == 0.0:
        if c2 > 0.0:
            problems.add(node, path, "unphysical rigid body: a first moment without mass")
    elif inertia < c2 / m * (1.0 - PHYSICAL_TOLERANCE):
        problems.add(node, path, f"unphysical rigid body: inertia {inertia:g} < (c_x^2 + c_y^2)/m "
                     f"= {c2 / m:g} (the inertia is about the body frame's origin, not the centre "
                     "of mass)")


def _key_node(node, key, value=False):
    """The key node (or its value node) of `key` in a mapping node, else the node itself."""
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            if isinstance(k, yaml.ScalarNode) and k.value == key:
                return v if value else k
    return node


def _join(path, key):
    return f"{path}.{key}" if path else key


def _unknown(key, fields, where):
    hint = difflib.get_close_matches(key, list(fields), n=1, cutoff=0.6)
    valid = ", ".join(fields)
    extra = f"did you mean '{hint[0]}'? " if hint else ""
    return f"unknown key '{key}' in {where}: {extra}valid keys: {valid}"


def _describe(node):
    if node is None:
        return "nothing"
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return f"a list of {len(node.value)}"
    return repr(node.value) if node.value != "" else "an empty value"
