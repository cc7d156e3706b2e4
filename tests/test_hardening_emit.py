"""Hardening of generation: hostile file names inject nothing into any emitted language or build,
a spec that validates generates finite code (structural cases are spec errors with their line),
OUTDIR is replaced in one step and never loses a user's file, and the emitted Python reports the
C's status codes where Python's math would raise."""
from __future__ import annotations

import importlib.util
import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from helpers import ROOT, STRICT, CControl, CModel, compile_shared, eigen_include, generate, get, model_of
from helpers import set_fields
import flexarm
from flexarm.cli import main
from flexarm.emit import output

PENDULUM = (ROOT / "robot_specs" / "pendulum.yaml").read_text()
SENTINEL = "INJECTED"
HOSTILE_NAMES = [
    'p"""\nimport os; open("INJECTED", "w").close()\n""".yaml',         # a Python docstring
    "a\nexecute_process(COMMAND touch INJECTED)\n#.yaml",                # CMake
    "b\n#error injected\n#define main injected\n.yaml",                    # C, C++ comments
    "c\\",                                                                # a line continuation
    "d$(touch INJECTED)`touch INJECTED`.yaml",                           # shells
    "e<?xml &amp; ]]> \x1b[31m.yaml",                                     # XML, a terminal
    "\u00fcn\u00efc\u00f6de \u2028.yaml",                                 # Unicode line separator
]


def _write_spec(directory, name):
    path = directory / name
    path.write_text(PENDULUM)
    return path


