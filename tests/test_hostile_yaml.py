"""Hostile YAML: every way a spec or scenario file can be wrong at the YAML level (deep nesting,
control characters, tags, typed scalars, huge numbers, missing keys, several documents, encodings,
odd keys, aliases) is one SpecError. Through the real CLI entry point each exits 2 with one
`file:LINE: key.path: message` line per problem, the right line, and never a traceback."""
from __future__ import annotations

import re

import pytest

import flexarm
from flexarm.cli import main
from flexarm.spec.loader import MAX_ALIAS_NODES, MAX_NESTING
from flexarm.spec.scenario import check_against_model, load_scenario, load_scenario_text
from helpers import ROOT, SMALL_ARM, SPECS, model_of

ARM = str(ROOT / "robot_specs" / "canterbury_arm.yaml")
SCENARIOS = sorted((ROOT / "robot_specs" / "scenarios").glob("*.yaml"))

SPEC = SMALL_ARM      # helpers.SMALL_ARM: its line numbers are in the comment there

SCENARIO = """\
name: hostile
duration: 0.01
trajectory:
  kind: task_quintic
  start: [-pi/8, pi/4, 0]
  end: [pi/8, 7*pi/16, pi/3]
  move_time: 3.0
controller:
  mode: fixed
  mu: 0.92
  Kp: [420.0, 560.0, 16.8]
  Kd: [12.0, 16.0, 0.48]
sensing: {model: ideal}
"""
#  3 trajectory, 7 move_time, 8 controller, 10 mu, 12 Kd, 13 sensing (for the canterbury arm)


def _write(tmp_path, text, name):
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    return path


def _problems(err, path):
    """The problem lines of `path` in stderr; every one names the file and a line >= 1."""
    assert "Traceback" not in err
    lines = [line for line in err.splitlines() if line.startswith(f"{path}")]
    assert lines, err
    for line in lines:
        assert re.match(rf"{re.escape(str(path))}:[1-9][0-9]*: ", line), line
    return lines


def check_fails(tmp_path, capsys, text, line, fragment, key=None):
    """`flexarm check` on `text` exits 2 and reports `fragment` at `line` (and `key`)."""
    path = _write(tmp_path, text, "spec.yaml")
    assert main(["check", str(path)]) == 2
    return _expect(capsys.readouterr().err, path, line, fragment, key)


def simulate_fails(tmp_path, capsys, text, line, fragment, key=None):
    """`flexarm simulate ARM --scenario S --duration 0.01` exits 2, `fragment` at `line`."""
    path = _write(tmp_path, text, "scenario.yaml")
    assert main(["simulate", ARM, "--scenario", str(path), "--duration", "0.01"]) == 2
    return _expect(capsys.readouterr().err, path, line, fragment, key)


def _expect(err, path, line, fragment, key):
    problems = _problems(err, path)
    head = f"{path}:{line}: " + (f"{key}: " if key else "")
    assert any(p.startswith(head) and fragment in p for p in problems), \
        f"no '{head}...{fragment}' in:\n{err}"
    return problems


def test_the_texts_used_here_are_valid():
    flexarm.load_spec_text(SPEC)
    check_against_model(load_scenario_text(SCENARIO), model_of("canterbury_arm"), 3)


# 1. nesting
@pytest.mark.parametrize("depth", [500, 100000])
@pytest.mark.parametrize("open_,close", [("[", "]"), ("{a: ", "}")])
def test_1_deep_nesting_is_refused_with_its_line(tmp_path, capsys, depth, open_, close):
    text = SPEC.replace("mass: 0.2", "mass: " + open_ * depth + "1" + close * depth)
    check_fails(tmp_path, capsys, text, 8, f"nested deeper than {MAX_NESTING} levels",
                "chain[2].body.mass" if open_ == "[" else None)
    text = SCENARIO.replace("mu: 0.92", "mu: " + "[" * depth + "]" * depth)
    simulate_fails(tmp_path, capsys, text, 10, "nested deeper", "controller.mu")


def test_1_nesting_up_to_the_limit_is_only_a_type_error(tmp_path, capsys):
    # the root mapping is one level: MAX_NESTING - 1 lists under it still compose
    lists = MAX_NESTING - 1
    text = SPEC.replace("name: arm", "name: " + "[" * lists + "]" * lists)
    problems = check_fails(tmp_path, capsys, text, 1, "expected a string, got a list", "name")
    assert not any("nested" in p for p in problems)


# 2. control characters
@pytest.mark.parametrize("where,char,line", [
    ("comment", "\x07", 11), ("value", "\x00", 8), ("comment", "\x1b", 11), ("comment", "\x7f", 11),
    ("comment", "\x85", 11), ("comment", "\ufffe", 11)])
