"""Plausibility warnings: values a real arm does not have are warned about (with the file, line,
key and what was expected), not refused; --quiet silences them. Singular and degree-like poses
in `check` are warned about too."""
from __future__ import annotations

import pytest

from helpers import ROOT
from flexarm.cli import main

PAPER = (ROOT / "robot_specs" / "canterbury_arm.yaml").read_text()


def _variant(tmp_path, old, new):
    assert old in PAPER
    path = tmp_path / "arm.yaml"
    path.write_text(PAPER.replace(old, new, 1))
    return path


def _line(text, needle):
    return next(i + 1 for i, line in enumerate(text.splitlines()) if needle in line)


@pytest.mark.parametrize("old, new, key, words", [
    ("mass: 0.19\n", "mass: 190\n", "chain[2].body.mass", "kg/m"),                   # grams
    ("length: 0.392", "length: 500", "chain[2].body.length", "longer than any real arm"),
    ("EI: 37.8", "EI: 1e9", "chain[2].body.flexible.EI", "first clamped mode at"),
], ids=["mass in grams", "a 500 m link", "EI 1e9"])
def test_implausible_values_warn_with_their_line_and_what_was_expected(tmp_path, capsys, old, new, key, words):
    spec = _variant(tmp_path, old, new)
    assert main(["check", str(spec)]) == 0                   # a warning, not an error
    err = capsys.readouterr().err
    line = _line(spec.read_text(), new.strip())
    assert f"arm.yaml:{line}: warning: {key}:" in err and words in err and "expected" in err
    assert main(["check", str(spec), "--quiet"]) == 0
    assert "warning" not in capsys.readouterr().err


def test_a_mode_above_10_khz_warns(tmp_path, capsys):
    spec = _variant(tmp_path, "EI: 37.8", "EI: 1e9")
    main(["check", str(spec)])
    assert "has a mode at" in capsys.readouterr().err


def test_a_pose_in_degrees_and_a_singular_pose_warn(capsys):
    paper = str(ROOT / "robot_specs" / "canterbury_arm.yaml")
    assert main(["check", paper, "--pose", "30,45,0"]) == 0
    assert "angle 1 is 30 rad (1719 degrees)" in capsys.readouterr().err
    assert main(["check", paper, "--pose", "0.3,0,0.2"]) == 0
    out, err = capsys.readouterr()
    assert "kinematically singular" in err and "n/a (J_theta singular at this pose)" in out
    assert main(["check", paper, "--pose", "0.3,0,0.2", "-q"]) == 0
    assert "warning" not in capsys.readouterr().err


def test_the_bundled_arms_raise_no_warning(capsys):
    for spec in sorted((ROOT / "robot_specs").glob("*.yaml")):
        assert main(["check", str(spec)]) == 0
        assert "warning" not in capsys.readouterr().err, spec.name
