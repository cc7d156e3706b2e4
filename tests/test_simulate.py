"""The paper's experiments in closed loop (robot_specs/scenarios/), on the emitted code: both
backends agree, the fixed-gain run settles below 1 mm, mu orders the residual vibration as the
paper says, adaptation improves cycle after cycle, and the README's main command works."""
from __future__ import annotations

import dataclasses
import json
from functools import lru_cache

import numpy as np
import pytest

from helpers import ROOT, model_of, relative_error
from flexarm import SpecError
from flexarm.cli import main
from flexarm.model.analysis import arm_frequencies
from flexarm.sim.integrators import STEPS_PER_PERIOD
from flexarm.sim.run import metrics, simulate
from flexarm.spec.scenario import load_scenario, load_scenario_text

PAPER = str(ROOT / "robot_specs" / "canterbury_arm.yaml")
FIXED = ROOT / "robot_specs" / "scenarios" / "paper_fixed.yaml"
ADAPTIVE = ROOT / "robot_specs" / "scenarios" / "paper_adaptive.yaml"
BACKENDS_AGREE = 1e-9


@lru_cache(maxsize=None)
def run(scenario_path, backend="c", mu=None, duration=None):
    return simulate(model_of("canterbury_arm"), load_scenario(scenario_path), backend, mu=mu,
                    duration=duration)


@pytest.mark.parametrize("scenario,duration", [(FIXED, 3.0), (ADAPTIVE, 2.0)], ids=["fixed", "adaptive"])
def test_c_and_python_backends_agree(scenario, duration):
    c, py = run(scenario, "c", duration=duration), run(scenario, "python", duration=duration)
    assert c.status == 0 and py.status == 0 and len(c.t) == len(py.t) == int(duration * 200)
    for key in ("tau", "x", "alpha_hat", "rho"):
        assert relative_error(c[key], py[key]) < BACKENDS_AGREE, key


def _realistic(counts, noise, cutoff_hz=None):
    cutoff = "" if cutoff_hz is None else f", rate_cutoff_hz: {cutoff_hz}"
    text = FIXED.read_text().replace("sensing: {model: ideal}",
                                     f"sensing: {{model: realistic, encoder_counts: {counts}, "
                                     f"curvature_noise: {noise}, seed: 3{cutoff}}}")
    return load_scenario_text(text, "realistic.yaml")


def test_realistic_sensing_backends_agree():
    """The same sensing pipeline in both backends. Quantisation is discontinuous, so rounding-level
    differences between the backends eventually flip an encoder count; with a step far below
    them (2^40 counts per turn) the two runs must agree as closely as with ideal sensing."""
    m = model_of("canterbury_arm")
    scenario = _realistic(2**40, 0.001)
    c, py = simulate(m, scenario, "c", duration=1.5), simulate(m, scenario, "python", duration=1.5)
    assert c.status == 0 and py.status == 0
    assert relative_error(c["tau"], py["tau"]) < BACKENDS_AGREE
    assert relative_error(c["rho_measured"], py["rho_measured"]) < BACKENDS_AGREE


def test_realistic_sensing_settles_with_the_filters_that_certify():
    """Quantised encoders, gauge noise, the cubic fit of eq. 51 and filtered differencing. The
    cubic is the bundled arm's own basis (x^2, x^3), so the measured tip follows the true one to
    the noise and the quantisation (a fraction of a millimetre). With 12 Hz rate filters, at
    which the paper's gains certify at the end pose (README, "Scenarios"), the fixed-gain loop
    settles below 1 mm; at the default 3 Hz, where the certificate finds the loop slowly
    unstable, it does not settle within the scenario's 6 s."""
    model = model_of("canterbury_arm")
    r = simulate(model, _realistic(65536, 0.0005, 12.0), "c", duration=8.0)
    assert r.status == 0 and r.verdict.kind == "settled"
    gap = np.abs(r["rho_measured"] - r["rho"])[:, :2].max()
    assert 1e-5 < gap < 1e-3
    assert max(metrics(r)["residual_error_after_motion"][:2]) < 1e-3
    slow = simulate(model, _realistic(65536, 0.0005), "c")
    assert slow.status == 0 and slow.verdict.kind == "not settled"
    assert max(metrics(slow)["residual_error_after_motion"][:2]) > 1e-3


