"""A bounded, deterministic fuzz of the command line (the hardening issue): seeded text mutations
of the bundled specs and scenarios, and random option values, each run in-process through
`flexarm.cli.main` with the output captured. For every try:

- the exit code is 0 or 2, or 1 where flexarm reports a real failure in words (a simulation that
  stopped: only for `simulate` and `sweep`, counted apart);
- nothing escapes `main()` (no exception, no SystemExit) and nothing prints a traceback;
- it answers within TRY_BUDGET_S seconds (an interval timer; a hang is a failure);
- a try that exits non-zero leaves an existing output folder byte-identical, and writes nothing
  where there was none (not even a temporary sibling).

The counts per input class are printed and kept in COUNTS; `other` (anything outside the rules
above) must be 0. Every try that broke a rule is listed in FAILURES with its command line and the
input that reproduces it. The findings, each reduced to its smallest input, are the
`test_fuzz_finding_<n>` tests at the end: each reproduces a bug the fuzz found (their docstrings
say what it did), and all of them are fixed.
"""
from __future__ import annotations

import collections
import os
import random
import re
import shlex
import shutil
import sys
import tempfile
import time
import traceback
from pathlib import Path

import pytest

from deadline import NoAnswer, deadline
from flexarm.cli import main

ROOT = Path(__file__).resolve().parents[1]
SPEC_DIR = ROOT / "robot_specs"
SCENARIO_DIR = SPEC_DIR / "scenarios"
ARM = SPEC_DIR / "canterbury_arm.yaml"

SEED = 20000517            # the paper: 2000, volume 17, issue 5
TRY_BUDGET_S = 20.0        # wall clock of one try (the first C compile of the arm takes ~3 s)

# How many tries per input class: 594 in all. On this 2-core machine the whole file takes ~28 s
# (specs ~5 s; scenarios ~12 s, as every simulate that loads renders the arm's code, ~0.7 s, and
# the first compiles it, ~3 s; CLI ~6 s), ~50 s while other test runs share the machine.
N_SPEC_CHECK, N_SPEC_GENERATE = 330, 24
N_SCENARIO = 40
N_CLI = 200

# the spec mutations start from the small arms most of the time (a check of each takes a few ms),
# half of them with a flexible link
SPEC_WEIGHTS = {"pendulum": 3, "planar_2r": 2, "two_link_flexible": 3, "clamped_beam": 3,
                "canterbury_arm": 1, "five_joint_arm": 1}
GENERATE_SPECS = ("pendulum", "planar_2r")

OUTCOMES = ("tries", "exit 0", "exit 2", "exit 1 (in words)", "other")
COUNTS: dict[str, collections.Counter] = {}
FAILURES: dict[str, list[str]] = collections.defaultdict(list)
# the sentences of the exit-1 tries, per class (numbers as N), printed with the counts
STOPPED: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)


def in_words(err):
    """The sentence an exit 1 must end with: flexarm's own words on the last line of stderr, not
    a bare exception text ("flexarm: [Errno 36] File name too long: ..."); None without one."""
    lines = [line for line in err.splitlines() if line.strip()]
    last = lines[-1] if lines else ""
    if last.startswith("flexarm: ") and "[Errno" not in last \
            and len(re.findall(r"[A-Za-z]{3,}", last)) >= 4:
        return last
    return None


# --- running one try ---------------------------------------------------------------------------

def _snapshot(path):
    """What a failed try must not change at `path`: the names beside it (a temporary sibling left
    behind) and, when it exists, every file under it, byte for byte."""
    path = Path(path)
    try:
        beside = sorted(os.listdir(path.parent))
    except OSError as exc:
        beside = f"unreadable (errno {exc.errno})"
    try:
        if path.is_dir():
            tree = {str(p.relative_to(path)): (p.read_bytes() if p.is_file() else None)
                    for p in sorted(path.rglob("*"))}
        elif path.is_file():
            tree = path.read_bytes()
        elif os.path.lexists(path):
            tree = "not a file or folder"
        else:
            tree = "absent"
    except OSError as exc:   # a name too long, a path through a file
        tree = f"unreachable (errno {exc.errno})"
    return beside, tree


def _describe(text, limit=1500):
    if text is None:
        return ""
    shown = text if len(text) <= limit else text[:limit] + f"... ({len(text)} characters)"
    return f"\n    input: {shown!r}"


def run_try(klass, capfd, argv, *, failure_allowed=False, guarded=(), source=None, note=""):
    """One try: main(argv) under the deadline, its outcome counted under `klass`. `guarded`: the
    output paths a non-zero exit must leave as they were. `source`: the mutated input (for the
    report). Returns (exit code or None, stdout, stderr)."""
    counts = COUNTS.setdefault(klass, collections.Counter({k: 0 for k in OUTCOMES}))
    before = {p: _snapshot(p) for p in guarded}
    capfd.readouterr()
    code, escaped = None, None
    started = time.monotonic()
    try:
        with deadline(TRY_BUDGET_S):
            code = main([str(a) for a in argv])
    except NoAnswer:
        escaped = f"no answer within {TRY_BUDGET_S:g} s"
    except KeyboardInterrupt:    # the person running the tests
        raise
    except BaseException as exc:  # noqa: BLE001 - anything escaping main() is a finding
        escaped = (f"{type(exc).__name__} escaped main(): {exc}\n"
                   + "".join(traceback.format_exception(exc)[-6:]))
    elapsed = time.monotonic() - started
    out, err = capfd.readouterr()
    counts["tries"] += 1
    problem = escaped
    if problem is None and ("Traceback" in out or "Traceback" in err):
        problem = f"exit {code!r} with a traceback"
    if problem is None and not (code in (0, 2) and type(code) is int):
        if code == 1 and type(code) is int and failure_allowed and in_words(err):
            pass
        else:
            problem = f"exit {code!r}"
    # a run that stopped (exit 1) reports itself in its --json; any other failure writes nothing
    if problem is None and code != 0 and not (code == 1 and failure_allowed):
        for path, snap in before.items():
            if _snapshot(path) != snap:
                problem = f"exit {code} but {path} (or what is beside it) changed"
                break
    if problem is None:
        counts[{0: "exit 0", 1: "exit 1 (in words)", 2: "exit 2"}[code]] += 1
        if code == 1:
            sentence = in_words(err)
            STOPPED[klass][re.sub(r"\d+", "N", sentence)[:160]] += 1
    else:
        counts["other"] += 1
        FAILURES[klass].append(f"{problem} [{elapsed:.2f} s]: flexarm {shlex.join(map(str, argv))}"
                               f"{' (' + note + ')' if note else ''}{_describe(source)}"
                               f"\n    stderr: {err[-1200:]!r}\n    stdout: {out[-300:]!r}")
    return code, out, err