def test_2_control_characters_are_refused_with_their_line(tmp_path, capsys, where, char, line):
    text = (SPEC + "# a comment " + char + " here\n" if where == "comment"
            else SPEC.replace("mass: 0.2", "mass: 0.2" + char))
    kind = "control character" if char < "\xa0" else "character"
    check_fails(tmp_path, capsys, text, line, f"{kind} U+{ord(char):04X} is not allowed")


def test_2_control_characters_in_a_scenario(tmp_path, capsys):
    text = SCENARIO.replace("mu: 0.92", "mu: 0.92  # \x07")
    simulate_fails(tmp_path, capsys, text, 10, "control character U+0007 is not allowed")


# 3. tags
@pytest.mark.parametrize("old,new,line,key,tag", [
    ("mass: 0.2", "mass: !foo 1", 8, "chain[2].body.mass", "!foo"),
    ("mass: 0.2", "mass: !!python/object:os.system 1", 8, "chain[2].body.mass",
     "!!python/object:os.system"),
    ("payload: {", "payload: !!python/object/apply:os.system {", 10, "payload",
     "!!python/object/apply:os.system"),
    ("  - body:\n      name: beam", "  - body: !thing\n      name: beam", 5, "chain[2].body", "!thing"),
    ("mass: 0.2", "mass: !!binary AAAA", 8, "chain[2].body.mass", "!!binary"),
])
def test_3_unknown_tags_are_refused_at_their_line(tmp_path, capsys, old, new, line, key, tag):
    assert old in SPEC
    check_fails(tmp_path, capsys, SPEC.replace(old, new), line, f"unknown YAML tag '{tag}'", key)


def test_3_unknown_tags_in_a_scenario(tmp_path, capsys):
    text = SCENARIO.replace("mu: 0.92", "mu: !!python/name:os.system")
    simulate_fails(tmp_path, capsys, text, 10, "unknown YAML tag '!!python/name:os.system'",
                   "controller.mu")


def test_3_the_standard_tags_pass():
    text = (SPEC.replace("name: arm", "name: !!str arm").replace("mass: 0.2", "mass: !!float 0.2")
            .replace("modes: 2", "modes: !!int 2").replace("chain:", "chain: !!seq"))
    spec = flexarm.load_spec_text(text)
    assert spec.name == "arm" and spec.beams[0].mass == 0.2 and spec.beams[0].modes == 2


# 4. typed scalars that are not what their tag says
@pytest.mark.parametrize("old,new,line,key,message", [
    ("mass: 0.2", "mass: !!float abc", 8, "chain[2].body.mass", "'abc' is not a float"),
    ("modes: 2", "modes: !!int 1.5", 9, "chain[2].body.flexible.modes", "'1.5' is not an integer"),
    ("mass: 0.2", "mass: !!bool maybe", 8, "chain[2].body.mass", "'maybe' is not a boolean"),
    ("mass: 0.2", "mass: 2001-13-45", 8, "chain[2].body.mass", "'2001-13-45' is not a valid date"),
])
def test_4_bad_typed_scalars(tmp_path, capsys, old, new, line, key, message):
    check_fails(tmp_path, capsys, SPEC.replace(old, new), line, message, key)


def test_4_bad_typed_scalars_in_a_scenario(tmp_path, capsys):
    text = SCENARIO.replace("move_time: 3.0", "move_time: !!float abc")
    simulate_fails(tmp_path, capsys, text, 7, "'abc' is not a float", "trajectory.move_time")


# 5. numbers beyond float range, and non-finite numbers
@pytest.mark.parametrize("value", ["1" + "0" * 310, "-1" + "0" * 310, "1" + "0" * 5000, "1e400",
                                   "1.0e400", "-1e400", "!!float 1e400"])
def test_5_numbers_out_of_range(tmp_path, capsys, value):
    problems = check_fails(tmp_path, capsys, SPEC.replace("mass: 0.2", f"mass: {value}"), 8,
                           "number out of range", "chain[2].body.mass")
    assert all(len(p) < 400 for p in problems)   # a 5000-digit number is not echoed whole


def test_5_integers_out_of_range(tmp_path, capsys):
    text = SPEC.replace("modes: 2", "modes: 1" + "0" * 310)
    check_fails(tmp_path, capsys, text, 9, "number out of range", "chain[2].body.flexible.modes")
    text = SCENARIO.replace("sensing: {model: ideal}", "sensing: {model: ideal, seed: 1" + "0" * 310 + "}")
    simulate_fails(tmp_path, capsys, text, 13, "number out of range", "sensing.seed")


