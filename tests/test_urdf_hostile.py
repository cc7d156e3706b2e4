"""`flexarm import-urdf` on hostile URDFs (the second hardening round): what a stranger's URDF
can hold, tried as an attacker and as a careless author would, each class counted in the probe's
table (printed: class, tries, clean exits, tracebacks, hangs, findings).

* Names: every name field (robot, link, joint, and the links a joint names) carrying YAML and
  comment injection, line breaks of every kind, terminal escapes, YAML's special words, quotes,
  unicode and a 10,000-character name. The imported spec must hold exactly the URDF's chain: the
  same joints in the same order, the same masses, no key the URDF did not make; each name that
  is not a spec name is mapped to one and the mapping said on stderr.
* Trees: cycles (on the path, in a side branch, a joint onto itself, a whole loose loop),
  duplicate link and joint names, a link with two parents, missing or unknown parents and
  children, unnamed elements, unknown joint types, two roots, DTDs and entities (external,
  billion laughs), XInclude, deep nesting: exit 2, each problem with the file, the element and
  its line.
* Numbers: NaN, infinities, 1e308, words and wrong counts in every numeric attribute the import
  reads: exit 2 with the file, line, element and attribute.
* Size: 10,000 links in a chain, in a fixed side branch, and a URDF-sized flood: answered within
  the deadline, and in a child process under a 1 GB address-space limit.

Each try runs `flexarm.cli.main` in-process under a deadline (or the command in a subprocess
with the memory limit), and must exit 0 with the right spec or 2 in words, print no traceback,
and leave no output file unless it exited 0.
"""
from __future__ import annotations

import collections
import os
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from deadline import NoAnswer, deadline
from flexarm.cli import main
from flexarm.spec import Joint, load_spec

DEADLINE_S = 60.0                 # the bound for any one try
MEMORY_LIMIT = 1 << 30            # bytes of address space for the subprocess tries

TABLE: dict = collections.defaultdict(collections.Counter)
COLUMNS = ("tries", "clean exits", "tracebacks", "hangs", "findings")


def attempt(klass, capsys, argv, output=None):
    """One try of `flexarm ARGV` in-process: (exit code, stderr), counted in TABLE[klass]. A
    traceback, a hang or an exception escaping main() is counted and fails the test at once;
    the caller checks the result (and counts a wrong one with `finding`)."""
    row = TABLE[klass]
    row["tries"] += 1
    capsys.readouterr()
    try:
        with deadline(DEADLINE_S):
            code = main([str(a) for a in argv])
    except NoAnswer:
        row["hangs"] += 1
        pytest.fail(f"no answer within {DEADLINE_S:g} s: flexarm {argv}")
    except BaseException as exc:   # noqa: BLE001 - anything escaping main() is a traceback
        row["tracebacks"] += 1
        pytest.fail(f"{type(exc).__name__} escaped main(): {exc}")
    out, err = capsys.readouterr()
    if "Traceback" in out + err:
        row["tracebacks"] += 1
        pytest.fail(f"a traceback: {err[-2000:]}")
    if code in (0, 2) and (output is None or code == 0 or not Path(output).exists()):
        row["clean exits"] += 1
    else:
        row["findings"] += 1
        pytest.fail(f"exit {code}, output {'left' if output and Path(output).exists() else 'none'}: "
                    f"{err[-2000:]}")
    return code, err


def finding(klass, message):
    TABLE[klass]["findings"] += 1
    TABLE[klass]["clean exits"] -= 1
    pytest.fail(message)


def report(klass):
    row = TABLE[klass]
    print(f"\nprobe {klass}: " + ", ".join(f"{c} {row[c]}" for c in COLUMNS))
    assert row["tries"] == row["clean exits"] and not (row["tracebacks"] or row["hangs"]
                                                       or row["findings"]), dict(row)


# -- URDF text ---------------------------------------------------------------------------------


def xml_attribute(text: str) -> str:
    """`text` as an XML attribute value: markup escaped, every character outside printable ASCII
    as a character reference (so the file holds exactly the name, line breaks included)."""
    out = []
    for c in text:
        if c in "&<>\"":
            out.append({"&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;"}[c])
        elif 32 <= ord(c) < 127:
            out.append(c)
        else:
            out.append(f"&#{ord(c)};")
    return "".join(out)