def report(klass, capfd, every=False):
    """Print the counts of `klass` (and with `every`, of every class so far, and their sum)."""
    lines = []
    for name in (COUNTS if every else [klass]):
        counts = COUNTS[name]
        lines.append(f"fuzz {name}: " + ", ".join(f"{k} {counts[k]}" for k in OUTCOMES))
        lines += [f"  exit 1 x{n}: {sentence}" for sentence, n in sorted(STOPPED[name].items())]
    if every:
        total = sum(COUNTS.values(), collections.Counter())
        lines.append("fuzz, all classes: " + ", ".join(f"{k} {total[k]}" for k in OUTCOMES))
    with capfd.disabled():     # on the terminal whatever pytest captures
        print("\n" + "\n".join(lines))
    return COUNTS[klass]


def assert_clean(klass, capfd, every=False):
    counts = report(klass, capfd, every)
    assert counts["tries"] == sum(counts[k] for k in OUTCOMES[1:]), counts
    assert counts["other"] == 0, (
        f"{counts['other']} of {counts['tries']} tries broke the rules; counts {dict(COUNTS)}:\n"
        + "\n".join(FAILURES[klass]))


@pytest.fixture(scope="module")
def fuzz_cache(tmp_path_factory):
    """One temporary $FLEXARM_CACHE for the module, so the user's cache is untouched and the
    arm's C is compiled once for all the simulate tries."""
    with pytest.MonkeyPatch.context() as mp:
        cache = tmp_path_factory.mktemp("flexarm-cache")
        mp.setenv("FLEXARM_CACHE", str(cache))
        yield cache


# --- text mutations --------------------------------------------------------------------------

NUMBER = re.compile(r"(?<![\w.])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?![\w.])|(?<!\w)\d*\*?pi(?:/\d+)?")
KEY = re.compile(r"(^\s*(?:-\s+)?|[{,]\s*)([A-Za-z_][A-Za-z0-9_]*)(\s*:)", re.MULTILINE)
VALUE = re.compile(r"(:\s+)([^\s{}\[\],#][^,}\]\n#]*)")

HOSTILE_NUMBERS = [
    "0", "-0.0", "-1", "1", "2", "3", "10", "100", "1e308", "-1e308", "1e-308", "5e-324", "1e309",
    "nan", ".nan", "NaN", ".inf", "-.inf", "inf", "+.INF", "123456789012345678901234567890",
    str(2 ** 63), str(2 ** 63 - 1), str(-2 ** 63 - 1), "9" * 400, "'1.0'", '"abc"', "abc", "true",
    "no", "off", "null", "~", "''", "0x1f", "0o17", "0b101", "1_000", "1:30", "2001-12-14",
    "[1, 2]", "{a: 1}", "[]", "{}", "1e-3", "1.5e+3", "+.5", "7*pi/16", "pi/0", "2**1000", "1/3",
    "((((1))))", "1" + "+1" * 150, "-pi", "pi*pi*pi*1e307", "1e2e3", "1,5", "٣", "１２", "0.5 # c",
]
SCALES = (-1.0, 0.0, 1e-12, 1e-3, 0.5, 2.0, 10.0, 1e3, 1e12)
UNKNOWN_KEYS = ["foo", "Name", "NAME", "__proto__", "<<", "?", "''", "1", "null", "true",
                "mässe", "名前", "rotor_inertia", "flexible", "chain", "payload", "gravity",
                "mass", "modes", "x" * 300, "a b", "a.b", "-", "!!str name"]
CONTROL = ["\x00", "\x01", "\x07", "\x08", "\x0b", "\x0c", "\x1b", "\x7f", "\x85", "\x9f", "\t",
           "\r", "\ufeff", "\u2028", "\u2029", "\ud800", "\udfff", "\ufffe", "\uffff"]
UNICODE = ["é", "名", "\u200b", "\u202e", "😀", "Ω", "ﬁ", "１", "\u0301", "\U0010ffff", "ß", "İ",
           "\u00a0"]
TAGS = ["!foo ", "!!python/object:os.system ", "!!python/object/apply:os.system ['true'] ",
        "!!python/name:os.system ", "!!python/tuple ", "!!binary ", "!!set ", "!!omap ",
        "!!timestamp ", "!!int ", "!!float ", "!!str ", "!!bool ", "!!null ", "!!seq ", "!!map ",
        "!<tag:yaml.org,2002:str> ", "!<tag:example.com,2000:x> ", "! ", "!!merge "]
DOCUMENT_NOISE = ["---", "...", "--- !foo", "%YAML 1.2", "%YAML 1.1\n---", "%TAG ! tag:x.com,2000:",
                  "# comment", "? complex key\n: value", "&a", "*a", "*undefined", "<<: *a",
                  "- ", ":", "{", "[", "]", "}", "'", '"', "|", ">", "@", "`", "%", "!"]


def _deep(kind, depth):
    if kind == 0:
        return "[" * depth + "1" + "]" * depth
    if kind == 1:
        return "{a: " * depth + "1" + "}" * depth
    return "\n".join("  " * i + "- " for i in range(depth)) + "1"


def _alias_bomb(levels, width=9):
    lines = ["bomb0: &b0 [lol, lol]"]
    for i in range(1, levels):
        lines.append(f"bomb{i}: &b{i} [" + ", ".join([f"*b{i - 1}"] * width) + "]")
    return "\n".join(lines)


def _lines(text):
    return text.split("\n")


def m_delete_line(rng, text):
    lines = _lines(text)
    i = rng.randrange(len(lines))
    del lines[i]
    return "\n".join(lines), f"delete line {i + 1}"


def m_duplicate_line(rng, text):
    lines = _lines(text)
    i = rng.randrange(len(lines))
    times = rng.choice((1, 1, 2, 5))
    lines[i:i + 1] = [lines[i]] * (times + 1)
    return "\n".join(lines), f"line {i + 1} x{times + 1}"


