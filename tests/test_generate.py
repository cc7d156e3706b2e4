"""`flexarm generate`: the file set, deterministic bytes, the manifest, atomic replacement, and
nothing written for a bad spec."""
from __future__ import annotations

import hashlib
import json

import pytest

from helpers import ROOT
from flexarm.cli import main
import flexarm

PAPER = str(ROOT / "robot_specs" / "canterbury_arm.yaml")
EXPECTED = {"canterbury_arm_model.h", "canterbury_arm_model.c", "canterbury_arm_model.py",
            "canterbury_arm_model.hpp", "canterbury_arm_verify.h", "canterbury_arm_verify.c",
            "canterbury_arm_control.h", "canterbury_arm_control.c", "canterbury_arm_control.py",
            "flexarm_control.h", "flexarm_control.c", "flexarm_controller.py", "CMakeLists.txt",
            "README.md", "example_main.c",
            "manifest.json"}


def _snapshot(directory):
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


def test_generate_writes_the_contract_files(tmp_path):
    out = tmp_path / "out"
    assert main(["generate", PAPER, "-o", str(out)]) == 0
    assert EXPECTED <= set(p.name for p in out.iterdir())


def test_output_is_deterministic_and_the_manifest_hashes_it(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["generate", PAPER, "-o", str(a)]) == 0
    assert main(["generate", PAPER, "-o", str(b)]) == 0
    assert _snapshot(a) == _snapshot(b)
    manifest = json.loads((a / "manifest.json").read_text())
    assert (a / "manifest.json").read_text() == json.dumps(manifest, indent=2, sort_keys=True) + "\n"
    assert manifest["spec"]["sha256"] == hashlib.sha256(open(PAPER, "rb").read()).hexdigest()
    assert manifest["version"] and manifest["real"] == "double"
    files = {p.name for p in a.iterdir()} - {"manifest.json"}
    assert set(manifest["files"]) == files
    for name, digest in manifest["files"].items():
        assert hashlib.sha256((a / name).read_bytes()).hexdigest() == digest
    for name in files:
        assert b"20" + b"26-" not in (a / name).read_bytes()   # no date stamp anywhere


def test_a_bad_spec_exits_2_and_leaves_outdir_as_it_was(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["generate", PAPER, "-o", str(out)]) == 0
    before = _snapshot(out)
    bad = tmp_path / "bad.yaml"
    bad.write_text(open(PAPER).read().replace("EI: 37.8, modes: 2", "EI: 37.8, modes: 0", 1))
    assert main(["generate", str(bad), "-o", str(out)]) == 2
    assert "chain[2].body.flexible.modes: expected an integer >= 1, got 0" in capsys.readouterr().err
    assert _snapshot(out) == before
    fresh = tmp_path / "fresh"
    assert main(["generate", str(bad), "-o", str(fresh)]) == 2
    assert not fresh.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_a_failure_while_writing_leaves_outdir_as_it_was(tmp_path, monkeypatch):
    out = tmp_path / "out"
    assert main(["generate", PAPER, "-o", str(out)]) == 0
    before = _snapshot(out)

    class Boom(Exception):
        pass

    import os
    real_fsync = os.fsync
    calls = []

    def failing_fsync(fd):      # the third file written fails (a full disk, say)
        calls.append(fd)
        if len(calls) == 3:
            raise Boom()
        return real_fsync(fd)

    monkeypatch.setattr(os, "fsync", failing_fsync)
    with pytest.raises(Boom):
        flexarm.generate(PAPER, out)
    monkeypatch.undo()
    assert _snapshot(out) == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_refuses_to_replace_a_foreign_directory(tmp_path, capsys):
    foreign = tmp_path / "mine"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("keep me")
    assert main(["generate", PAPER, "-o", str(foreign)]) == 2
    assert "refusing to replace" in capsys.readouterr().err
    assert (foreign / "notes.txt").read_text() == "keep me"


def test_verbose_shows_the_stages(tmp_path, capsys):
    assert main(["generate", PAPER, "-o", str(tmp_path / "o"), "-v"]) == 0
    err = capsys.readouterr().err
    for stage in ("loaded", "derived canterbury_arm", "lowered", "wrote"):
        assert stage in err


def test_the_emitted_cmake_project_builds(tmp_path):
    import shutil
    import subprocess
    out = tmp_path / "out"
    assert main(["generate", PAPER, "-o", str(out)]) == 0
    assert shutil.which("cmake"), "cmake is needed to build the emitted CMakeLists.txt"
    subprocess.run(["cmake", "-S", str(out), "-B", str(tmp_path / "build"), "-DCMAKE_BUILD_TYPE=Release"],
                   check=True, capture_output=True, text=True)
    subprocess.run(["cmake", "--build", str(tmp_path / "build")], check=True, capture_output=True,
                   text=True)
    assert (tmp_path / "build" / "libcanterbury_arm.a").is_file()