def link(name, mass=1.0, line_break=True):
    return (f'<link name="{xml_attribute(name)}"><inertial><origin xyz="0.1 0 0" rpy="0 0 0"/>'
            f'<mass value="{mass}"/><inertia ixx="0.01" iyy="0.02" izz="0.03" ixy="0" ixz="0" '
            f'iyz="0"/></inertial></link>' + ("\n" if line_break else ""))


def joint(name, parent, child, kind="revolute", xyz="0.3 0 0", axis="0 0 1", limit=True):
    limit_text = '<limit lower="-3" upper="3" effort="10" velocity="2"/>' if limit else ""
    return (f'<joint name="{xml_attribute(name)}" type="{kind}"><parent link="{xml_attribute(parent)}"/>'
            f'<child link="{xml_attribute(child)}"/><origin xyz="{xyz}" rpy="0 0 0"/>'
            f'<axis xyz="{axis}"/>{limit_text}</joint>\n')


def robot(name, parts, prolog=""):
    return f'{prolog}<robot name="{xml_attribute(name)}">\n' + "".join(parts) + "</robot>\n"


def three_joint_urdf(robot_name="arm", links=("base", "l1", "l2", "l3"), joints=("j1", "j2", "j3"),
                     masses=(1.0, 2.0, 3.0, 4.0)):
    parts = [link(n, m) for n, m in zip(links, masses)]
    parts += [joint(j, links[k], links[k + 1]) for k, j in enumerate(joints)]
    return robot(robot_name, parts)


def import_file(tmp_path, capsys, klass, text, tip, *options, name="robot.urdf"):
    urdf = tmp_path / name
    urdf.write_text(text, encoding="utf-8")
    out = tmp_path / "spec.yaml"
    if out.exists():
        out.unlink()
    code, err = attempt(klass, capsys, ["import-urdf", urdf, "--tip", tip, *options, "-o", out],
                        output=out)
    return code, err, out


# -- names -------------------------------------------------------------------------------------

INJECTIONS = [
    # the probe's two: a link name that starts new chain entries, a robot name that adds a key
    "mount\n  - body: {name: evil_body, mass: 40.0, length: 0.1}\n  - joint: {name: evil_joint}",
    "r\nruntime: []\n#",
    "x\r  - joint: {name: cr}", "x\r\nrobot: 1", "x\x85  - joint: {name: nel}",
    "x\u2028  - joint: {name: ls}", "x\u2029payload: {mass: 9}", "x\x0b\x0cy", "tab\there",
    "\x1b[31mred\x1b[0m", "bell\x07", "del\x7f", "\u202eevil", "\ufeffbom", "\u200bzero",
    "name: evil", "a: b", "- item", "# hash", "a #b", "[list]", "{flow: 1}", "*alias", "&anchor",
    "!!python/object/apply:os.system ['true']", "!tag", "%YAML 1.1", "---", "...", "|", ">",
    "'single'", '"double"', "`back`", "@at", "?", ":", ",", "null", "~", "yes", "no", "on",
    "off", "true", "False", "NULL", ".inf", ".nan", "123", "1e3", "0x1f", "0o17", "2001-12-14",
    "int", "double", "_Bool", "__x", "_X", "J1", "L1", "名前", "mässe", "😀", "\U0010fffd", " ",
    "a b", "a.b", "a/b", "a-b", "\\n", "%s%n", "${HOME}", "$(id)", "x" * 10_000,
]
FIELDS = ("robot", "link", "joint", "base")


def _case(field, hostile):
    """The three-joint URDF with `hostile` in `field`, and the --tip to import it with."""
    links, joints, name = ["base", "l1", "l2", "l3"], ["j1", "j2", "j3"], "arm"
    if field == "robot":
        name = hostile
    elif field == "link":
        links[2] = hostile             # a moving link in the middle: a body name and a parent
    elif field == "joint":
        joints[1] = hostile
    else:
        links[0] = hostile             # the root: the massless base body's name
    return three_joint_urdf(name, tuple(links), tuple(joints)), links, joints


def _in_xml(text):
    """Whether XML 1.0 allows every character of `text` (its Char production)."""
    return all(c in "\t\n\r" or 0x20 <= ord(c) <= 0xD7FF or 0xE000 <= ord(c) <= 0xFFFD
               or ord(c) >= 0x10000 for c in text)


def _identifier(text):
    return re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", text) is not None


