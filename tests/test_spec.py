"""The spec language: the bundled specs load, and every class of bad input is one SpecError whose
lines name the file, the line and the key path."""
from __future__ import annotations

import json
import re

import pytest

import flexarm
from helpers import ROOT, SMALL_ARM, SPECS
from flexarm.cli import main
from flexarm.spec import FlexibleBody, RigidBody, json_schema_text, load_spec_text

GOOD = SMALL_ARM


def errors_of(text):
    with pytest.raises(flexarm.SpecError) as info:
        load_spec_text(text, "arm.yaml")
    return info.value.problems


def one_error(text, line, path, fragment):
    problems = errors_of(text)
    expected_head = f"arm.yaml:{line}: {path}: " if path else f"arm.yaml:{line}: "
    matching = [p for p in problems if p.startswith(expected_head) and fragment in p]
    assert matching, f"no '{expected_head}...{fragment}' among {problems}"
    return problems


@pytest.mark.parametrize("path", SPECS, ids=[p.stem for p in SPECS])
def test_bundled_specs_load(path):
    spec = flexarm.load_spec(path)
    assert spec.joints and len(spec.sha256) == 64


def test_canterbury_arm_loads_as_written():
    spec = flexarm.load_spec(ROOT / "robot_specs" / "canterbury_arm.yaml")
    assert [j.name for j in spec.joints] == ["j1", "j2", "j3"]
    assert [b.name for b in spec.beams] == ["b2", "b5"]
    b2 = spec.beams[0]
    assert isinstance(b2, FlexibleBody) and b2.flexible.EI == 37.8 and b2.modes == 2
    assert spec.payload.mass == 8.66 and spec.payload.inertia == 0.48036


def test_defaults_are_the_dataclass_defaults():
    spec = load_spec_text(GOOD)
    hub = spec.chain[1]
    assert isinstance(hub, RigidBody) and hub.first_moment_y == 0.0 and hub.attachment == (0.1, 0.0)
    assert spec.gravity == (0.0, 0.0) and spec.end_effector.offset == (0.0, 0.0)


def test_zero_length_and_zero_mass_bodies_are_legitimate():
    text = GOOD.replace("length: 0.1, mass: 1.0, first_moment: 0.05, inertia: 0.01",
                        "length: 0.0, mass: 0.0")
    assert load_spec_text(text).chain[1].mass == 0.0


def test_plain_exponent_numbers_are_numbers():
    # PyYAML (YAML 1.1) reads an unquoted 4e1 as a string; the spec reads it as the number it is
    assert load_spec_text(GOOD.replace("EI: 40.0", "EI: 4e1")).beams[0].flexible.EI == 40.0


