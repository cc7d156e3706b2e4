"""`flexarm simulate` on the runs that used to break it, on the paper's arm and scenario:
(A) runs that log no samples or stop early (a duration under one period, a start at a
singularity, absurd gains) report n/a and their status in words, and non-finite flags are usage
errors; (B) runs whose log or step count would be absurd are refused, with the figure, before
anything is allocated; (C) the C run advances in chunks (bit-identical to one call) so that
Ctrl-C stops it at once with the summary of what ran, exit 130."""
from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import PAPER_RK4, ROOT, model_of
from flexarm import pipeline
from flexarm.cli import main
from flexarm.sim import backends
from flexarm.sim.run import Interrupted, RunRefused, metrics, simulate
from flexarm.sim.setup import MAX_LOG_BYTES, make_setup, too_large
from flexarm.spec.scenario import load_scenario, load_scenario_text

PAPER = str(ROOT / "robot_specs" / "canterbury_arm.yaml")
FIXED = ROOT / "robot_specs" / "scenarios" / "paper_fixed.yaml"
ADAPTIVE = ROOT / "robot_specs" / "scenarios" / "paper_adaptive.yaml"


def _variant(tmp_path, old, new, name="variant.yaml", source=FIXED):
    """`source` with `old` replaced by `new`; the paper's fixed scenario at RK4's 1 kHz (the step
    these limits were written for, helpers.PAPER_RK4)."""
    text = source.read_text()
    if source == FIXED:
        for a, b in PAPER_RK4:
            text = text.replace(a, b)
    assert old in text
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return str(path)


def _cli(capsys, *args):
    code = main(["simulate", PAPER, *map(str, args)])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


# --- A: zero samples, early stops, non-finite flags ------------------------------------------

def test_a_run_shorter_than_one_period_reports_na(tmp_path, capsys):
    """--duration 0.001 at 200 Hz logs no sample: the summary crashed on None (TypeError)."""
    out_json, plots = tmp_path / "m.json", tmp_path / "plots"
    code, out, err = _cli(capsys, "--scenario", FIXED, "--duration", "0.001", "--json", out_json,
                          "--plots", plots)
    assert code == 0
    assert "0 samples" in out and "max tracking error" in out and "n/a" in out
    assert "max torque: n/a" in out and "b2 n/a" in out
    assert "status: completed (status 0) with no samples" in out
    assert "no figures written" in err and not plots.exists()
    result = json.loads(out_json.read_text())
    assert result["steps"] == 0 and result["max_tracking_error"] is None
    assert result["realtime_factor"] is None and result["max_tip_deflection"]["b2"] is None


def test_a_start_at_a_singularity_stops_with_its_status_in_words(tmp_path, capsys):
    """theta2 = 0 straightens the 3R arm: the controller refuses the first sample (status 21)."""
    scenario = _variant(tmp_path, "start: [-pi/8, pi/4, 0]", "start: [-pi/8, 0, 0]")
    out_json = tmp_path / "m.json"
    code, out, err = _cli(capsys, "--scenario", scenario, "--duration", "0.05", "--json", out_json)
    assert code == 1
    assert "status: stopped at sample 0 of 10" in out and "singular" in out and "(status 21)" in out
    assert err.strip().splitlines()[-1].startswith("flexarm: the run stopped at sample 0 of 10")
    result = json.loads(out_json.read_text())
    assert result["status"] == 21 and not result["completed"]
    assert "singular" in result["status_text"]
    # the Python backend stops at the same place, for the same reason
    python = simulate(model_of("canterbury_arm"), load_scenario(scenario), "python", duration=0.05)
    assert python.status == 21 and len(python.t) == 0 and metrics(python)["max_torque"] is None


def test_a_absurd_gains_stop_cleanly_and_the_json_stays_json(tmp_path, capsys):
    scenario = _variant(tmp_path, "Kp: [420.0, 560.0, 16.8]", "Kp: [1e300, 1e300, 1e300]")
    out_json = tmp_path / "m.json"
    code, out, _ = _cli(capsys, "--scenario", scenario, "--duration", "0.05", "--json", out_json)
    assert code == 1 and "status: stopped at sample" in out and "(status " in out
    result = json.loads(out_json.read_text())       # strict JSON: no NaN or Infinity in it
    assert result["status"] != 0 and result["steps"] < 10


def test_a_few_samples_make_a_summary_and_figures(tmp_path, capsys):
    plots = tmp_path / "plots"
    code, out, err = _cli(capsys, "--scenario", FIXED, "--duration", "0.01", "--plots", plots)
    assert code == 0 and "2 samples" in out and "status: completed (status 0), 2 samples" in out
    assert (plots / "tracking.png").is_file()