@pytest.mark.parametrize("value", [".inf", "-.inf", ".nan", ".NaN", "!!float inf"])
def test_5_non_finite_numbers_are_refused(tmp_path, capsys, value):
    check_fails(tmp_path, capsys, SPEC.replace("mass: 0.2", f"mass: {value}"), 8,
                "expected a finite number", "chain[2].body.mass")


# 6. missing keys carry the line of their parent mapping (its key's line), at every level
@pytest.mark.parametrize("old,new,line,key", [
    ("name: arm\n", "", 1, "name"),                                             # top level
    ("      mass: 0.2\n", "", 5, "chain[2].body.mass"),                          # a block entry
    ("{EI: 40.0, ", "{", 9, "chain[2].body.flexible.EI"),                       # a flow mapping
    ("flexible: {EI: 40.0, modes: 2, shape: clamped_free, damping_ratio: 0.01}",
     "flexible:\n        modes: 2\n        shape: clamped_free", 9,
     "chain[2].body.flexible.EI"),                                              # nested block
    ("  - joint: {name: j1, rotor_inertia: 0.1}", "  - joint:\n      rotor_inertia: 0.1", 3,
     "chain[0].joint.name"),
])
def test_6_missing_spec_keys_carry_their_parent_line(tmp_path, capsys, old, new, line, key):
    assert old in SPEC
    problems = check_fails(tmp_path, capsys, SPEC.replace(old, new), line, "missing required key",
                           key)
    assert not any(":0:" in p for p in problems)


@pytest.mark.parametrize("old,line,key,message", [
    ("  move_time: 3.0\n", 3, "trajectory.move_time", "missing required key"),
    ("name: hostile\n", 1, "name", "missing required key"),
    ("  Kd: [12.0, 16.0, 0.48]\n", 8, "controller.Kd", "needs Kd"),   # checked against the arm
])
def test_6_missing_scenario_keys_carry_their_parent_line(tmp_path, capsys, old, line, key, message):
    assert old in SCENARIO
    problems = simulate_fails(tmp_path, capsys, SCENARIO.replace(old, ""), line, message, key)
    assert not any(":0:" in p for p in problems)


# 7. adapt and Gamma are validated in every mode
ADAPT = "  adapt:\n    - link2.m\n    - link3.mxx\n  Gamma: [1.0, 2.0]\n"   # lines 13-16


@pytest.mark.parametrize("mode", ["fixed", "fixed_full", "adaptive"])
def test_7_adapt_names_are_checked_in_every_mode(tmp_path, capsys, mode):
    text = SCENARIO.replace("mode: fixed", f"mode: {mode}").replace("sensing:", ADAPT + "sensing:")
    simulate_fails(tmp_path, capsys, text, 15, "unknown parameter 'link3.mxx': did you mean "
                   "'link3.mx'?", "controller.adapt[1]")


@pytest.mark.parametrize("mode", ["fixed", "adaptive"])
def test_7_gamma_must_match_adapt_in_every_mode(tmp_path, capsys, mode):
    text = (SCENARIO.replace("mode: fixed", f"mode: {mode}")
            .replace("sensing:", ADAPT.replace("link3.mxx", "link3.mx").replace("1.0, 2.0", "1.0")
                     + "sensing:"))
    simulate_fails(tmp_path, capsys, text, 16, "expected one gain per adapted parameter (2), got 1",
                   "controller.Gamma")


def test_7_a_valid_adapt_list_is_accepted_and_ignored_in_a_fixed_mode():
    """The chosen behaviour: one scenario switches modes by its `mode` line alone."""
    text = SCENARIO.replace("sensing:", ADAPT.replace("link3.mxx", "link3.mx") + "sensing:")
    check_against_model(load_scenario_text(text), model_of("canterbury_arm"), 3)


# 8. everything else
@pytest.mark.parametrize("text,line,fragment", [
    ("- 1\n- 2\n", 1, "(top level): expected a mapping, got a list of 2"),
    ("hello\n", 1, "(top level): expected a mapping, got 'hello'"),
    ("", 1, "the spec is empty"),
    ("# only a comment\n\n", 1, "the spec is empty"),
    (SPEC + "---\nname: other\n", 11, "a second YAML document"),
    ("---\n" + SPEC + "---\n" + SPEC, 12, "a second YAML document"),
    (SPEC.replace("      name: beam", "\tname: beam"), 6, "tabs"),
    (SPEC.replace("name: arm", "name: arm\n1: x"), 2, "unknown key '1'"),
    (SPEC.replace("name: arm", "name: arm\n[a]: b"), 2, "keys must be plain names, got a list of 1"),
    (SPEC.replace("name: arm", "name: arm\n? {a: 1}\n: b"), 2, "keys must be plain names, got a mapping"),
    (SPEC.replace("name: arm", "name: arm\nname: again"), 2, "name: duplicate key"),
    (SPEC.replace("mass: 0.2", "mass: *nowhere"), 8, "found undefined alias 'nowhere'"),
])
def test_8_odd_documents(tmp_path, capsys, text, line, fragment):
    check_fails(tmp_path, capsys, text, line, fragment)