@pytest.mark.parametrize("field", FIELDS)
def test_every_hostile_name_round_trips_to_the_same_chain(tmp_path, capsys, field):
    """Each hostile name in each name field: exit 0, and the spec holds exactly the URDF's chain
    (three joints in order, the bodies' masses 2, 3, 4 kg, the five top-level keys), its comments
    are comments (no line of the file but the data's own lines is outside one), and a name that
    is not a spec name is mapped and the mapping said."""
    klass = f"URDF names ({field})"
    for hostile in INJECTIONS:
        text, links, joints = _case(field, hostile)
        code, err, out = import_file(tmp_path, capsys, klass, text, "l3")
        if not _in_xml(hostile):       # no URDF can hold it: a character XML 1.0 forbids
            if code != 2 or "not well-formed XML" not in err:
                finding(klass, f"{hostile!r} in the {field}: exit {code}: {err}")
            continue
        if code != 0:
            finding(klass, f"{hostile!r} in the {field}: exit {code}: {err}")
        written = out.read_text(encoding="utf-8")
        data = yaml.safe_load(written)
        spec = load_spec(out)
        chain = data["chain"]
        problems = []
        if set(data) != {"name", "chain", "payload", "end_effector", "gravity"}:
            problems.append(f"top-level keys {sorted(data)}")
        if [type(e).__name__ for e in spec.chain].count("Joint") != 3 or len(chain) != 7:
            problems.append(f"{len(chain)} entries: {[list(e) for e in chain]}")
        masses = [e["body"]["mass"] for e in chain if "body" in e]
        if masses != [0.0, 2.0, 3.0, 4.0]:
            problems.append(f"body masses {masses}")
        if data["payload"] != {"mass": 0.0}:
            problems.append(f"payload {data['payload']}")
        for line in written.splitlines():
            if line.lstrip().startswith("#"):
                if not line.isascii() or not line.isprintable():
                    problems.append(f"a comment line holds a control character: {line!r}")
        # the data lines are what PyYAML's emitter writes for `data`: nothing else is outside
        # a comment
        data_lines = [l for l in written.splitlines() if not l.lstrip().startswith("#")]
        if len(data_lines) != 2 + sum(1 if "joint" in e else 1 + len(e["body"]) for e in chain) + 3:
            problems.append(f"{len(data_lines)} data lines")
        spec_joints = [e.name for e in spec.chain if isinstance(e, Joint)]
        urdf_name = {"robot": None, "link": None, "joint": joints[1], "base": None}[field]
        if urdf_name is not None and not _identifier(urdf_name) and "is named" not in err:
            problems.append("the joint's new name is not said")
        if field == "link" and not _identifier(hostile) and "is named" not in err:
            problems.append("the link's new name is not said")
        if any(not _identifier(n) for n in spec_joints + [data["name"]]):
            problems.append(f"names {spec_joints} {data['name']!r}")
        if problems:
            finding(klass, f"{hostile!r} in the {field}: " + "; ".join(problems) + "\n" + written)
    report(klass)


def test_the_probes_injection_is_data(tmp_path, capsys):
    """The probe's exact case: a link name with YAML lines in it gave a spec of 3 joints for a
    URDF of 2, and a 40 kg body; now the spec has the URDF's 2 joints, and the name is one
    mapped identifier."""
    evil = "mount\n  - body: {name: evil_body, mass: 40.0, length: 0.1}\n  - joint: {name: evil_joint}"
    text = robot("r\nruntime: []\n#", [link("base"), link(evil, 1.5), link("l2", 0.5),
                                       joint("j1", "base", evil), joint("j2", evil, "l2")])
    code, err, out = import_file(tmp_path, capsys, "URDF names (the probe's case)", text, "l2")
    assert code == 0, err
    spec = load_spec(out)
    assert [e.name for e in spec.chain if isinstance(e, Joint)] == ["j1", "j2"]
    assert sorted(e.mass for e in spec.chain if not isinstance(e, Joint)) == [0.0, 0.5, 1.5]
    assert "runtime" not in yaml.safe_load(out.read_text())
    assert f"is named {re.sub(r'[^A-Za-z0-9_]', '_', evil)} in the spec" in err
    report("URDF names (the probe's case)")


# -- trees -------------------------------------------------------------------------------------

BASE = [link("base"), link("l1"), link("l2")]
CHAIN = [joint("j1", "base", "l1"), joint("j2", "l1", "l2")]