@pytest.mark.parametrize("scenario", [FIXED, ADAPTIVE], ids=["fixed", "adaptive"])
def test_the_scenarios_plant_step_is_converged(scenario):
    """The bundled scenarios step the plant by DOP853 once a 5 ms period: the project's rule for
    it, 2 steps per period of the arm's fastest mode (joints free, at the start pose; RK4's is
    10). The reference is the same run with a 4x finer step: the tip path agrees within 1e-9 m
    over the whole run, closer than RK4's 1 kHz step (5 substeps, 4 times the evaluations) does."""
    model, sc = model_of("canterbury_arm"), load_scenario(scenario)
    assert sc.integrator == "dop853"
    fastest_hz = max(arm_frequencies(model, np.array(sc.trajectory.start))["joints_free"])
    assert sc.sample_rate * sc.substeps >= STEPS_PER_PERIOD[sc.integrator] * fastest_hz
    coarse = simulate(model, sc, "c")
    fine = simulate(model, dataclasses.replace(sc, substeps=4 * sc.substeps), "c")
    assert coarse.status == fine.status == 0
    tip_deviation = np.max(np.abs(coarse["rho"][:, :2] - fine["rho"][:, :2]))
    assert tip_deviation < 1e-9                                                  # m
    assert np.max(np.abs(coarse["tau"] - fine["tau"])) < 1e-5                    # N m, of up to 7.7
    rk4 = simulate(model, dataclasses.replace(sc, integrator="rk4", substeps=5), "c")
    assert tip_deviation < np.max(np.abs(rk4["rho"][:, :2] - fine["rho"][:, :2]))


def test_fixed_gain_run_settles_below_a_millimetre():
    r = metrics(run(FIXED))
    assert r["completed"] and r["steps"] == 1200
    residual = r["residual_error_after_motion"]
    assert max(residual[:2]) < 1e-3
    assert r["final_tracking_error"][0] < residual[0] + 1e-12
    assert all(v > 0 for v in r["max_tip_deflection"].values())


def test_mu_orders_the_residual_vibration_as_the_paper_says():
    """mu = 0.92 damps the vibration after the motion; at mu = 1 the modes are unobservable from
    the output and the residual vibration stays; at mu = 0 the tip is tracked poorly."""
    residual = {}
    for mu in (0.0, 0.92, 1.0):
        r = metrics(run(FIXED, mu=mu, duration=8.0))
        assert r["completed"]
        residual[mu] = np.hypot(*r["residual_error_after_motion"][:2])
    assert residual[1.0] > 5 * residual[0.92]
    assert residual[0.0] > 5 * residual[0.92]


def test_adaptation_improves_and_the_estimates_settle():
    r = run(ADAPTIVE)
    result = metrics(r)
    rms = result["cycle_rms_position_error"]
    assert len(rms) == 8
    assert rms[-1] < rms[0] / 3
    assert all(b < a for a, b in zip(rms, rms[1:]))
    period = 6.0
    alpha = r["alpha_hat"][:, r.setup.adapt == 1]
    first = (r.t >= 0) & (r.t < period)
    last = (r.t >= 7 * period)
    change_first = np.abs(alpha[first][-1] - alpha[first][0]).sum()
    change_last = np.abs(alpha[last][-1] - alpha[last][0]).sum()
    assert change_last < 0.2 * change_first
    assert set(result["parameter_estimates_final"]) == set(result["parameter_values"])


def test_simulate_cli_writes_json_and_plots(tmp_path, capsys):
    out, plots = tmp_path / "fixed.json", tmp_path / "plots"
    assert main(["simulate", PAPER, "--scenario", str(FIXED), "--json", str(out),
                 "--plots", str(plots)]) == 0
    printed = capsys.readouterr().out
    assert "residual error 1 s after motion" in printed
    result = json.loads(out.read_text())
    for key in ("max_tracking_error", "final_tracking_error", "residual_error_after_motion",
                "max_tip_deflection", "max_torque", "wall_time_s", "realtime_factor"):
        assert key in result
    names = sorted(p.name for p in plots.iterdir())
    assert names == ["deflections.png", "errors.png", "rates.png", "torques.png", "tracking.png"]
    assert all((plots / n).stat().st_size > 10000 for n in names)


