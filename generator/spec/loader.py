"""YAML spec -> Spec, collecting every problem with its file, line and key path.

PyYAML's composed node tree keeps line marks, so the loader walks nodes (never plain dicts)
and converts each scalar itself. All problems are gathered and raised once as a SpecError.
"""
from __future__ import annotations

import copy
import dataclasses
import difflib
import hashlib
import math
import re
import unicodedata
from pathlib import Path

import numpy as np
import yaml

from ..errors import SpecError
from .expressions import number_expression
from .plausibility import spec_warnings
from .structure import structural_problems, task_problems
from .runtime import runtime_problems
from .types import (MAX_CHAIN_ENTRIES, MAX_JOINTS, MAX_POLYNOMIAL_MODES, FlexibleBody, Inertia, Joint,
                    Payload, RigidBody,
                    Spec)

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
MIN_AXIS_NORM = 1e-9        # a joint axis shorter than this has no direction

# Limits on what the YAML layer accepts: far beyond any real spec or scenario (nesting ~5 levels,
# no aliases or a few), small enough that hostile input is refused before it costs anything.
MAX_NESTING = 50          # nested mappings and lists
MAX_ALIAS_NODES = 10000   # nodes that aliases (*name) may expand to, over the whole document
# Every character YAML (or flexarm) refuses: C0 and C1 control characters but tab, newline and
# carriage return (C1 includes NEL, U+0085, a YAML 1.1 line break no editor shows), DEL,
# surrogates and the non-characters U+FFFE, U+FFFF.
_BAD_CHARACTER = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\x7f-\x9f\ud800-\udfff\ufffe\uffff]")
_YAML_TAG = "tag:yaml.org,2002:"
# The explicit tags a document may carry: the standard scalar and collection tags, no others.
ALLOWED_TAGS = tuple(_YAML_TAG + t for t in ("str", "int", "float", "bool", "null", "seq", "map"))
_REFUSED_TAG = "!flexarm-refused"   # a node whose tag was reported: never constructed
_PLAIN_INTEGER = re.compile(r"[-+]?[0-9][0-9_]*\Z")
_NOT_FINITE = re.compile(r"[-+]?\.?(inf|infinity|nan)\Z", re.IGNORECASE)
_INT64 = 2 ** 63


class _Problems:
    def __init__(self, source: str):
        self.source = source
        self.items: list[tuple[int, str]] = []

    def add(self, node, path: str, message: str):
        self.add_at(node.start_mark.line + 1 if node is not None else 0, path, message)

    def add_at(self, line: int, path: str, message: str):
        self.items.append((line, f"{self.source}:{line}: {path}: {message}" if path
                           else f"{self.source}:{line}: {message}"))

    def raise_if_any(self):
        if self.items:
            raise SpecError([m for _, m in sorted(self.items, key=lambda t: t[0])])


def read_file(path, what: str) -> str:
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        line = exc.object.count(b"\n", 0, exc.start) + 1
        raise SpecError([f"{path}:{line}: cannot read the {what}: byte 0x{exc.object[exc.start]:02x} "
                         "is not UTF-8 (save the file as UTF-8)"]) from None
    except OSError as exc:
        raise SpecError([f"{path}: cannot read the {what}: {exc}"]) from None


def read_document(text: str, source: str, what: str):
    """(root node, reader, problems) of a YAML document. Malformed or empty YAML, characters YAML
    refuses, nesting deeper than MAX_NESTING, alias bombs and unknown tags are SpecErrors (never
    a PyYAML or Python exception), each naming the file and the line."""
    problems = _Problems(source)
    bad = _BAD_CHARACTER.search(text)
    if bad:
        raise SpecError([f"{source}:{_line_at(text, bad.start())}: {_character_problem(text, bad)}"])
    loader = None
    try:
        loader = _Loader(text)
        root = loader.get_single_node()
    except _Refused as exc:
        raise SpecError([f"{source}:{exc.line}: {exc.path}: {exc.message}" if exc.path
                         else f"{source}:{exc.line}: {exc.message}"]) from None
    except yaml.reader.ReaderError as exc:  # a character check of PyYAML's the scan above missed
        raise SpecError([f"{source}:{_line_at(text, exc.position)}: character "
                         f"U+{ord(exc.character):04X} is not allowed in YAML"]) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else 1
        raise SpecError([f"{source}:{line}: malformed YAML: {_yaml_problem(exc, what)}"]) from None
    except RecursionError:  # a backstop: MAX_NESTING stops real nesting long before this
        line = loader.last_line if loader is not None else 1
        raise SpecError([f"{source}:{line}: YAML nested too deeply"]) from None
    finally:
        if loader is not None:
            loader.dispose()
    for line, path, message in loader.problems:
        problems.add_at(line, path, message)
    if root is None:
        raise SpecError([f"{source}:1: the {what} is empty"])
    return root, _Reader(loader, problems), problems