TREES = {
    "a cycle in a side branch (a loose loop)": (
        BASE + CHAIN + [link("s1"), link("s2"), joint("f1", "s1", "s2", "fixed"),
                        joint("f2", "s2", "s1", "fixed")],
        ":(\\d+): joint 'f[12]': the joints form a cycle through the links 's1', 's2'"),
    "a cycle through the side branch into the chain": (
        BASE + CHAIN + [link("s1"), joint("f1", "l1", "s1", "fixed"), joint("f2", "s1", "l1", "fixed")],
        "joint 'f2': link 'l1' already has a parent joint, 'j1' \\(line \\d+\\)"),
    "a cycle on the path": (
        BASE + CHAIN + [joint("j3", "l2", "base")],
        "the joints form a cycle through the links"),
    "a joint onto its own link": (
        BASE + CHAIN + [link("s1"), joint("f1", "s1", "s1", "fixed")],
        "joint 'f1': joins link 's1' to itself: a cycle"),
    "a duplicate link": (
        BASE + [link("l1", 7.0)] + CHAIN,
        ":\\d+: link 'l1': is defined twice \\(first on line \\d+\\)"),
    "a duplicate joint": (
        BASE + CHAIN + [link("l3"), joint("j2", "l2", "l3")],
        ":\\d+: joint 'j2': is defined twice"),
    "a link with two parents": (
        BASE + CHAIN + [link("l3"), joint("j3", "l3", "l2")],
        "joint 'j3': link 'l2' already has a parent joint, 'j2'"),
    "a missing child": (
        BASE + CHAIN + [joint("j3", "l2", "ghost")],
        "joint 'j3': its child link 'ghost' is not a <link> of the robot"),
    "a missing parent": (
        BASE + CHAIN + [link("l3"), joint("j3", "ghost", "l3")],
        "joint 'j3': its parent link 'ghost' is not a <link> of the robot"),
    "a joint without a child element": (
        BASE + CHAIN + ['<joint name="j3" type="fixed"><parent link="l2"/></joint>\n'],
        "joint 'j3': needs exactly one <child link=\"...\"/>, has none"),
    "a joint with two children": (
        BASE + CHAIN + [link("l3"), link("l4"), '<joint name="j3" type="fixed"><parent link="l2"/>'
                        '<child link="l3"/><child link="l4"/></joint>\n'],
        "joint 'j3': needs exactly one <child link"),
    "an unnamed link": (BASE + CHAIN + ["<link/>\n"], ":\\d+: <link>: has no name"),
    "an unnamed joint": (BASE + CHAIN + ['<joint type="fixed"/>\n'], "<joint>: has no name"),
    "an unknown joint type": (
        BASE + [joint("j1", "base", "l1", kind="spherical"), joint("j2", "l1", "l2")],
        "joint 'j1': type 'spherical' is not a URDF joint type"),
    "a joint without a type": (
        BASE + ['<joint name="j1"><parent link="base"/><child link="l1"/></joint>\n', CHAIN[1]],
        "joint 'j1': no type"),
    "two roots": (BASE + CHAIN + [link("loose")], "the robot has 2 root links \\('base', 'loose'\\)"),
    "no link": ([], "no <link>"),
}


def _expect_refused(klass, capsys, tmp_path, text, pattern, tip="l2", name="robot.urdf"):
    code, err, out = import_file(tmp_path, capsys, klass, text, tip, name=name)
    if code != 2 or not re.search(pattern, err) or not err.startswith(name.split("/")[-1] + ":"):
        finding(klass, f"exit {code}, expected {pattern!r} after the file name:\n{err}")
    return err


def test_bad_trees_are_refused_with_file_element_and_line(tmp_path, capsys):
    klass = "URDF trees"
    for case, (parts, pattern) in TREES.items():
        err = _expect_refused(klass, capsys, tmp_path, robot("r", parts), pattern)
        line = re.match(r"robot\.urdf:(\d+): ", err)
        if line is None or int(line.group(1)) < 1:
            finding(klass, f"{case}: no line: {err}")
    report(klass)