def test_8_a_scalar_scenario(tmp_path, capsys):
    simulate_fails(tmp_path, capsys, "42\n", 1, "(top level): expected a mapping, got '42'")


def test_8_a_file_that_is_not_utf8(tmp_path, capsys):
    text = SPEC.replace("name: arm", "name: arm  # \xb5m").encode("latin-1")
    check_fails(tmp_path, capsys, text, 1, "byte 0xb5 is not UTF-8")
    check_fails(tmp_path, capsys, b"\xff\xfe" + SPEC.encode("utf-16-le"), 1, "is not UTF-8")


def test_8_a_byte_order_mark_and_crlf_load(tmp_path):
    spec = flexarm.load_spec(_write(tmp_path, "\ufeff" + SPEC, "bom.yaml"))
    assert spec.name == "arm" and spec.payload.mass == 2.0
    spec = flexarm.load_spec(_write(tmp_path, "\ufeff" + SPEC.replace("\n", "\r\n"), "crlf.yaml"))
    assert spec.beams[0].flexible.EI == 40.0
    assert load_scenario(_write(tmp_path, "\ufeff" + SCENARIO, "s.yaml")).name == "hostile"


def test_8_aliases_load_and_report_at_the_alias(tmp_path, capsys):
    text = SPEC.replace("payload: {mass: 2.0", "extra_: &m [1, 2]\npayload: {mass: 2.0")
    spec = flexarm.load_spec_text(SPEC.replace("first_moment: 0.05", "first_moment: &fm 0.05")
                                  .replace("inertia: 0.05}", "inertia: *fm}"))
    assert spec.payload.inertia == 0.05
    # the value is written at the anchor (line 10), but used, wrongly, at the alias (line 11)
    check_fails(tmp_path, capsys, text.replace("mass: 2.0,", "mass: *m,"), 11,
                "expected a number, got a list of 2", "payload.mass")


def test_8_an_alias_bomb_is_refused(tmp_path, capsys):
    lines = ["lol_0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
    lines += [f"lol_{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 10)]
    text = SPEC.replace("name: arm", "name: arm\n" + "\n".join(lines))
    # 9 aliases of 10 nodes, 9 of 91, 9 of 820, 9 of 7381: the fifth level crosses the limit
    assert 9 * (10 + 91 + 820) < MAX_ALIAS_NODES < 9 * (10 + 91 + 820 + 7381)
    check_fails(tmp_path, capsys, text, 6, "aliases expand to more than")


def test_8_a_recursive_alias_is_refused(tmp_path, capsys):
    check_fails(tmp_path, capsys, SPEC.replace("mass: 0.2", "mass: &r [*r]"), 8,
                "recursive aliases are not allowed", "chain[2].body.mass[0]")


# the bundled files still load
@pytest.mark.parametrize("path", SPECS, ids=[p.stem for p in SPECS])
def test_bundled_specs_load(path):
    assert flexarm.load_spec(path).joints


# the arm each bundled scenario is written for (its file comment says so)
SCENARIO_ARMS = {"spatial_fixed": "spatial_3dof", "spatial_adaptive": "spatial_3dof",
                 "ur5_pose": "ur5_flexible"}


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_bundled_scenarios_load(path):
    scenario = load_scenario(path)
    model = model_of(SCENARIO_ARMS.get(path.stem, "canterbury_arm"))
    check_against_model(scenario, model, len(model.task.rows))


def test_a_rate_filter_cutoff_at_or_above_the_nyquist_rate_is_refused(tmp_path, capsys):
    """Above half the sample rate the Butterworth filter of the realistic sensing does not exist
    (the backends then disagreed: the C differentiated raw, the Python filtered)."""
    from flexarm.cli import main
    text = (ROOT / "robot_specs" / "scenarios" / "paper_fixed.yaml").read_text().replace(
        "sensing: {model: ideal}", "sensing:\n  model: realistic\n  rate_cutoff_hz: 100.0")
    path = tmp_path / "s.yaml"
    path.write_text(text)
    code = main(["simulate", str(ROOT / "robot_specs" / "canterbury_arm.yaml"), "--scenario", str(path)])
    err = capsys.readouterr().err
    line = next(i + 1 for i, l in enumerate(text.splitlines()) if "rate_cutoff_hz" in l)
    assert code == 2 and f"s.yaml:{line}: sensing.rate_cutoff_hz: 100 Hz must be below" in err