def m_swap_lines(rng, text):
    lines = _lines(text)
    i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
    lines[i], lines[j] = lines[j], lines[i]
    return "\n".join(lines), f"swap lines {i + 1}, {j + 1}"


def m_number(rng, text):
    spots = list(NUMBER.finditer(text))
    if not spots:
        return text, "no number"
    m = rng.choice(spots)
    if rng.random() < 0.3:
        try:
            value = float(m.group())
            new = repr(value * rng.choice(SCALES))
        except ValueError:
            new = rng.choice(HOSTILE_NUMBERS)
    else:
        new = rng.choice(HOSTILE_NUMBERS)
    return text[:m.start()] + new + text[m.end():], f"number {m.group()!r} -> {new!r}"


def m_key(rng, text):
    spots = list(KEY.finditer(text))
    if not spots:
        return text, "no key"
    m = rng.choice(spots)
    key = m.group(2)
    how = rng.randrange(6)
    if how == 0 and len(key) > 1:
        i = rng.randrange(len(key))
        new = key[:i] + key[i + 1:]
    elif how == 1 and len(key) > 1:
        i = rng.randrange(len(key) - 1)
        new = key[:i] + key[i + 1] + key[i] + key[i + 2:]
    elif how == 2:
        i = rng.randrange(len(key))
        new = key[:i] + key[i] * 2 + key[i:]
    elif how == 3:
        new = key.upper() if rng.random() < 0.5 else key.capitalize()
    else:
        new = rng.choice(UNKNOWN_KEYS)
    return (text[:m.start(2)] + new + text[m.end(2):]), f"key {key!r} -> {new!r}"


def m_indentation(rng, text):
    lines = _lines(text)
    i = rng.randrange(len(lines))
    line = lines[i]
    how = rng.randrange(4)
    if how == 0:
        lines[i] = " " * rng.choice((1, 2, 3, 8)) + line
    elif how == 1:
        lines[i] = line.lstrip()
    elif how == 2:
        lines[i] = "\t" + line
    else:
        lines[i] = line[:1] + line[2:] if line.startswith("  ") else " " + line
    return "\n".join(lines), f"indentation of line {i + 1}"


def m_insert(rng, text, pool, what):
    i = rng.randrange(len(text) + 1)
    piece = rng.choice(pool)
    return text[:i] + piece + text[i:], f"{what} {piece!r} at {i}"


def m_control(rng, text):
    return m_insert(rng, text, CONTROL, "control")


def m_unicode(rng, text):
    if rng.random() < 0.5:   # into a name, where it is most likely to reach the emitted code
        spots = list(re.finditer(r"name:\s*([A-Za-z_]\w*)", text))
        if spots:
            m = rng.choice(spots)
            piece = rng.choice(UNICODE)
            return text[:m.end(1)] + piece + text[m.end(1):], f"unicode {piece!r} in a name"
    return m_insert(rng, text, UNICODE, "unicode")


def m_tag(rng, text):
    spots = list(VALUE.finditer(text))
    if not spots:
        return text, "no value"
    m = rng.choice(spots)
    tag = rng.choice(TAGS)
    return text[:m.start(2)] + tag + text[m.start(2):], f"tag {tag!r} before {m.group(2)!r}"


def m_value(rng, text):
    """A value replaced by an anchor, an alias, a deep nesting, a flow collection or nothing."""
    spots = list(VALUE.finditer(text))
    if not spots:
        return text, "no value"
    m = rng.choice(spots)
    how = rng.randrange(8)
    if how == 0:
        new = "&x " + m.group(2)
        rest = text[m.end():]
        later = list(VALUE.finditer(rest))
        if later:
            n = rng.choice(later)
            rest = rest[:n.start(2)] + "*x" + rest[n.end(2):]
        return text[:m.start(2)] + new + rest, f"anchor at {m.group(2)!r}, alias later"
    if how == 1:
        new = "*nowhere"
    elif how == 2:
        new = _deep(rng.randrange(3), rng.choice((10, 49, 50, 51, 200, 3000)))
    elif how == 3:
        new = rng.choice(("[]", "{}", "[[]]", "[1, 2, 3]", "{name: x}", "[a, [b, [c]]]", "''",
                          "|\n  text", ">-\n  folded", '"\\x00"', '"\\ud800"', "'" + "a" * 5000 + "'"))
    elif how == 4:
        new = ""
    elif how == 5:
        new = "&r [*r]"
    elif how == 6:
        new = m.group(2) * rng.choice((2, 3))
    else:
        new = m.group(2) + " " + rng.choice(("#", "# x: 1", ": 1", "- 1", "&", "*", "!", "%"))
    return text[:m.start(2)] + new + text[m.end(2):], f"value {m.group(2)!r} -> {new[:60]!r}"


def m_document(rng, text):
    lines = _lines(text)
    i = rng.randrange(len(lines) + 1)
    piece = rng.choice(DOCUMENT_NOISE)
    lines.insert(i, piece)
    return "\n".join(lines), f"line {piece!r} at {i + 1}"


def m_structure(rng, text):
    how = rng.randrange(8)
    if how == 0:
        cut = rng.randrange(len(text) + 1)
        return text[:cut], f"truncated at {cut}"
    if how == 1:
        return text + "\n" + _alias_bomb(rng.choice((3, 5, 9))), "alias bomb appended"
    if how == 2:
        return text + "\n" + text, "the document twice"
    if how == 3:
        return text + "\n---\n" + text, "two documents"
    if how == 4:
        return text.replace("\n", "\r\n"), "CRLF"
    if how == 5:
        return text.replace("\n", "\r"), "CR only"
    if how == 6:
        return "\n".join("  " + line for line in _lines(text)), "everything indented"
    lines = _lines(text)
    i = rng.randrange(len(lines))
    return "\n".join(lines[:i] + ["  " + line for line in lines[i:]]), f"indent from line {i + 1}"


PLAUSIBLE = ["1", "2", "3", "4", "5", "8", "10", "11", "12", "19", "20", "21", "0.001", "1e-6",
             "1e-9", "1e-12", "1e6", "1e9", "1e12", "0.5", "-0.5", "0.0", "1.0", "100.0", "-9.81",
             "6.283185307179586",
             # magnitudes whose squares or reciprocals overflow or underflow a double
             "1e154", "1e200", "1e-154", "1e-300", "5e-324", "1.7976931348623157e308"]
