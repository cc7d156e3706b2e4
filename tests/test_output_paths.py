"""Every command checks its output paths before any work: a file where a folder goes (or the
reverse), a folder that cannot be written, or a path under a file: exit 2 with the path and the
reason, and nothing computed (the model is never derived)."""
from __future__ import annotations

import pytest

import flexarm
from helpers import ROOT
from flexarm.cli import main

SPEC = str(ROOT / "robot_specs" / "canterbury_arm.yaml")
SCENARIO = str(ROOT / "robot_specs" / "scenarios" / "paper_fixed.yaml")


@pytest.fixture
def no_work(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("the work started before the output path was checked")
    monkeypatch.setattr(flexarm, "derive", refuse)
    monkeypatch.setattr(flexarm.pipeline, "render", refuse)


@pytest.mark.parametrize("make, args, words", [
    ("file", ["simulate", SPEC, "--scenario", SCENARIO, "--plots", "{p}"], "exists and is not a folder"),
    ("dir", ["simulate", SPEC, "--scenario", SCENARIO, "--json", "{p}"], "is a folder; give a file name"),
    ("file", ["simulate", SPEC, "--scenario", SCENARIO, "--json", "{p}/m.json"], "is not a writable folder"),
    ("file", ["sweep", SPEC, "--scenario", SCENARIO, "--grid", "mu=0.9", "-o", "{p}"], "not a directory"),
    ("file", ["generate", SPEC, "-o", "{p}"], "not a directory"),
    ("file", ["generate", SPEC, "-o", "{p}/out"], "is not a writable folder"),
], ids=["simulate --plots FILE", "simulate --json DIR", "simulate --json under a file",
        "sweep -o FILE", "generate -o FILE", "generate -o under a file"])
def test_a_bad_output_path_exits_2_before_any_work(tmp_path, capsys, no_work, make, args, words):
    target = tmp_path / "target"
    if make == "file":
        target.write_text("mine")
    else:
        target.mkdir()
    code = main([a.replace("{p}", str(target)) for a in args])
    err = capsys.readouterr().err
    assert code == 2 and words in err and "Traceback" not in err
    if make == "file":
        assert target.read_text() == "mine"