@pytest.mark.parametrize("flag,value", [("--mu", "nan"), ("--mu", "inf"), ("--duration", "inf"),
                                        ("--duration", "nan"), ("--duration", "-1")])
def test_a_non_finite_flags_are_usage_errors(flag, value, capsys):
    code, out, err = _cli(capsys, "--scenario", FIXED, f"{flag}={value}")
    assert code == 2 and flag in err and out == ""


# --- B: limits, before allocation -------------------------------------------------------------

def test_b_a_huge_duration_is_refused_with_the_figure_before_allocating(capsys, monkeypatch):
    """--duration 1e12 asked numpy for 8.5 PB (MemoryError), inf overflowed int()."""
    from flexarm.sim import run as sim_run

    def no_run(*args, **kwargs):
        raise AssertionError("the run was started")
    monkeypatch.setattr(sim_run, "run_c", no_run)
    monkeypatch.setattr(sim_run.pipeline, "render", no_run)
    code, out, err = _cli(capsys, "--scenario", FIXED, "--duration", "1e12")
    assert code == 2
    assert "the log would take 86.4 PB (200000000000000 samples x 54 x 8 bytes)" in err
    assert "the limit is 2 GB: shorten --duration or lower sample_rate" in err


def test_b_a_huge_sample_rate_or_substeps_count_is_refused_by_the_scenario(tmp_path, capsys):
    """sample_rate 1e9 (a 2.6 TB log) and substeps 10000 are typos, not uses: the scenario's bounds
    (100 kHz, 1000 RK4 steps per period) refuse them with their line."""
    for old, new, words in (("sample_rate: 200.0", "sample_rate: 1e9", "sample_rate: expected a number <= 100000"),
                            ("substeps: 5 ", "substeps: 10000 ", "substeps: expected an integer <= 1000")):
        scenario = _variant(tmp_path, old, new)
        code, _, err = _cli(capsys, "--scenario", scenario)
        assert code == 2 and words in err and "Traceback" not in err


def test_b_the_plant_step_count_is_bounded(tmp_path, capsys):
    scenario = _variant(tmp_path, "substeps: 5 ", "substeps: 1000 ")
    code, _, err = _cli(capsys, "--scenario", scenario, "--duration", "20000")
    assert code == 2
    assert "the run would take 4e9 plant RK4 steps (4000000 samples x 1000 substeps)" in err
    assert "the limit is 2e9 RK4 steps" in err
    # a DOP853 step costs three RK4 steps' time
    dop853 = _variant(tmp_path, "substeps: 5 ", "substeps: 400 ", name="dop853.yaml")
    Path(dop853).write_text(Path(dop853).read_text().replace("integrator: rk4", "integrator: dop853"))
    code, _, err = _cli(capsys, "--scenario", dop853, "--duration", "20000")
    assert code == 2
    assert "1.6e9 plant DOP853 steps (4000000 samples x 400 substeps, the time of 4.8e9 RK4 steps)" in err
    # the Python backend is bounded by its own (slower) step: 21000 s at 1 kHz RK4, 2.1e7 steps
    rk4 = _variant(tmp_path, "integrator: rk4", "integrator: rk4", name="rk4.yaml")
    code, _, err = _cli(capsys, "--scenario", rk4, "--duration", "21000", "--backend", "python")
    assert code == 2 and "python backend; the limit is 2e7" in err
    # a short run at 1000 substeps is fine
    code, out, _ = _cli(capsys, "--scenario", scenario, "--duration", "0.02")
    assert code == 0 and "4 samples" in out


def test_b_the_limits_leave_real_runs_alone():
    m = model_of("canterbury_arm")
    for path in (FIXED, ADAPTIVE):
        scenario = load_scenario(path)
        for backend in ("c", "python"):
            too_large(scenario, m, backend=backend)
        too_large(scenario, m, duration=3600.0)         # an hour of the paper's loop, in C
    scenario = load_scenario(FIXED)
    with pytest.raises(RunRefused, match="finite"):
        make_setup(dataclasses.replace(scenario, duration=float("inf")), m)
    with pytest.raises(RunRefused, match="finite"):
        make_setup(dataclasses.replace(scenario, sample_rate=float("nan")), m)
    hours = MAX_LOG_BYTES / (54 * 8) / 200 / 3600
    assert hours > 6


# --- C: chunked C run, Ctrl-C -------------------------------------------------------------------

def _realistic():
    text = FIXED.read_text().replace("sensing: {model: ideal}",
                                     "sensing: {model: realistic, encoder_counts: 65536, "
                                     "curvature_noise: 0.0005, seed: 3}")
    return load_scenario_text(text, "realistic.yaml")