CHOICES = {"shape": ("polynomial", "clamped_free", "clamped_mass"),
           "mode": ("fixed", "fixed_full", "adaptive"), "model": ("ideal", "realistic"),
           "kind": ("task_quintic", "joint_quintic"), "initial": ("zero", "true")}


def m_plausible(rng, text):
    """A number replaced by another an arm could have (or nearly): the input stays valid more
    often, so the fuzz reaches the derivation, the analysis, the emission and the run."""
    spots = list(NUMBER.finditer(text))
    if not spots:
        return text, "no number"
    m = rng.choice(spots)
    new = rng.choice(PLAUSIBLE)
    return text[:m.start()] + new + text[m.end():], f"number {m.group()!r} -> {new!r}"


def m_choice(rng, text):
    """A choice (shape, controller mode, sensing model, trajectory kind, initial) changed."""
    spots = [m for m in re.finditer(r"\b(shape|mode|model|kind|initial):\s*(\w+)", text)]
    if not spots:
        return m_plausible(rng, text)
    m = rng.choice(spots)
    new = rng.choice(CHOICES[m.group(1)])
    return text[:m.start(2)] + new + text[m.end(2):], f"{m.group(1)} {m.group(2)} -> {new}"


def m_beam(rng, text):
    """A flexible link's shape family and number of modes changed together (up to the limits the
    loader accepts: 10 polynomial modes, 20 others, and one past them)."""
    spots = list(re.finditer(r"modes:\s*(\d+),\s*shape:\s*(\w+)", text))
    if not spots:
        return m_plausible(rng, text)
    m = rng.choice(spots)
    shape = rng.choice(CHOICES["shape"])
    modes = rng.choice((1, 2, 4, 6, 8, 9, 10, 11) if shape == "polynomial" else (1, 3, 6, 12, 20, 21))
    new = f"modes: {modes}, shape: {shape}"
    return text[:m.start()] + new + text[m.end():], f"{m.group()!r} -> {new!r}"


# (mutation, weight): the gentle ones first, which keep the input valid more often
MUTATORS = [(m_plausible, 5), (m_choice, 3), (m_beam, 2), (m_delete_line, 2), (m_duplicate_line, 2),
            (m_swap_lines, 2), (m_number, 6), (m_key, 4), (m_indentation, 2), (m_control, 1),
            (m_unicode, 2), (m_tag, 2), (m_value, 3), (m_document, 1), (m_structure, 2)]


def mutate(rng, text):
    """1 to 3 stacked mutations of `text`; returns (bytes to write, what was done)."""
    done = []
    functions, weights = zip(*MUTATORS)
    for _ in range(rng.choice((1, 1, 1, 2, 2, 3))):
        text, what = rng.choices(functions, weights)[0](rng, text)
        done.append(what)
    encoding = rng.random()
    if encoding < 0.02:
        data, how = text.encode("utf-16"), "as UTF-16"
    elif encoding < 0.04:
        data, how = text.encode("latin-1", "replace"), "as Latin-1"
    elif encoding < 0.06:
        data, how = b"\xef\xbb\xbf" + text.encode("utf-8", "surrogatepass"), "with a BOM"
    elif encoding < 0.08 and text:
        raw = bytearray(text.encode("utf-8", "surrogatepass"))
        k = rng.randrange(len(raw))
        raw[k] ^= 1 << rng.randrange(8)
        data, how = bytes(raw), f"bit flipped at byte {k}"
    else:
        data, how = text.encode("utf-8", "surrogatepass"), None
    if how:
        done.append(how)
    return data, "; ".join(done)


def _shown(data: bytes):
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return repr(data)


# --- 1. specs: check and generate ------------------------------------------------------------

def test_fuzz_specs(tmp_path, capfd, fuzz_cache, monkeypatch):
    monkeypatch.chdir(tmp_path)    # a relative path a try makes up lands here
    rng = random.Random(SEED)
    klass = "specs (check, generate)"
    bases = {name: (SPEC_DIR / f"{name}.yaml").read_text() for name in SPEC_WEIGHTS}
    names, weights = zip(*SPEC_WEIGHTS.items())
    spec = tmp_path / "spec.yaml"
    for _ in range(N_SPEC_CHECK):
        name = rng.choices(names, weights)[0]
        data, what = mutate(rng, bases[name])
        spec.write_bytes(data)
        flags = rng.choice(([], [], ["--json"], ["-q"], ["-v"]))
        run_try(klass, capfd, ["check", spec, *flags], source=_shown(data), note=f"{name}: {what}")

    # generate: into a folder that does not exist, and over a complete earlier output
    existing = tmp_path / "existing"
    assert main(["generate", str(SPEC_DIR / "pendulum.yaml"), "-o", str(existing)]) == 0
    for k in range(N_SPEC_GENERATE):
        name = GENERATE_SPECS[k % len(GENERATE_SPECS)]
        data, what = mutate(rng, bases[name])
        spec.write_bytes(data)
        out = existing if k % 2 else tmp_path / f"fresh{k}"
        run_try(klass, capfd, ["generate", spec, "-o", out], guarded=[out], source=_shown(data),
                note=f"{name}: {what}; into {'an existing' if k % 2 else 'a new'} folder")
    assert_clean(klass, capfd)


# --- 2. scenarios: simulate ------------------------------------------------------------------