def test_every_problem_of_a_tree_is_reported_at_once(tmp_path, capsys):
    parts = BASE + [link("l1")] + CHAIN + [joint("j2", "l1", "l2"), joint("j9", "l2", "ghost")]
    err = _expect_refused("URDF trees (every problem)", capsys, tmp_path, robot("r", parts),
                          "link 'l1': is defined twice")
    assert "joint 'j2': is defined twice" in err and "child link 'ghost'" in err
    report("URDF trees (every problem)")


BILLION_LAUGHS = ('<?xml version="1.0"?>\n<!DOCTYPE lolz [\n<!ENTITY lol "lol">\n'
                  + "".join(f'<!ENTITY lol{i} "' + f"&lol{i - 1};" * 10 + '">\n' if i > 1 else
                            '<!ENTITY lol1 "' + "&lol;" * 10 + '">\n' for i in range(1, 10))
                  + "]>\n")
# refused by the DTD check, or by the parser itself (an entity it will not resolve)
REFUSED_XML = "<!DOCTYPE>: a URDF has no document type declaration|not well-formed XML"
XML_ATTACKS = {
    "an external entity": ('<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY x SYSTEM '
                           '"file:///etc/passwd">]>\n', REFUSED_XML),
    "an external DTD": ('<?xml version="1.0"?>\n<!DOCTYPE robot SYSTEM "http://127.0.0.1:1/x.dtd">\n',
                        REFUSED_XML),
    "billion laughs": (BILLION_LAUGHS, REFUSED_XML),
    "a parameter entity": ('<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY % p SYSTEM '
                           '"file:///etc/passwd"> %p;]>\n', REFUSED_XML),
}


def test_xml_attacks_are_refused(tmp_path, capsys):
    """Entities live in a DTD, and a URDF has none: refused before anything reads them. The
    entity is used in a link's name, where it would land in the spec."""
    klass = "URDF XML attacks"
    for case, (prolog, pattern) in XML_ATTACKS.items():
        text = robot("r", [link("base"), '<link name="&x;"/>\n' if "external entity" in case else
                           link("l1"), joint("j1", "base", "l1")], prolog=prolog)
        err = _expect_refused(klass, capsys, tmp_path, text, pattern, tip="l1")
        if "root:" in err or "lol" * 20 in err:
            finding(klass, f"{case}: the entity was expanded: {err[:300]}")
    # XInclude is never processed: the include is an unknown element, the chain imports as it is
    text = robot("r", [link("base"), link("l1"), joint("j1", "base", "l1"),
                       '<xi:include xmlns:xi="http://www.w3.org/2001/XInclude" href="/etc/passwd" '
                       'parse="text"/>\n'])
    code, err, out = import_file(tmp_path, capsys, klass, text, "l1")
    if code != 0 or "root:" in out.read_text():
        finding(klass, f"XInclude: exit {code}: {err}")
    # deep nesting: 100,000 nested elements inside a link (libxml2's depth limit, or ignored)
    deep = "<a>" * 100_000 + "</a>" * 100_000
    text = robot("r", [f'<link name="base">{deep}</link>\n', link("l1"), joint("j1", "base", "l1")])
    code, err, _ = import_file(tmp_path, capsys, klass, text, "l1")
    if code == 2 and not err.startswith("robot.urdf:"):
        finding(klass, f"deep nesting: {err}")
    report(klass)


# -- numbers -----------------------------------------------------------------------------------

BAD_NUMBERS = ["nan", "NaN", "inf", "-inf", "1e308", "-1e308", "1e309", "abc", "", "1 2",
               "0x10", "1,5"]
# (element to rewrite, attribute, the good text, how many numbers it holds)
NUMERIC = [("joint/origin", "xyz", "0.3 0 0", 3), ("joint/origin", "rpy", "0 0 0", 3),
           ("joint/axis", "xyz", "0 0 1", 3), ("joint/limit", "lower", "-3", 1),
           ("joint/limit", "upper", "3", 1), ("joint/limit", "effort", "10", 1),
           ("joint/limit", "velocity", "2", 1), ("link/inertial/origin", "xyz", "0.1 0 0", 3),
           ("link/inertial/origin", "rpy", "0 0 0", 3), ("link/mass", "value", "2.0", 1)] + [
    ("link/inertia", key, value, 1) for key, value in
    (("ixx", "0.01"), ("ixy", "0"), ("ixz", "0"), ("iyy", "0.02"), ("iyz", "0"), ("izz", "0.03"))]