@pytest.mark.parametrize("old,new,line,path,fragment", [
    ("rotor_inertia: 0.1", "rotor_inertai: 0.1", 3, "chain[0].joint.rotor_inertai",
     "did you mean 'rotor_inertia'?"),
    ("first_moment: 0.05", "first_momnet: 0.05", 4, "chain[1].body.first_momnet",
     "did you mean 'first_moment'?"),
    ("payload: {mass", "paylod: {mass", 10, "paylod", "did you mean 'payload'?"),
    ("mass: 1.0", "mass: heavy", 4, "chain[1].body.mass", "expected a number"),
    ("modes: 2", "modes: 2.5", 9, "chain[2].body.flexible.modes", "expected an integer"),
    ("name: arm", "name: [a, b]", 1, "name", "expected a string"),
    ("length: 0.1", "length: -0.1", 4, "chain[1].body.length", ">= 0"),
    ("mass: 1.0", "mass: -1.0", 4, "chain[1].body.mass", ">= 0"),
    ("length: 0.5", "length: 0.0", 7, "chain[2].body.length", ">= 0.0001"),   # types.MIN_BEAM_LENGTH
    ("mass: 0.2", "mass: 0", 8, "chain[2].body.mass", ">= 1e-06"),            # types.MIN_BEAM_MASS
    ("EI: 40.0", "EI: -3", 9, "chain[2].body.flexible.EI", ">= 1e-06"),       # types.MIN_EI
    ("modes: 2", "modes: 0", 9, "chain[2].body.flexible.modes", ">= 1"),
    ("modes: 2", "modes: 500", 9, "chain[2].body.flexible.modes", "<= 20"),
    ("damping_ratio: 0.01", "damping_ratio: -0.1", 9, "chain[2].body.flexible.damping_ratio", ">= 0"),
    ("inertia: 0.01", "inertia: 0.001", 4, "chain[1].body", "unphysical rigid body"),
    ("inertia: 0.05}", "inertia: 0.001}", 10, "payload", "unphysical rigid body"),
    ("shape: clamped_free", "shape: clampedfree", 9, "chain[2].body.flexible.shape",
     "pick one of: polynomial, clamped_free, clamped_mass"),
    ("name: hub", "name: j1", 4, "chain[1].body.name", "duplicate name 'j1'"),
    ("name: hub", "name: J1", 4, "chain[1].body.name", "case-insensitively"),
    ("name: hub", "name: 2hub", 4, "chain[1].body.name", "not a safe C identifier"),
    ("name: hub", "name: hub-1", 4, "chain[1].body.name", "not a safe C identifier"),
    ("name: arm", "name: double", 1, "name", "C/C++ keyword"),
    ("name: j1,", "name: __j1,", 3, "chain[0].joint.name", "reserved in C"),
    ("  - joint: {name: j1, rotor_inertia: 0.1}\n", "", 2, "chain", "the chain has no joint"),
    ("  - joint: {name: j1, rotor_inertia: 0.1}", "  - link: {name: j1}", 3, "chain[0].link",
     "unknown key 'link'"),
    ("mass: 2.0, first", "mass: 2.0, mass: 3.0, first", 10, "payload.mass", "duplicate key"),
    ("payload: {mass", "gravity: [0, -9.81, 0, 1]\npayload: {mass", 10, "gravity", "two or three numbers"),
])
def test_each_bad_input_names_file_line_and_key(old, new, line, path, fragment):
    assert old in GOOD
    one_error(GOOD.replace(old, new, 1), line, path, fragment)


def test_malformed_yaml_is_a_spec_error():
    one_error(GOOD.replace("rotor_inertia: 0.1}", "rotor_inertia: 0.1"), 4, "", "malformed YAML")


def test_top_level_must_be_a_mapping():
    one_error("- 1\n- 2\n", 1, "(top level)", "expected a mapping")


def test_every_problem_is_reported_at_once():
    text = (GOOD.replace("rotor_inertia: 0.1", "rotor_inertai: 0.1")
                .replace("EI: 40.0", "EI: 0")
                .replace("inertia: 0.05}", "inertia: 0.001}"))
    problems = errors_of(text)
    assert len(problems) == 3
    assert [int(re.match(r"arm\.yaml:(\d+):", p).group(1)) for p in problems] == [3, 9, 10]


def test_cli_check_on_a_bad_spec_exits_2_without_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(GOOD.replace("EI: 40.0", "EI: 0"))
    assert main(["check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:9: chain[2].body.flexible.EI: expected a number >= 1e-06, got 0" in err
    assert "Traceback" not in err


def test_cli_check_on_a_missing_file_exits_2(tmp_path, capsys):
    assert main(["check", str(tmp_path / "nope.yaml")]) == 2
    assert "cannot read the spec" in capsys.readouterr().err


def test_published_schema_is_current():
    """robot_specs/flexarm-spec.schema.json is generated; regenerate it with
    `flexarm schema > robot_specs/flexarm-spec.schema.json`."""
    committed = (ROOT / "robot_specs" / "flexarm-spec.schema.json").read_text()
    assert committed == json_schema_text(), "schema out of date: run `flexarm schema`"
    schema = json.loads(committed)
    body = schema["properties"]["chain"]["items"]["oneOf"][1]["properties"]["body"]["oneOf"]
    assert body[1]["properties"]["flexible"]["properties"]["shape"]["enum"] == [
        "polynomial", "clamped_free", "clamped_mass"]
    assert schema["required"] == ["name", "chain"]