def test_fuzz_scenarios(tmp_path, capfd, fuzz_cache, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rng = random.Random(SEED + 1)
    klass = "scenarios (simulate)"
    bases = {p.stem: p.read_text() for p in (SCENARIO_DIR / "paper_fixed.yaml",
                                             SCENARIO_DIR / "paper_adaptive.yaml")}
    names = sorted(bases)
    scenario = tmp_path / "scenario.yaml"
    for _ in range(N_SCENARIO):
        name = rng.choice(names)
        data, what = mutate(rng, bases[name])
        scenario.write_bytes(data)
        run_try(klass, capfd, ["simulate", ARM, "--scenario", scenario, "--duration", "0.02"],
                failure_allowed=True, source=_shown(data), note=f"{name}: {what}")
    assert_clean(klass, capfd)


# --- 3. command-line values ------------------------------------------------------------------

ANGLES = ["0", "1", "-1", "pi", "-pi/8", "7*pi/16", "pi/3", "1e308", "1e-308", "nan", "inf", "abc",
          "", " ", "pi/0", "2**10", "1e400", "0x10", "1_000", "(1", "((((((((((1))))))))))",
          "1" + "+1" * 300, "__import__('os')", "True", "１", "pi*1e308*10", "--1", "1e", "٣"]
MU = ["0.92", "0", "1", "-1", "0.5", "2", "100", "1e308", "-1e308", "1e-308", "nan", "inf", "-inf",
      "abc", "", "1_0", "0x1", "1e999", "--", "0.92.1"]
DURATION = ["0.02", "0.01", "0.005", "0.001", "0", "-0.02", "nan", "inf", "-inf", "1e308", "1e-308",
            "5e-324", "1e5", "abc", "", "0x10", "2e-2", "-0"]
BACKEND = ["c", "python", "C", "py", "", "fortran", "c "]
REAL = ["double", "float", "half", "", "DOUBLE", "long double", "float16"]
# every GRID_BAD and RANGES_BAD value must be refused (test_fuzz_cli checks it first: a sweep that
# a "bad" value let through would run all its points)
GRID_BAD = ["mu=", "mu", "=1", "mu=a", "foo=1", "mu=1;mu=2", "mu=nan", "mu=inf", "", ";", ";;", "mu=0.5,,1",
            "mu=1e999", "MU=1", "mu==1", "payload_scale=0", "payload_scale=-1", "gain_scale=inf",
            "parameter_error=nan", "mu=0.5;foo=1", "mu=,", "mu=1,", "mu=\x01",
            "mu=" + ",".join(["0.5"] * 5000) + ",x", "mu=1e308*10", "payload_scale=1e-400"]
GRID_GOOD = ["mu=0.5", "mu=0.92", "payload_scale=2", "gain_scale=1", "parameter_error=0.1"]
RANGES_BAD = ["mu=1:0.8", "mu=a:b", "mu=0.8", "mu=0.8:1:2", "mu=:", "payload_scale=-1:1", "foo=0:1",
              "", "mu=nan:1", "mu=0:inf", "mu=1:", ":", "mu=0.8:1;mu=0.8:1", "gain_scale=0:0.5;x=1"]
RANGES_GOOD = ["mu=0.8:1", "payload_scale=0.5:3;mu=0.8:1", "gain_scale=1:1"]
SAMPLES_BAD = ["0", "-1", "x", "1.5", "", "1e3", "-" + "9" * 30]
SAMPLES_OK = ["1", "2", "3"]   # never a large valid count in-process: finding 12 (memory)
WORKERS_BAD = ["0", "-1", "x", "", "1.0"]
JUNK = ["--foo", "--pos", "-x", "--", "---", "-", "--json=1", "--verbose=1", "-vv", "-qv", "--real",
        "--out", "-o", "--scenario", "--help=no", "extra", "\u2014pose", "--pose"]


def _cli_files(tmp_path):
    """The files and folders the CLI tries name: good inputs, bad inputs and outputs of every
    kind (the ones a failed try must leave alone are in `guard`)."""
    d = tmp_path / "cli"
    d.mkdir()
    f = {}
    f["empty"] = d / "empty.yaml"
    f["empty"].write_text("")
    f["binary"] = d / "binary.yaml"
    f["binary"].write_bytes(bytes(range(256)) * 4)
    f["short"] = d / "short.yaml"   # the paper's fixed-gain scenario, cut to 0.02 s (4 samples)
    f["short"].write_text((SCENARIO_DIR / "paper_fixed.yaml").read_text()
                          .replace("duration: 6.0", "duration: 0.02"))
    f["odd name"] = d / os.fsdecode(b"arm \xff\n\xe2\x80\x94.yaml")   # not UTF-8, a newline
    shutil.copy(SPEC_DIR / "pendulum.yaml", f["odd name"])
    f["unicode name"] = d / "bras_ø_名.yaml"
    shutil.copy(SPEC_DIR / "planar_2r.yaml", f["unicode name"])
    f["existing output"] = d / "existing"
    assert main(["generate", str(SPEC_DIR / "pendulum.yaml"), "-o", str(f["existing output"])]) == 0
    f["foreign folder"] = d / "foreign"
    f["foreign folder"].mkdir()
    (f["foreign folder"] / "keep.txt").write_text("not flexarm's\n")
    f["empty folder"] = d / "empty_folder"
    f["empty folder"].mkdir()
    f["file"] = d / "file.txt"
    f["file"].write_text("a file\n")
    f["dangling"] = d / "dangling"
    f["dangling"].symlink_to(d / "nowhere")
    f["metrics"] = d / "metrics.json"
    f["metrics"].write_text("{}\n")
    return d, f


def _spec_choice(rng, f, good=None):
    good = good or ["pendulum", "planar_2r", "two_link_flexible", "canterbury_arm"]
    if rng.random() < 0.8:
        return str(SPEC_DIR / f"{rng.choice(good)}.yaml")
    return str(rng.choice([f["empty"], f["binary"], f["odd name"], f["unicode name"], f["short"],
                           f["file"].parent / "missing.yaml", f["file"].parent, "/dev/null", "-",
                           SPEC_DIR / "flexarm-spec.schema.json", "", "~/arm.yaml"]))


def _pose(rng):
    if rng.random() < 0.3:
        return rng.choice(["0", "pi/4,pi/4", "-pi/8,pi/4,0", "0,0,0", "pi/8,7*pi/16,pi/3",
                           "0.1,0.9,0.3", "1,2,3,4,5"])
    return ",".join(rng.choice(ANGLES) for _ in range(rng.choice((1, 2, 3, 3, 4, 0))))


def _option(rng, name, values):
    value = rng.choice(values)
    return [f"{name}={value}"] if rng.random() < 0.3 else [name, value]


def _output(rng, d, f, k, fresh_ok=True):
    """An -o value (and whether it may be guarded: paths outside tmp are not)."""
    choices = ["existing output", "foreign folder", "empty folder", "file", "dangling", "under file",
               "long", "long parent", "odd", "trailing slash", "/dev/null"] + ["fresh"] * 3 * fresh_ok
    kind = rng.choice(choices)
    if kind == "fresh":
        return d / f"out{k}"
    if kind == "under file":
        return f["file"] / "sub"
    if kind == "long":
        return d / ("x" * 300)
    if kind == "long parent":
        return d / ("y" * 300) / "out"
    if kind == "odd":
        return d / os.fsdecode(b"out \xff\n" + str(k).encode())
    if kind == "trailing slash":
        return Path(f"{d / f'slash{k}'}/")
    if kind == "/dev/null":
        return Path("/dev/null")
    return f[kind]


def _guard(*paths):
    """The outputs a failed try must leave alone: those in the test's folders (not /dev/null)."""
    return [p for p in paths if p is not None and str(p).startswith(tempfile.gettempdir())]


def _cli_check(rng, d, f, k):
    argv = ["check"]
    if rng.random() < 0.9:
        argv.append(_spec_choice(rng, f))
    for _ in range(rng.randrange(4)):
        argv += rng.choice([["--json"], ["-v"], ["-q"], _option(rng, "--pose", [_pose(rng)]),
                            [rng.choice(JUNK)]])
    return argv, [], False


def _cli_generate(rng, d, f, k):
    argv, out = ["generate"], None
    if rng.random() < 0.92:
        argv.append(_spec_choice(rng, f, good=["pendulum", "planar_2r"]))
    if rng.random() < 0.92:
        out = _output(rng, d, f, k)
        argv += ["-o", str(out)] if rng.random() < 0.8 else [f"--output={out}"]
    for _ in range(rng.randrange(3)):
        argv += rng.choice([_option(rng, "--real", REAL), ["-v"], ["-q"], [rng.choice(JUNK)]])
    return argv, _guard(out), False


def _cli_simulate(rng, d, f, k):
    argv, guard = ["simulate"], []
    if rng.random() < 0.95:
        argv.append(str(ARM) if rng.random() < 0.85 else _spec_choice(rng, f))
    if rng.random() < 0.95:
        scenario = rng.choice([f["short"], f["short"], SCENARIO_DIR / "paper_fixed.yaml",
                               SCENARIO_DIR / "paper_adaptive.yaml", SPEC_DIR / "pendulum.yaml",
                               f["empty"], f["binary"], d / "missing.yaml", d])
        argv += ["--scenario", str(scenario)]
    for _ in range(rng.randrange(1, 5)):
        pick = rng.randrange(9)
        if pick == 0:
            argv += _option(rng, "--mu", MU)
        elif pick in (1, 2):
            argv += _option(rng, "--duration", DURATION)
        elif pick == 3:
            argv += _option(rng, "--backend", BACKEND)
        elif pick == 4:   # an existing file, a folder, a file in a file, a fresh file
            target = rng.choice([f["metrics"], d, f["file"] / "x.json", d / ("z" * 300),
                                 d / f"metrics{k}.json", f["dangling"]])
            argv += ["--json", str(target)]
            guard += _guard(target)
        elif pick == 5:   # only values refused before the run (a figure of a run costs ~2 s)
            argv += ["--plots", str(rng.choice([f["file"], f["file"] / "plots", f["metrics"]]))]
        elif pick == 6:
            argv += [rng.choice(["-v", "-q"])]
        else:
            argv += [rng.choice(JUNK)]
    return argv, guard, True


def _cli_sweep(rng, d, f, k):
    """A sweep that argument checking refuses (a poison among random options), or every 20th
    sweep try one real 1-point sweep of 4 samples on one worker."""
    if k % 20 == 1:
        out = d / f"sweep{k}"
        return (["sweep", str(ARM), "--scenario", str(f["short"]), "--grid", rng.choice(GRID_GOOD),
                 "--workers", "1", "-o", str(out), "--backend", rng.choice(["c", "python"])],
                _guard(out), True)
    scenario = rng.choice([f["short"], SCENARIO_DIR / "paper_fixed.yaml"])
    argv = ["sweep", str(ARM), "--scenario", str(scenario)]
    has = {"grid": False, "ranges": False}
    if rng.random() < 0.5:
        argv += _option(rng, "--grid", GRID_GOOD)
        has["grid"] = True
    else:
        argv += _option(rng, "--ranges", RANGES_GOOD) + _option(rng, "--samples", SAMPLES_OK)
        has["ranges"] = True
    out = _output(rng, d, f, k)
    argv += ["--workers", "1", "-o", str(out)]
    guard = _guard(out)
    poisons = [
        lambda: _option(rng, "--workers", WORKERS_BAD),
        lambda: _option(rng, "--samples", SAMPLES_BAD) + (_option(rng, "--ranges", RANGES_GOOD)
                                                          if not has["ranges"] else []),
        lambda: _option(rng, "--grid" if has["ranges"] else "--ranges",
                        GRID_GOOD if has["ranges"] else RANGES_GOOD),         # both
        lambda: _option(rng, "--grid", GRID_BAD) if has["grid"] else _option(rng, "--ranges", RANGES_BAD),
        lambda: _option(rng, "--backend", ["fortran", "", "C"]),
        lambda: _option(rng, "--seed", ["x", "", "1.5"]),
        lambda: [rng.choice(["--foo", "--dask", "-o", "--scenario", "--grid", "extra"])],
        lambda: ["--resume", "-o", str(f["foreign folder"])],   # rows of another sweep: refused
    ]
    argv += rng.choice(poisons)()
    if "--resume" in argv:
        guard = _guard(f["foreign folder"])
        # a folder holding rows without the sweep's meta file: --resume refuses it
        (f["foreign folder"] / "sweep.jsonl").write_text('{"index": 0}\n')
    for _ in range(rng.randrange(2)):
        argv += rng.choice([["-v"], ["-q"], _option(rng, "--backend", BACKEND[:2])])
    if rng.random() < 0.2:   # the spec or scenario is the poison instead (read after the options)
        argv[1 if rng.random() < 0.5 else 3] = str(rng.choice([f["empty"], f["binary"], d / "missing.yaml"]))
    return argv, guard, True


NJ = {"pendulum": 1, "planar_2r": 2, "two_link_flexible": 2, "canterbury_arm": 3}


def _cli_verify(rng, d, f, k):
    """Only what verify refuses before it works (a verification takes seconds)."""
    name = rng.choice(sorted(NJ))
    argv = ["verify", str(SPEC_DIR / f"{name}.yaml")]
    poison = rng.randrange(5)
    if poison == 0:
        pass                                          # no --pose
    elif poison == 1:                                 # the wrong number of angles
        count = rng.choice([n for n in range(6) if n != NJ[name]])
        argv += [f"--pose={','.join(['0.3'] * count)}"] if count else ["--pose="]
    elif poison == 2:                                 # an angle that is not one
        angles = ["0.3"] * NJ[name]
        angles[rng.randrange(NJ[name])] = rng.choice(["abc", "", "nan", "inf", "pi/0", "1e400",
                                                      "__import__('os')", "1" + "+1" * 300, "0x10"])
        argv += [f"--pose={','.join(angles)}"]
    elif poison == 3:                                 # a spec that cannot be read
        argv[1] = str(rng.choice([f["empty"], f["binary"], d / "missing.yaml", d, f["short"]]))
        argv += ["--pose", "0.3"]
    else:                                             # a leading minus without '='
        argv += ["--pose", "-pi/8" + ",0.3" * (NJ[name] - 1)]
    for _ in range(rng.randrange(3)):
        argv += rng.choice([["--json"], ["-v"], ["-q"], ["--foo"]])
    return argv, [], False


def _cli_other(rng, d, f, k):
    argv = rng.choice([["schema"], ["schema"], ["schema", "-v"], ["schema", "-q"], ["schema", "--json"],
                       ["schema", "extra"], [], ["-v"], ["nope"], ["Check"], ["check", "--"],
                       ["--", "check"], ["-"], [""], ["generate", "-o"], ["simulate", "--scenario"],
                       ["sweep"], ["verify"], ["chec"], ["--versio"], ["--pose", "0"]])
    return list(argv), [], False


CLI_COMMANDS = [(_cli_check, 5), (_cli_generate, 3), (_cli_simulate, 3), (_cli_sweep, 3),
                (_cli_verify, 2), (_cli_other, 2)]


def test_fuzz_cli(tmp_path, capfd, fuzz_cache, monkeypatch):
    from flexarm.errors import SpecError
    from flexarm.sim.sweep import parse_grid, parse_ranges
    for text in GRID_BAD + RANGES_BAD:   # the poisons of _cli_sweep are poisons
        with pytest.raises(SpecError):
            parse_grid(text) if text in GRID_BAD else parse_ranges(text, 2, 0)
    rng = random.Random(SEED + 2)
    klass = "command-line values"
    d, f = _cli_files(tmp_path)
    monkeypatch.chdir(d)     # "-o extra" and the like: relative outputs land in the test's folder
    functions, weights = zip(*CLI_COMMANDS)
    sweeps = 0
    for k in range(N_CLI):
        make = rng.choices(functions, weights)[0]
        if make is _cli_sweep:
            sweeps += 1
            argv, guard, may_fail = make(rng, d, f, sweeps)
        else:
            argv, guard, may_fail = make(rng, d, f, k)
        run_try(klass, capfd, argv, failure_allowed=may_fail, guarded=guard)
        (f["foreign folder"] / "sweep.jsonl").unlink(missing_ok=True)
    assert_clean(klass, capfd, every=True)     # the last class: the table of all


# --- the findings, each reduced to its smallest input ------------------------------------------
# Each is a bug the fuzz (or the probe of every number of the bundled specs with the magnitudes of
# PLAUSIBLE that led to it) found. They fail until flexarm is fixed; what they expect is only the
# contract: exit 0 or 2 (never a traceback) for any spec and any value a user can give.

BEAM = """\
name: arm
chain:
  - joint: {name: j1, rotor_inertia: 0.1}
  - body:
      name: beam
      length: LENGTH
      mass: MASS
      flexible: {EI: 37.8, modes: MODES, shape: SHAPE, damping_ratio: 0.01}
payload: {mass: 1.5, inertia: 0.004}
"""


def _beam(length="0.5", mass="0.243", modes="3", shape="clamped_free"):
    """One flexible link on one joint (clamped_beam.yaml without its comments), one value changed."""
    return (BEAM.replace("LENGTH", length).replace("MASS", mass).replace("MODES", modes)
            .replace("SHAPE", shape))


def _bundled(name, old, new):
    text = (SPEC_DIR / f"{name}.yaml").read_text()
    assert text.count(old) >= 1, old
    return text.replace(old, new, 1)


def _contract(capsys, argv, allowed=(0, 2)):
    """main(argv) returns one of `allowed`, raises nothing and prints no traceback."""
    capsys.readouterr()
    try:
        code = main([str(a) for a in argv])
    except (Exception, SystemExit) as exc:
        pytest.fail(f"flexarm {shlex.join(map(str, argv))}: {type(exc).__name__} escaped main(): "
                    f"{exc}")
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err, err
    assert code in allowed, f"exit {code!r}: {err}"
    return code, out, err


def _spec_contract(tmp_path, capsys, text, commands=("check", "generate")):
    """`check` (and `generate`, which must then write nothing or a whole folder) of `text`."""
    spec = tmp_path / "arm.yaml"
    spec.write_text(text)
    for command in commands:
        if command == "check":
            _contract(capsys, ["check", spec, "-q"])
        else:
            out = tmp_path / "out"
            code, _, _ = _contract(capsys, ["generate", spec, "-o", out, "-q"])
            assert (code == 0) == out.is_dir()


def test_fuzz_finding_1_polynomial_modes_at_the_limit(tmp_path, capsys):
    """10 polynomial modes (the most the loader allows, MAX_POLYNOMIAL_MODES) make `check` raise
    numpy.linalg.LinAlgError ("the leading minor of order 10 of B is not positive definite") in
    shapes.tip_loaded_frequencies; 8 or 9 do on canterbury_arm and five_joint_arm. `generate` of
    the same spec succeeds. The same escape: a beam of length 1e-12, or clamped_mass with mass
    1e-154."""
    from flexarm.spec.types import MAX_POLYNOMIAL_MODES
    _spec_contract(tmp_path, capsys, _beam(modes="10", shape="polynomial"), commands=("check",))
    limit = str(MAX_POLYNOMIAL_MODES)      # the most the loader allows now: analysed, exit 0
    for name in ("canterbury_arm", "five_joint_arm"):
        text = re.sub(r"modes: \d+, shape: \w+", f"modes: {limit}, shape: polynomial",
                      (SPEC_DIR / f"{name}.yaml").read_text())
        (tmp_path / "arm.yaml").write_text(text)
        assert _contract(capsys, ["check", tmp_path / "arm.yaml", "-q"], allowed=(0,))[0] == 0


def test_fuzz_finding_2_huge_beam_length_overflows(tmp_path, capsys):
    """A flexible link 1e200 m long: OverflowError (34, 'Numerical result out of range') from
    `entry.mass * entry.length ** 2 / 3` in spec.structure._rigid_mass_matrix, in the loader, so
    `check` and `generate` both crash (any length above ~1.3e154)."""
    _spec_contract(tmp_path, capsys, _beam(length="1e200"))


def test_fuzz_finding_3_tiny_beam_divides_by_zero(tmp_path, capsys):
    """A flexible link 1e-154 m long (or of mass 5e-324): ZeroDivisionError in
    spec.plausibility.first_cantilever_hz, in the loader: `check` and `generate` crash."""
    _spec_contract(tmp_path, capsys, _beam(length="1e-154"))


def test_fuzz_finding_4_isolated_modes_of_an_extreme_beam(tmp_path, capsys):
    """A flexible link of mass 1e308 (or length 5e-324): ValueError "array must not contain infs
    or NaNs" from scipy in the isolated beam's modes (model.shapes; mass 1e200: LinAlgError there): `check`
    and `generate` crash."""
    _spec_contract(tmp_path, capsys, _beam(mass="1e308"))


def test_fuzz_finding_5_light_beam_arm_frequencies(tmp_path, capsys):
    """A flexible link of mass 1e-154: LinAlgError ("the leading minor of order 3 of B is not
    positive definite") in model.analysis.arm_frequencies: `check` crashes (`generate` works)."""
    _spec_contract(tmp_path, capsys, _beam(mass="1e-154"), commands=("check",))


def test_fuzz_finding_6_clamped_mass_root_finder_nan(tmp_path, capsys):
    """two_link_flexible.yaml with link1's mass 1e-154 (or link2's 1e154 .. 1e308): ValueError "The
    function value at x=1e-09 is NaN; solver cannot continue" from scipy's root finder in
    model.shapes.frequency_roots: `check` and `generate` crash."""
    _spec_contract(tmp_path, capsys, _bundled("two_link_flexible", "mass: 0.3", "mass: 1e-154"))


def test_fuzz_finding_7_denormal_beam_length_mode_shapes(tmp_path, capsys):
    """two_link_flexible.yaml with link2's length 5e-324: ZeroDivisionError in
    model.shapes.mode_shapes: `check` and `generate` crash."""
    _spec_contract(tmp_path, capsys, _bundled("two_link_flexible", "length: 0.4", "length: 5e-324"))


def test_fuzz_finding_8_structure_check_eigenvalues(tmp_path, capsys):
    """five_joint_arm.yaml with its last rigid link (wrist) 1e154 m long: LinAlgError
    "Eigenvalues did not converge" from numpy.linalg.eigh in spec.structure.structural_problems
    (the mass matrix holds inf/nan), in the loader: `check` and `generate` crash."""
    _spec_contract(tmp_path, capsys, _bundled("five_joint_arm", "name: wrist, length: 0.08",
                                              "name: wrist, length: 1e154"))


def test_fuzz_finding_9_pose_whose_angles_overflow(capsys):
    """`check canterbury_arm.yaml --pose=0,1e308,1e308`: each angle is finite, so parse_pose
    takes it (with a warning), but their sum is inf and model.analysis.payload_dominance raises
    LinAlgError "SVD did not converge" (np.linalg.cond of a NaN Jacobian)."""
    _contract(capsys, ["check", ARM, "-q", "--pose=0,1e308,1e308"])


def test_fuzz_finding_10_output_name_too_long(tmp_path, capsys):
    """`generate -o DIR/<300 characters>` exits 1 with the bare OSError text "flexarm: [Errno 36]
    File name too long: ..." instead of 2 (an output path that cannot be written is bad input,
    and check_output is meant to refuse it before any work: Path.exists raises ENAMETOOLONG).
    The same for `sweep -o` and, after the whole run, for `simulate --json`."""
    out = tmp_path / ("x" * 300)
    _, _, err = _contract(capsys, ["generate", SPEC_DIR / "pendulum.yaml", "-o", out], allowed=(2,))
    assert "[Errno" not in err


def test_fuzz_finding_11_version_and_help_escape_main(capsys):
    """`main(["--version"])` and `main(["--help"])` (and abbreviations the fuzz hit, `--versio`)
    raise SystemExit(0) out of main() instead of returning 0 (argparse's own exit; _Parser
    overrides error() but not exit()). Harmless on the console, but main(argv) -> int is the
    in-process entry point."""
    for argv in (["--version"], ["--help"], ["check", "--help"]):
        _contract(capsys, argv, allowed=(0,))


def test_fuzz_finding_12_sweep_samples_without_bound(tmp_path):
    """`sweep --ranges mu=0.8:1 --samples 1000000000` is not refused: sim.sweep.parse_ranges builds
    the list of a billion points before anything else (the sweep's docstring: every argument is
    checked before any point runs), so memory runs out (MemoryError and a traceback, here within
    ~1 s under a 500 MB address-space limit; unbounded, it takes the machine's memory). Run in a
    child process with that limit, so the test stays cheap until --samples is bounded."""
    import subprocess
    code = ("import resource, sys; resource.setrlimit(resource.RLIMIT_AS, (500_000_000,) * 2); "
            "from flexarm.cli import main; sys.exit(main(sys.argv[1:]))")
    argv = ["sweep", str(ARM), "--scenario", str(SCENARIO_DIR / "paper_fixed.yaml"), "--ranges",
            "mu=0.8:1", "--samples", "1000000000", "--workers", "1", "-o", str(tmp_path / "sweep")]
    done = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                          timeout=60, env=dict(os.environ, FLEXARM_CACHE=str(tmp_path / "cache")))
    assert "Traceback" not in done.stderr, done.stderr[-600:]
    assert done.returncode == 2, done.stderr[-600:]