def _with_number(element, attribute, good, value):
    """The 2-joint URDF with `attribute` of the <element> of link l1 (or joint j2) set to
    `value` (in a triple, its middle number)."""
    parts = [link("base"), link("l1", 2.0), link("l2"), joint("j1", "base", "l1"),
             joint("j2", "l1", "l2")]
    kind, tag = element.split("/")[0], element.split("/")[-1]
    target = 1 if kind == "link" else 4
    if len(good.split()) == 3:
        numbers = good.split()
        numbers[1] = value
        value = " ".join(numbers)
    piece = parts[target]
    start = piece.index(f"<{tag} ")
    end = piece.index(">", start)
    rewritten = re.sub(f'{attribute}="[^"]*"', f'{attribute}="{value}"', piece[start:end])
    parts[target] = piece[:start] + rewritten + piece[end:]
    return robot("r", parts)


def test_every_bad_number_is_refused_with_its_attribute(tmp_path, capsys):
    """Each hostile value in each numeric attribute the import reads: exit 2 naming the file,
    the line, the element, the attribute and what was wrong (the NaN velocity limit the probe
    found dropped silently among them), or exit 0 where the value is one a robot can have."""
    klass = "URDF numbers"
    for element, attribute, good, _ in NUMERIC:
        for value in BAD_NUMBERS:
            text = _with_number(element, attribute, good, value)
            tag = element.split("/")[-1]
            code, err, out = import_file(tmp_path, capsys, klass, text, "l2")
            expected = re.compile(rf"robot\.urdf:\d+: (link 'l1'|joint 'j2'): <{tag} {attribute}=")
            if code != 2 or not expected.search(err):
                finding(klass, f"{element} {attribute}={value!r}: exit {code}: {err}")
    report(klass)


# -- size --------------------------------------------------------------------------------------


def _long_chain(n, kind="revolute"):
    parts = [link(f"l{i}", line_break=False) for i in range(n + 1)]
    parts += [joint(f"j{i}", f"l{i - 1}", f"l{i}", kind=kind if 2 < i else "revolute",
                    xyz="0.001 0 0") for i in range(1, n + 1)]      # 10 m long in all
    return robot("long", parts)


def _run_limited(args, cwd):
    """`flexarm ARGS` in a child process under the 1 GB address-space limit and the deadline:
    (exit code, stderr, seconds)."""
    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    started = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "flexarm", *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=DEADLINE_S, preexec_fn=limit)
    return done.returncode, done.stderr, time.monotonic() - started


@pytest.mark.parametrize("case", ["10,000 revolute joints", "10,000 links, 9,998 fixed joints",
                                  "a fixed side branch of 10,000 links",
                                  "a 10,000-link loose loop"])
def test_ten_thousand_links(tmp_path, case):
    """Within the deadline and 1 GB: the chain of 10,000 revolute joints is refused (a spec has
    at most MAX_JOINTS), the others import (their fixed links merged in one pass) or, for the
    loop, are refused as a cycle."""
    klass = "URDF size (10,000 links, 1 GB limit)"
    TABLE[klass]["tries"] += 1
    urdf, n = tmp_path / "long.urdf", 10_000
    if case.startswith("10,000 revolute"):
        text, tip, expected = _long_chain(n), f"l{n}", (2, "has 10000 revolute or continuous joints")
    elif case.startswith("10,000 links"):
        text, tip, expected = _long_chain(n, kind="fixed"), f"l{n}", (0, "")
    elif case.startswith("a fixed side branch"):
        parts = [link("base"), link("l1"), link("l2"), joint("j1", "base", "l1"),
                 joint("j2", "l1", "l2")]
        parts += [link(f"s{i}", line_break=False) for i in range(n)]
        parts += [joint(f"f{i}", "l1" if i == 0 else f"s{i - 1}", f"s{i}", kind="fixed",
                        xyz="0 0.001 0") for i in range(n)]
        text, tip, expected = robot("side", parts), "l2", (0, "")
    else:
        parts = [link("base"), link("l1"), joint("j1", "base", "l1")]
        parts += [link(f"s{i}", line_break=False) for i in range(n)]
        parts += [joint(f"f{i}", f"s{i}", f"s{(i + 1) % n}", kind="fixed") for i in range(n)]
        text, tip, expected = robot("loop", parts), "l1", (2, "the joints form a cycle")
    urdf.write_text(text)
    try:
        code, err, seconds = _run_limited(["import-urdf", urdf, "--tip", tip, "-o", "spec.yaml"],
                                          tmp_path)
    except subprocess.TimeoutExpired:
        TABLE[klass]["hangs"] += 1
        pytest.fail(f"{case}: no answer within {DEADLINE_S:g} s")
    if "Traceback" in err or "MemoryError" in err:
        TABLE[klass]["tracebacks"] += 1
        pytest.fail(f"{case}: {err[-2000:]}")
    if code != expected[0] or expected[1] not in err or \
            (tmp_path / "spec.yaml").exists() != (code == 0):
        TABLE[klass]["findings"] += 1
        pytest.fail(f"{case}: exit {code} in {seconds:.1f} s: {err[-2000:]}")
    if code == 0:
        load_spec(tmp_path / "spec.yaml")
    TABLE[klass]["clean exits"] += 1
    print(f"\n{case}: exit {code} in {seconds:.1f} s (a child process, 1 GB limit)")