class _Refused(Exception):
    """Input the composer refuses outright (too deep, an alias bomb, a recursive alias)."""

    def __init__(self, line, path, message):
        super().__init__(message)
        self.line, self.path, self.message = line, path, message


class _Loader(yaml.SafeLoader):
    """SafeLoader composing with limits: nesting at most MAX_NESTING collections deep, aliases
    expanding to at most MAX_ALIAS_NODES nodes in all, no recursive aliases, and only the
    ALLOWED_TAGS written explicitly (each other tag is collected in `problems`, its node retagged
    so it is never constructed). An alias becomes a shallow copy of its anchor's node carrying the
    alias's own position, so a problem with the value is reported where the alias is written."""

    def __init__(self, text):
        super().__init__(text)
        self.problems = []      # (line, key path, message)
        self.last_line = 1
        self._depth = 0
        self._path = []         # the key path of the node being composed, as segments
        self._sizes = {}        # id(node) -> nodes it expands to, aliases included
        self._composed = 0      # nodes composed so far, aliases counted expanded
        self._alias_nodes = 0   # of those, the nodes aliases expanded to

    def path(self):
        return "".join(self._path).lstrip(".")

    def compose_node(self, parent, index):
        event = self.peek_event()
        self.last_line = event.start_mark.line + 1
        segment = (f"[{index}]" if isinstance(index, int) else
                   f".{index.value}" if isinstance(index, yaml.ScalarNode) else
                   ".(key)" if isinstance(index, yaml.Node) else "")
        self._path.append(_printable(segment))
        try:
            if isinstance(event, yaml.AliasEvent):
                return self._alias()
            collection = isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent))
            if collection and self._depth >= MAX_NESTING:
                path = _printable(re.sub(r"(\[\d+\])+$", "", self.path()))  # to the last key
                raise _Refused(self.last_line, path, f"YAML nested deeper than {MAX_NESTING} levels")
            tag = getattr(event, "tag", None)
            start = self._composed
            self._depth += collection
            try:
                node = super().compose_node(parent, index)
            finally:
                self._depth -= collection
            if tag not in (None, "!") and tag not in ALLOWED_TAGS:
                self.problems.append((event.start_mark.line + 1, self.path(),
                                      f"unknown YAML tag {_quote(_short_tag(tag))}: only "
                                      + ", ".join(_short_tag(t) for t in ALLOWED_TAGS)
                                      + " may be written"))
                node.tag = _REFUSED_TAG
            self._composed += 1
            self._sizes[id(node)] = self._composed - start
            return node
        finally:
            self._path.pop()

    def _alias(self):
        event = self.get_event()
        node = self.anchors.get(event.anchor)
        if node is None:
            raise yaml.composer.ComposerError(None, None, f"found undefined alias "
                                              f"{_quote(event.anchor)}", event.start_mark)
        size = self._sizes.get(id(node))
        if size is None:
            raise _Refused(self.last_line, self.path(), f"alias *{event.anchor} refers to a node "
                           "that contains it: recursive aliases are not allowed")
        self._composed += size
        self._alias_nodes += size
        if self._alias_nodes > MAX_ALIAS_NODES:
            raise _Refused(self.last_line, self.path(), "aliases expand to more than "
                           f"{MAX_ALIAS_NODES} nodes: refused (an alias bomb?)")
        dup = copy.copy(node)
        dup.start_mark, dup.end_mark = event.start_mark, event.end_mark
        return dup


def _line_at(text, index):
    """The 1-based line of text[index], counting line breaks as PyYAML's marks do."""
    head = text[:index]
    return (head.count("\n") + head.count("\r") - head.count("\r\n") + head.count("\u2028")
            + head.count("\u2029") + 1)