@pytest.mark.parametrize("which", ["fixed", "realistic", "adaptive"])
def test_c_chunked_runs_are_bit_identical_to_one_call(which):
    """The controller state, the rate filters and x carry over between chunks exactly."""
    m = model_of("canterbury_arm")
    scenario = {"fixed": lambda: load_scenario(FIXED), "realistic": _realistic,
                "adaptive": lambda: load_scenario(ADAPTIVE)}[which]()
    setup = make_setup(scenario, m, duration=1.0)
    made = pipeline.render(m)
    x0 = np.concatenate([setup.theta0, np.zeros(m.ne), np.zeros(m.n)])
    status, done, whole = backends.run_c(made, made, setup, x0, chunk=0)
    assert status == 0 and done == 200
    for chunk in (7, 200, None):
        status, done, log = backends.run_c(made, made, setup, x0, chunk=chunk)
        assert status == 0 and done == 200
        assert np.array_equal(log, whole), chunk


def test_c_an_early_stop_inside_a_chunk_keeps_its_rows(tmp_path):
    scenario = load_scenario(_variant(tmp_path, "Kp: [420.0, 560.0, 16.8]",
                                      "Kp: [1e7, 1e7, 1e7]"))
    m = model_of("canterbury_arm")
    setup = make_setup(scenario, m, duration=2.0)
    made = pipeline.render(m)
    x0 = np.concatenate([setup.theta0, np.zeros(m.ne), np.zeros(m.n)])
    one = backends.run_c(made, made, setup, x0, chunk=0)
    chunked = backends.run_c(made, made, setup, x0, chunk=3)
    assert one[0] == chunked[0] and one[1] == chunked[1]
    assert np.array_equal(one[2], chunked[2])


def test_c_interrupt_between_chunks_keeps_the_partial_run(monkeypatch, tmp_path, capsys):
    """In-process: SIGINT arrives during the third chunk; the run stops after it."""
    calls = []
    real = backends._next_chunk

    def next_chunk(periods, elapsed):
        calls.append(periods)
        if len(calls) == 3:
            os.kill(os.getpid(), signal.SIGINT)
        return real(periods, elapsed)

    monkeypatch.setattr(backends, "_next_chunk", next_chunk)
    out_json = tmp_path / "m.json"
    code, out, err = _cli(capsys, "--scenario", FIXED, "--duration", "60", "--json", out_json)
    assert code == 130 and len(calls) == 3
    result = json.loads(out_json.read_text())
    assert result["interrupted"] and not result["completed"] and 0 < result["steps"] < 12000
    assert f"status: interrupted at sample {result['steps']} of 12000" in out
    assert "max tracking error" in out and "interrupted" in err
    # a library caller gets a KeyboardInterrupt carrying the partial run
    calls.clear()
    with pytest.raises(KeyboardInterrupt) as stop:
        simulate(model_of("canterbury_arm"), load_scenario(FIXED), "c", duration=60)
    assert isinstance(stop.value, Interrupted) and stop.value.run.interrupted
    assert 0 < len(stop.value.run.t) < 12000 and not metrics(stop.value.run)["completed"]


def test_c_interrupt_of_the_python_backend(monkeypatch, capsys):
    from flexarm import controller
    real, count = controller.Controller.control_step, []

    def control_step(self, *args):
        count.append(1)
        if len(count) == 50:
            raise KeyboardInterrupt
        return real(self, *args)

    monkeypatch.setattr(controller.Controller, "control_step", control_step)
    code, out, err = _cli(capsys, "--scenario", FIXED, "--duration", "10", "--backend", "python")
    assert code == 130 and "status: interrupted at sample 49 of 2000" in out


def test_c_ctrl_c_stops_a_long_run_at_once(tmp_path):
    """A real SIGINT to `python -m flexarm simulate` with a long run (about 5 s of C): it used
    to wait for the whole C call (seconds) and die with a traceback."""
    env = dict(os.environ, FLEXARM_CACHE=str(tmp_path / "cache"))
    base = [sys.executable, "-m", "flexarm", "simulate", PAPER, "--scenario", str(FIXED)]
    warm = subprocess.run(base + ["--duration", "0.05"], env=env, capture_output=True, text=True)
    assert warm.returncode == 0, warm.stderr
    child = subprocess.Popen(base + ["--duration", "3000", "--json", str(tmp_path / "m.json")],
                             env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert "derived" in child.stderr.readline()
        time.sleep(1.5)            # rendering the code, checking the cache: the run is under way
        sent = time.monotonic()
        child.send_signal(signal.SIGINT)
        out, err = child.communicate(timeout=30)
        elapsed = time.monotonic() - sent
    finally:
        child.kill()
    assert child.returncode == 130, err
    assert elapsed < 2.5, elapsed
    assert "Traceback" not in err
    assert "status: interrupted at sample" in out and "max tracking error" in out
    result = json.loads((tmp_path / "m.json").read_text())
    assert result["interrupted"] and 0 < result["steps"] < 600000