def test_a_long_spec_validates_in_linear_time():
    """The structure check of the longest chain a spec may have (MAX_JOINTS joints, MAX_CHAIN_ENTRIES
    entries) runs in O(n): its pivots equal those of the dense mass matrix's LDL^T (the
    independent computation), on a random spatial chain, so the O(n) recursion is the check."""
    import numpy as np

    from flexarm.spec import structure
    from flexarm.spec.types import MAX_JOINTS
    rng = np.random.default_rng(7)
    lines = ["name: longest", "chain:"]
    for k in range(MAX_JOINTS):
        axis = rng.normal(size=3)
        lines.append(f"  - joint: {{name: j{k}, axis: [{axis[0]:.3f}, {axis[1]:.3f}, "
                     f"{axis[2]:.3f}], rotor_inertia: 0.01}}")
        lines.append(f"  - body: {{name: b{k}, length: 0.1, mass: 1.0, first_moment: [0.05, 0, 0], "
                     "inertia: {xx: 0.01, yy: 0.01, zz: 0.01}, offset: [0.1, 0.0, 0.02], "
                     "rotation: [0.1, 0.2, 0.3]}")
    lines.append("payload: {mass: 1.0, inertia: {xx: 0.01, yy: 0.01, zz: 0.01}}")
    from flexarm.spec import load_spec_text
    spec = load_spec_text("\n".join(lines) + "\n", "longest.yaml")
    angles = rng.uniform(-np.pi, np.pi, MAX_JOINTS)
    pivots, diagonal = structure.rigid_pivots(list(spec.chain), spec.payload, angles)
    M = structure._spatial_rigid_mass_matrix(list(spec.chain), spec.payload, angles)
    dense = np.diag(np.linalg.cholesky(M[::-1, ::-1])) ** 2       # the last joint first
    np.testing.assert_allclose(pivots, dense, rtol=1e-9)
    np.testing.assert_allclose(diagonal, np.diag(M)[::-1], rtol=1e-12)


def test_a_chain_beyond_the_bound_is_a_spec_error():
    """MAX_JOINTS + 1 joints (or MAX_CHAIN_ENTRIES + 1 entries): one problem with its line, and
    nothing built."""
    from flexarm.errors import SpecError
    from flexarm.spec import load_spec_text
    from flexarm.spec.types import MAX_CHAIN_ENTRIES, MAX_JOINTS
    joints = "".join(f"  - joint: {{name: j{k}, rotor_inertia: 0.1}}\n  - body: {{name: b{k}, "
                     "length: 0.1, mass: 1.0}\n" for k in range(MAX_JOINTS + 1))
    with pytest.raises(SpecError, match=rf"arm\.yaml:2: chain: {MAX_JOINTS + 1} joints: a chain "
                       rf"has at most {MAX_JOINTS}"):
        load_spec_text("name: arm\nchain:\n" + joints, "arm.yaml")
    bodies = "".join(f"  - body: {{name: b{k}, length: 0.1, mass: 1.0}}\n"
                     for k in range(MAX_CHAIN_ENTRIES))     # and the joint: one too many
    with pytest.raises(SpecError, match=rf"arm\.yaml:2: chain: {MAX_CHAIN_ENTRIES + 1} entries: a chain has "
                       rf"at most {MAX_CHAIN_ENTRIES}"):
        load_spec_text("name: arm\nchain:\n  - joint: {name: j}\n" + bodies, "arm.yaml")