def _character_problem(text, match):
    ch = match.group()
    kind = "control character" if unicodedata.category(ch) == "Cc" else "character"
    more = len(_BAD_CHARACTER.findall(text)) - 1
    return (f"{kind} U+{ord(ch):04X} is not allowed anywhere in the file, comments included"
            + (f" (and {more} more such characters)" if more else ""))


def _yaml_problem(exc, what):
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    context = getattr(exc, "context", None)
    if problem == "but found another document":
        return f"a second YAML document: the {what} must be a single document (one '---' at most)"
    if "'\\t'" in problem:
        problem += " (YAML indents with spaces, never tabs)"
    return _printable(f"{context}: {problem}" if context else problem, 300)


def _short_tag(tag):
    return "!!" + tag[len(_YAML_TAG):] if tag.startswith(_YAML_TAG) else tag


def _printable(text, limit=60):
    """`text` on one line and at most about `limit` characters, for messages."""
    if not text.isprintable():
        text = repr(text)[1:-1]
    return text if len(text) <= limit else text[:limit] + "..."


def _quote(text, limit=60):
    return f"'{_printable(text, limit)}'"


def load_spec(path) -> Spec:
    """Read and validate a spec file; raise SpecError naming file, line and key for each problem."""
    return load_spec_text(read_file(path, "spec"), str(path))