def test_adaptive_cli_plots_the_estimates(tmp_path):
    plots = tmp_path / "plots"
    assert main(["simulate", PAPER, "--scenario", str(ADAPTIVE), "--duration", "12",
                 "--plots", str(plots), "--json", str(tmp_path / "a.json")]) == 0
    assert {"parameters.png", "cycles.png"} <= {p.name for p in plots.iterdir()}
    result = json.loads((tmp_path / "a.json").read_text())
    assert len(result["cycle_rms_position_error"]) == 2


def test_bad_scenarios_are_spec_errors(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text(FIXED.read_text().replace("start: [-pi/8, pi/4, 0]", "start: [-pi/8, pi/4]")
                   .replace("Kd: [12.0", "Kdd: [12.0"))
    assert main(["simulate", PAPER, "--scenario", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "Kdd" in err and "did you mean 'Kd'?" in err
    bad.write_text(FIXED.read_text().replace("start: [-pi/8, pi/4, 0]", "start: [-pi/8, pi/4]"))
    assert main(["simulate", PAPER, "--scenario", str(bad)]) == 2
    line = 1 + next(i for i, text in enumerate(FIXED.read_text().splitlines()) if "start:" in text)
    assert f"{bad}:{line}: trajectory.start: expected 3 joint angles" in capsys.readouterr().err
    text = ADAPTIVE.read_text().replace("link3.mx, rotor1.I", "link3.mxx, rotor1.I")
    with pytest.raises(SpecError, match="unknown parameter 'link3.mxx'"):
        simulate(model_of("canterbury_arm"), load_scenario_text(text, "a.yaml"), "c")


def test_the_readme_main_command_runs(tmp_path):
    """The README's main command, as written (the plots directory moved into tmp_path)."""
    import re
    import shlex
    import subprocess
    readme = (ROOT / "README.md").read_text()
    line = next(l for l in readme.splitlines() if "flexarm simulate robot_specs" in l)
    command = shlex.split(re.sub(r"^pip install -e \. && ", "", line))
    command = [str(tmp_path / a) if a.startswith("plots") else a for a in command]
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "residual error 1 s after motion" in done.stdout
    assert (tmp_path / "plots" / "tracking.png").is_file()
    assert json.loads((tmp_path / "plots" / "paper_fixed.json").read_text())["completed"]


def test_an_unwritable_output_is_a_message_not_a_traceback(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    assert main(["simulate", PAPER, "--scenario", str(FIXED), "--duration", "0.1",
                 "--json", str(blocker / "out.json")]) == 2      # a bad path: bad input
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1].startswith("flexarm: ") and "Traceback" not in err


def test_the_readme_figures_of_backend_agreement_under_realistic_sensing():
    """README: with the rig's 65536-count encoders the backends agree until quantisation first
    rounds a count differently (rounding-level differences in the plant decide it), then their
    tip paths differ by up to 0.2 mm and their residual errors by up to 0.05 mm (observed on the
    paper's fixed run: 0.045 mm and 0.007 mm); with 2^40 counts they agree to 1e-9 m (observed
    1.4e-11 m)."""
    m = model_of("canterbury_arm")
    fine = simulate(m, _realistic(2**40, 0.0005), "c"), simulate(m, _realistic(2**40, 0.0005), "python")
    assert np.abs(fine[0]["rho"] - fine[1]["rho"]).max() < 1e-9
    rig = simulate(m, _realistic(65536, 0.0005), "c"), simulate(m, _realistic(65536, 0.0005), "python")
    assert all(r.status == 0 for r in rig)
    assert np.abs(rig[0]["rho"] - rig[1]["rho"]).max() < 2e-4
    residual = [np.array(metrics(r)["residual_error_after_motion"][:2]) for r in rig]
    assert np.abs(residual[0] - residual[1]).max() < 5e-5