@pytest.mark.parametrize("name", HOSTILE_NAMES, ids=range(len(HOSTILE_NAMES)))
def test_a_hostile_file_name_runs_nothing_in_any_emitted_language(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    spec = _write_spec(tmp_path, name)
    out = tmp_path / "out"
    assert main(["generate", str(spec), "-o", str(out)]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["spec"]["source"] == name          # JSON's own escaping keeps the name exact
    for path in out.iterdir():
        if path.name == "manifest.json":
            continue
        text = path.read_text(encoding="utf-8")
        for line in text.splitlines():
            assert not line.lstrip().startswith(("import os", "execute_process", "#error")), path.name
        assert "\x1b" not in text and "\u2028" not in text and "$(" not in text, path.name
    # Python: importing runs every module-level statement
    for module in ("pendulum_model", "pendulum_control"):
        spec_ = importlib.util.spec_from_file_location(f"hostile_{module}", out / f"{module}.py")
        spec_.loader.exec_module(importlib.util.module_from_spec(spec_))
    # C and C++ with the strict flags, and the CMake project configured
    subprocess.run(["cc", *STRICT, "-c", "-I", str(out), *[str(p) for p in out.glob("*.c")]],
                   check=True, capture_output=True, text=True, cwd=tmp_path)
    (tmp_path / "use.cpp").write_text('#include "pendulum_model.hpp"\nint main() { return 0; }\n')
    subprocess.run(["c++", "-std=c++17", "-Wall", "-Wextra", "-Werror", "-I", str(out), "-I",
                    eigen_include(), "-c", str(tmp_path / "use.cpp"), "-o", str(tmp_path / "use.o")],
                   check=True, capture_output=True, text=True, cwd=tmp_path)
    assert shutil.which("cmake"), "cmake is needed to configure the emitted CMakeLists.txt"
    subprocess.run(["cmake", "-S", str(out), "-B", str(tmp_path / "build")], check=True,
                   capture_output=True, text=True, cwd=tmp_path)
    assert not (tmp_path / SENTINEL).exists() and not (out / SENTINEL).exists()


# -- a spec that validates generates finite code ------------------------------------------------

FINAL_JOINT = """name: endjoint
chain:
  - joint: {name: j1}
  - body: {name: b1, length: 0.5, mass: 0.3, flexible: {EI: 5.0, modes: 2}}
  - joint: {name: j2, rotor_inertia: 0.01}
payload: {mass: 0.5, inertia: 0.001}
"""
MOVES_NOTHING = """name: bare
chain:
  - joint: {name: j1, rotor_inertia: 0.1}
  - body: {name: b1, length: 0.5, mass: 1.0, first_moment: 0.25, inertia: 0.1}
  - joint: {name: j2}
  - body: {name: b2, length: 0.3, mass: 0.0}
"""


@pytest.mark.parametrize("text, line, words", [
    (FINAL_JOINT, 5, "sits on the end effector"),
    (MOVES_NOTHING, 5, "no inertia"),
], ids=["joint on the end effector", "joint moving nothing"])
def test_a_structurally_singular_arm_is_a_spec_error_with_its_line(text, line, words, tmp_path, capsys):
    """Found by fuzzing: these passed `check` and emitted `w16 = -inf; w35 = nan;` (the solves of
    the payload-dominated model, the LDL^T pivot of a joint with nothing to move)."""
    spec = tmp_path / "arm.yaml"
    spec.write_text(text)
    for command in (["check", str(spec)], ["generate", str(spec), "-o", str(tmp_path / "out")]):
        assert main(command) == 2
        err = capsys.readouterr().err
        assert f"arm.yaml:{line}:" in err and words in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


# -- OUTDIR replaced in one step, nothing of a user's lost ---------------------------------------

PAPER = str(ROOT / "robot_specs" / "pendulum.yaml")


def test_replacing_an_output_is_one_exchange(tmp_path, monkeypatch):
    out = tmp_path / "out"
    assert main(["generate", PAPER, "-o", str(out)]) == 0
    calls = []
    real = output._exchange

    def spy(a, b):
        calls.append(real(a, b))
        return calls[-1]

    monkeypatch.setattr(output, "_exchange", spy)
    monkeypatch.setattr(os, "rename", lambda *a: pytest.fail("two renames: OUTDIR would be missing"))
    assert main(["generate", PAPER, "-o", str(out)]) == 0
    assert calls == [True]
    assert (out / "manifest.json").is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_temporaries_of_a_killed_writer_are_removed_and_a_live_ones_kept(tmp_path):
    out = tmp_path / "out"
    dead = tmp_path / ".out.tmp-999999999-x1"
    live = tmp_path / f".out.tmp-{os.getppid()}-x2"
    for folder in (dead, live):
        folder.mkdir()
        (folder / "pendulum_model.c").write_text("half written")
    assert main(["generate", PAPER, "-o", str(out)]) == 0
    assert not dead.exists() and live.exists()


def test_a_symlinked_output_replaces_its_target_and_keeps_the_link(tmp_path, capsys):
    target = tmp_path / "real"
    assert main(["generate", PAPER, "-o", str(target)]) == 0
    link = tmp_path / "link"
    link.symlink_to(target)
    assert main(["generate", PAPER, "-o", str(link)]) == 0
    assert link.is_symlink() and (target / "manifest.json").is_file()
    dangling = tmp_path / "dangling"
    dangling.symlink_to(tmp_path / "nowhere")
    assert main(["generate", PAPER, "-o", str(dangling)]) == 2
    assert "symbolic link to nothing" in capsys.readouterr().err


def test_bad_output_paths_are_refused_before_any_work(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(flexarm.pipeline, "render",
                        lambda *a, **k: pytest.fail("the work started before the path was checked"))
    a_file = tmp_path / "file"
    a_file.write_text("x")
    assert main(["generate", PAPER, "-o", str(a_file)]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert main(["generate", PAPER, "-o", str(a_file / "out")]) == 2
    assert "not a writable folder" in capsys.readouterr().err
    readonly = tmp_path / "readonly"
    readonly.mkdir()
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if str(p) == str(readonly) else real_access(p, mode))
    assert main(["generate", PAPER, "-o", str(readonly / "out")]) == 2
    assert "not a writable folder" in capsys.readouterr().err


def test_a_file_the_manifest_does_not_list_is_never_deleted(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["generate", PAPER, "-o", str(out)]) == 0
    (out / "notes.txt").write_text("mine")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert main(["generate", PAPER, "-o", str(out)]) == 2
    assert "notes.txt" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


# -- the emitted Python gives the C's statuses on hostile numbers --------------------------------

@pytest.fixture(scope="module")
def paper(tmp_path_factory):
    made = generate(model_of("canterbury_arm"), tmp_path_factory.mktemp("hostile_numbers") / "arm")
    out = made.outdir
    lib = compile_shared(out, ["canterbury_arm_model.c", "canterbury_arm_control.c"], "arm")
    spec = importlib.util.spec_from_file_location("hostile_numbers_control", out / "canterbury_arm_control.py")
    py = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(py)
    return CControl(lib, made.kernels), py, CModel(lib, made.kernels)


def test_python_kernels_compute_on_with_infinities_as_the_c_does(paper):
    """cos(inf) raises in Python's math and is NaN in C: the Python kernel returns NaN, and
    forward dynamics the C's status."""
    c, py, cm = paper
    q = np.array([0.3, np.inf, 0.1, 0.0, 0.0, 0.0, 0.0])
    assert np.all(np.isnan(py.model.mass_matrix(py.model.Params(), q))) and np.any(np.isnan(cm("mass_matrix", q)))
    assert np.all(np.isnan(py.model.tip_pose(py.model.Params(), q))) and np.any(np.isnan(cm("tip_pose", q)))
    with pytest.raises(py.model.ModelError) as error:
        py.model.forward_dynamics(py.model.Params(), q, np.zeros(7), np.zeros(3))
    assert error.value.code == py.model.ERR_NONFINITE_INPUT


def test_trajectory_point_reports_non_finite_results(paper):
    """Huge but finite end points overflow to infinity: both report ERR_NONFINITE_RESULT and a
    zero desired point, where the C used to return OK with infinities."""
    c, py, cm = paper
    huge = [1e308, -1e308, 1e308]
    for kind in (py.TRAJ_TASK_QUINTIC, py.TRAJ_JOINT_QUINTIC):
        tr = py.Trajectory(kind, huge, [-v for v in huge], 1.0)
        status, d = py.trajectory_point(tr, 0.5)
        assert status == py.ERR_NONFINITE_RESULT and np.all(d.rho == 0)
        tr_c = set_fields(c.Trajectory(), kind=kind, start=huge, end=[-v for v in huge],
                          move_time=1.0, rest_time=0.0, moves=1)
        status, d_c = c.trajectory_point(tr_c, 0.5)
        assert status == py.ERR_NONFINITE_RESULT and np.all(get(d_c.rho) == 0)


def test_controller_step_on_overflowing_inputs_gives_the_c_status(paper):
    c, py, cm = paper
    p_py, p_c = py.ControlParams(), c.default_params()
    p_py.Kd = 1e10 * np.eye(3)
    set_fields(p_c, Kd=p_py.Kd)
    meas = py.Measurement([0.2, 0.9, 0.1], [1e200, 1e200, 1e200], [0.5, 0.4, 1.2], [1e300, 1e300, 1e300])
    des = py.Desired([0.5, 0.4, 1.2])
    s_py = py.ControlState()
    assert py.control_init(p_py, s_py, meas.theta) == 0
    status_py, tau_py = py.control_step(p_py, s_py, 0.0, meas, des)
    _, s_c = c.init(p_c, meas.theta)
    m_c = set_fields(c.Measurement(), theta=meas.theta, thetadot=meas.thetadot, rho=meas.rho,
                     rhodot=meas.rhodot, q_e=meas.q_e, q_edot=meas.q_edot)
    d_c = set_fields(c.Desired(), rho=des.rho, rhodot=des.rhodot, rhoddot=des.rhoddot)
    status_c, tau_c = c.step(p_c, s_c, 0.0, m_c, d_c)
    assert status_py == status_c != 0
    assert np.all(tau_py == 0) and np.all(tau_c == 0) and s_py.steps == 0 and s_c.steps == 0




def test_a_read_only_output_is_refused_before_anything_is_written(tmp_path, monkeypatch, capsys):
    """The old code swapped the new output in and only then failed to delete the read-only old
    one (exit 1, a temporary folder left behind). As root every folder is writable, so the
    permission is taken from os.access, which the check asks."""
    out = tmp_path / "out"
    assert main(["generate", PAPER, "-o", str(out)]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if str(p) == str(out) else real_access(p, mode))
    assert main(["generate", PAPER, "-o", str(out)]) == 2
    assert "is read-only" in capsys.readouterr().err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