def load_spec_text(text: str, source: str = "<string>") -> Spec:
    """Validate spec text; `source` names it in messages."""
    root, reader, problems = read_document(text, source, "spec")
    spec = reader.entity(Spec, root, "")
    planar = spec.is_planar if spec is not None else True
    # on whatever parsed, so all problems show at once
    _check_semantics(reader, root, problems, planar)
    if spec is not None:
        for node, path, message in spatial_problems(spec, reader, root):
            problems.add(node, path, message)
        for index, message in runtime_problems(spec):
            path = "runtime" if index is None else f"runtime[{index}]"
            problems.add_at(reader.lines.get(path, reader.lines.get("runtime", 1)), path, message)
        for index, message in task_problems(spec.task, len(spec.joints), spec.is_planar):
            path = "task" if index is None else f"task[{index}]"
            problems.add_at(reader.lines.get(path, reader.lines.get("task", 1)), path, message)
    problems.raise_if_any()
    for index, message in structural_problems(list(spec.chain), spec.payload,
                                              spec.end_effector.offset[:2], spec.is_planar,
                                              spec.task):
        _, node, path = reader.chain_nodes[index]      # every entry parsed: one node per entry
        problems.add(node, path, message)
    problems.raise_if_any()
    warnings = tuple(f"{source}:{reader.lines.get(path, 0)}: warning: {path}: {message}"
                     for path, message in spec_warnings(spec))
    return dataclasses.replace(spec, source=source, warnings=warnings,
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
            if key is None or not key.isprintable() or len(key) > 100:
                self.problems.add(key_node, path, "keys must be plain names, got "
                                  + (_describe(key_node) if key is None else _quote(key)))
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
                    # at the line of the key holding this mapping (the mapping's own at the top)
                    self.problems.add_at(self.lines.get(path, node.start_mark.line + 1),
                                         _join(path, name), "missing required key")
                    ok = False
                continue
            value = self.value(f, items[name][1], _join(path, name))
            if value is _BAD:
                ok = False
            else:
                values[name] = value
        if ok and not self._expand_mass_forms(values, items, path):
            ok = False
        return cls(**values) if ok else None

    def _expand_mass_forms(self, values, items, path) -> bool:
        """A vector first_moment into its components, an inertia mapping into zz and the
        products (types.MassProperties); False (reported) when both forms of s_y are written."""
        moment = values.get("first_moment")
        if isinstance(moment, tuple):
            if "first_moment_y" in values:
                self.problems.add(items["first_moment_y"][0], _join(path, "first_moment_y"),
                                  "first_moment is a vector [sx, sy, sz] here, which already "
                                  "gives s_y: remove first_moment_y")
                return False
            values["first_moment"], values["first_moment_y"], values["first_moment_z"] = moment
        tensor = values.get("inertia")
        if isinstance(tensor, Inertia):
            values["inertia"] = tensor.zz
            values["inertia_products"] = (tensor.xx, tensor.yy, tensor.xy, tensor.xz, tensor.yz)
        return True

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
        if kind == "entities":
            return self.entities(meta["entity"], node, path)
        if kind in VECTOR_SIZES:
            return self.small_vector(meta, node, path, VECTOR_SIZES[kind])
        if kind == "moment":
            if isinstance(node, yaml.SequenceNode):
                return self.small_vector(meta, node, path, (3,))
            number = self.number(node, path)
            return number if number is not _BAD and self.bounds(meta, number, node, path) else _BAD
        if kind == "inertia":
            if isinstance(node, yaml.MappingNode):
                tensor = self.entity(Inertia, node, path)
                return _BAD if tensor is None else tensor
            number = self.number(node, path)
            return number if number is not _BAD and self.bounds(meta, number, node, path) else _BAD
        if kind == "boolean":
            value = self.scalar(node, path, "true or false")
            if value is not _BAD and not isinstance(value, bool):
                self.problems.add(node, path, f"expected true or false, got {_describe(node)}")
                return _BAD
            return value
        if kind in ("vector", "names"):
            if not isinstance(node, yaml.SequenceNode):
                self.problems.add(node, path, f"expected a list, got {_describe(node)}")
                return _BAD
            for i, n in enumerate(node.value):
                self.lines[f"{path}[{i}]"] = n.start_mark.line + 1
            if kind == "vector":
                items = [self.number(n, f"{path}[{i}]") for i, n in enumerate(node.value)]
            else:
                items = [self.scalar(n, f"{path}[{i}]", "a name") for i, n in enumerate(node.value)]
                for i, (n, v) in enumerate(zip(node.value, items)):
                    if v is not _BAD and not isinstance(v, str):
                        self.problems.add(n, f"{path}[{i}]", f"expected a name, got {_quote(n.value)}")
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
            self.problems.add(node, path, f"unknown choice {_quote(text)}: {extra}pick one of: "
                              + ", ".join(meta["choices"]))
            return _BAD
        return text

    def small_vector(self, meta, node, path, sizes):
        """A list of len in `sizes` of bounded numbers, as a tuple."""
        if not isinstance(node, yaml.SequenceNode) or len(node.value) not in sizes:
            count = " or ".join(_COUNT_WORDS[k] for k in sizes)
            self.problems.add(node, path, f"expected a list of {count} numbers, got {_describe(node)}")
            return _BAD
        items = [self.number(n, f"{path}[{i}]") for i, n in enumerate(node.value)]
        if _BAD in items or not all(self.bounds(meta, v, n, f"{path}[{i}]")
                                    for i, (v, n) in enumerate(zip(items, node.value))):
            return _BAD
        return tuple(items)

    def scalar(self, node, path, expected):
        if not isinstance(node, yaml.ScalarNode):
            self.problems.add(node, path, f"expected {expected}, got {_describe(node)}")
            return _BAD
        if node.tag == _REFUSED_TAG:   # reported when composed
            return _BAD
        if node.tag in (_YAML_TAG + "merge", _YAML_TAG + "value"):  # a plain << or =
            return node.value
        try:
            return self.loader.construct_object(node)
        except (yaml.YAMLError, ValueError, TypeError, KeyError, AttributeError, OverflowError):
            # a typed scalar that is not what its tag says (!!float abc, !!int 1.5, 2001-13-45)
            self.problems.add(node, path, _bad_scalar(node))
            return _BAD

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
            self.problems.add(node, path, f"expected {expected}, got {_quote(node.value)}")
            return _BAD
        if isinstance(value, int) and not (-_INT64 <= value < _INT64 if integer
                                           else _fits_a_float(value)):
            self.problems.add(node, path, _out_of_range(node, integer))
            return _BAD
        if not math.isfinite(value):
            self.problems.add(node, path, f"expected a finite number, got {_quote(node.value)}"
                              if _NOT_FINITE.match(node.value.strip()) else _out_of_range(node))
            return _BAD
        return value if integer else float(value)

    def bounds(self, meta, value, node, path):
        checks = [("minimum", lambda b: value >= b, ">="), ("exclusive_minimum", lambda b: value > b, ">"),
                  ("maximum", lambda b: value <= b, "<="), ("exclusive_maximum", lambda b: value < b, "<")]
        for key, holds, sign in checks:
            bound = meta.get(key)
            if bound is not None and not holds(bound):
                what = "an integer" if meta["kind"] == "integer" else "a number"
                self.problems.add(node, path, f"expected {what} {sign} {bound:g}, got "
                                  f"{_printable(node.value)}")
                return False
        return True

    def entities(self, cls, node, path):
        """A list of `cls` mappings (a scenario's events)."""
        if not isinstance(node, yaml.SequenceNode):
            self.problems.add(node, path, f"expected a list, got {_describe(node)}")
            return _BAD
        out = []
        for i, item in enumerate(node.value):
            self.lines[f"{path}[{i}]"] = item.start_mark.line + 1
            out.append(self.entity(cls, item, f"{path}[{i}]"))
        return _BAD if any(e is None for e in out) else tuple(out)

    def chain(self, node, path):
        if not isinstance(node, yaml.SequenceNode):
            self.problems.add(node, path, f"expected a list of joint/body entries, got {_describe(node)}")
            return _BAD
        line = self.lines.get(path, node.start_mark.line + 1)      # the key's line
        if len(node.value) > MAX_CHAIN_ENTRIES:
            self.problems.add_at(line, path, f"{len(node.value)} entries: a chain has at most "
                                 f"{MAX_CHAIN_ENTRIES}")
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
            self.lines[item_path] = item.start_mark.line + 1
            self.lines[f"{item_path}.{key}"] = key_node.start_mark.line + 1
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
        joints = self.chain_keys.count("joint")
        if joints > MAX_JOINTS:
            self.problems.add_at(line, path, f"{joints} joints: a chain has at most {MAX_JOINTS}")
            ok = False
        return tuple(entries) if ok else _BAD


_BAD = object()
VECTOR_SIZES = {"vec2": (2,), "vec3": (3,), "vec23": (2, 3)}
_COUNT_WORDS = {2: "two", 3: "three"}


def _fits_a_float(value: int) -> bool:
    try:
        float(value)
    except OverflowError:
        return False
    return True


def _out_of_range(node, integer=False):
    return (f"number out of range: {_quote(node.value, 40)} "
            + ("(an integer here must fit in 64 bits)" if integer else "(beyond +-1.8e308)"))


def _bad_scalar(node):
    """The problem with a scalar its tag's constructor refused."""
    short = node.tag[len(_YAML_TAG):] if node.tag.startswith(_YAML_TAG) else node.tag
    if short == "int" and _PLAIN_INTEGER.match(node.value):
        return _out_of_range(node)   # more digits than Python converts
    what = {"int": "an integer", "float": "a float", "bool": "a boolean (true or false)",
            "null": "null", "timestamp": "a valid date or timestamp"}.get(short, f"!!{short}")
    return f"{_quote(node.value)} is not {what}"


def identifier_problem(text: str):
    """Why `text` cannot be a C identifier in emitted code, or None."""
    if not IDENTIFIER.match(text):
        return (f"{_quote(text)} is not a safe C identifier: use letters, digits and '_', "
                "not starting with a digit")
    if text in RESERVED_WORDS:
        return f"'{text}' is a C/C++ keyword and cannot name anything in emitted code"
    if text.startswith("__") or (text.startswith("_") and text[1:2].isupper()):
        return f"'{text}' is reserved in C (a leading '__' or '_' + capital)"
    return None


def _check_semantics(reader: _Reader, root, problems: _Problems, planar: bool = True):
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
            _check_physical(entry, node, path, problems, planar)
        if isinstance(entry, Joint) and None not in (entry.lower_limit, entry.upper_limit) \
                and entry.lower_limit > entry.upper_limit:
            problems.add(_key_node(node, "lower_limit"), f"{path}.lower_limit",
                         f"lower_limit {entry.lower_limit:g} is above upper_limit "
                         f"{entry.upper_limit:g} rad")
        if isinstance(entry, Joint) and entry.axis is not None \
                and math.sqrt(sum(a * a for a in entry.axis)) < MIN_AXIS_NORM:
            problems.add(_key_node(node, "axis", value=True), f"{path}.axis",
                         f"the axis {list(entry.axis)} has no direction: give a nonzero vector "
                         "(it is normalised)")
        if isinstance(entry, FlexibleBody):
            for key, family in (("flexible", entry.flexible), ("bending_z", entry.bending_z),
                                ("torsion", entry.torsion)):
                if family is not None and family.shape == "polynomial" \
                        and family.modes > MAX_POLYNOMIAL_MODES:
                    problems.add(_key_node(_key_node(node, key, value=True), "modes", value=True),
                                 f"{path}.{key}.modes",
                                 f"polynomial shapes allow at most {MAX_POLYNOMIAL_MODES} modes "
                                 "(monomials beyond that are numerically dependent); use "
                                 "clamped_free or clamped_mass")
    payload_node = _key_node(root, "payload", value=True)
    if payload_node is not root:
        payload = reader.entity_quiet(Payload, payload_node)
        if payload is not None:
            _check_physical(payload, payload_node, "payload", problems, planar)


def _check_physical(body, node, path, problems, planar=True):
    """The body's inertia about its centre of mass, I_o - (|s|^2 1 - s s^T)/m, must be positive
    semidefinite with principal moments obeying the triangle inequalities (docs/physics.md)."""
    m, s = body.mass, np.array(body.moment3)
    if m == 0.0:
        if np.any(s != 0.0):
            problems.add(node, path, "unphysical rigid body: a first moment without mass")
            return
    if body.inertia_products is None and not planar \
            and _key_node(node, "inertia", value=True) is not node:
        return                            # a spatial chain refuses the number (spatial_problems)
    if body.inertia_products is None and planar:   # a number: the planar check on zz alone
        c2 = s[0] ** 2 + s[1] ** 2
        if m > 0.0 and body.inertia < c2 / m * (1.0 - PHYSICAL_TOLERANCE):
            problems.add(node, path, f"unphysical rigid body: inertia {body.inertia:g} < "
                         f"(c_x^2 + c_y^2)/m = {c2 / m:g} (the inertia is about the body frame's "
                         "origin, not the centre of mass)")
        return
    I_o = np.array(body.tensor)
    shift = (s @ s * np.eye(3) - np.outer(s, s)) / m if m > 0.0 else np.zeros((3, 3))
    principal = np.linalg.eigvalsh(I_o - shift)
    slack = PHYSICAL_TOLERANCE * max(np.abs(I_o).max(), np.abs(shift).max(), 1e-300)
    a, b, c = principal
    if a < -slack:
        problems.add(node, path, "unphysical rigid body: the inertia about the centre of mass "
                     f"has a negative principal moment {a:.6g} kg m^2 (the tensor is about the "
                     "body frame's origin, products xy = -int x y dm as in URDF, and the entries "
                     "not written are 0)")
    elif a + b < c - slack:
        problems.add(node, path, "unphysical rigid body: the principal moments about the centre "
                     f"of mass ({a:.6g}, {b:.6g}, {c:.6g}) kg m^2 break the triangle inequality "
                     "(no mass distribution has them)")


def spatial_problems(spec: Spec, reader: "_Reader", root) -> list:
    """[(node, path, message)]: what a spatial chain may not write (a number for an inertia
    tensor)."""
    if spec.is_planar:
        return []
    out = []
    entries = [(e, node, path) for e, node, path in reader.chain_nodes if isinstance(e, RigidBody)]
    payload_node = _key_node(root, "payload", value=True)
    if payload_node is not root:
        entries.append((spec.payload, payload_node, "payload"))
    for entry, node, path in entries:
        written = _key_node(node, "inertia", value=True)
        if written is not node and isinstance(written, yaml.ScalarNode):
            out.append((written, f"{path}.inertia", "a number is I_zz alone, which only a planar "
                        "chain may write: this chain is spatial, so give the tensor "
                        "{xx, yy, zz, xy, xz, yz} (missing entries are 0)"))
    return out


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
    return f"unknown key {_quote(key)} in {where}: {extra}valid keys: {valid}"


def _describe(node):
    if node is None:
        return "nothing"
    if isinstance(node, yaml.MappingNode):
        return "a mapping"
    if isinstance(node, yaml.SequenceNode):
        return f"a list of {len(node.value)}"
    return _quote(node.value) if node.value != "" else "an empty value"
