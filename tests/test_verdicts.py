"""Every `flexarm simulate` run ends with an honest verdict (flexarm.sim.verdict): the paper's
fixed-gain run settles; the same run held to 1e-6 does not; runs whose energy grows without bound
are diverged at the sample where the growth starts (both backends agree on it), even when the
controller then stops them with a status; a soft beam bent past 10% of its length, or a plant
step past RK4's stability bound, is outside the model; a run that ends before its settling
window is too short to judge (exit 0). The verdict is in the summary, the JSON, the exit code,
the figures and the sweep's rows."""
from __future__ import annotations

import json
import re
from functools import lru_cache

import numpy as np
import pytest

from helpers import NEW_USER_ARM, PAPER_RK4, ROOT, model_of
from flexarm import derive, load_spec
from flexarm.cli import main
from flexarm.sim import verdict as V
from flexarm.sim.run import metrics, simulate
from flexarm.spec.scenario import load_scenario, load_scenario_text

PAPER = ROOT / "robot_specs" / "canterbury_arm.yaml"
FIXED = ROOT / "robot_specs" / "scenarios" / "paper_fixed.yaml"
# the paper's arm in the clamped-free shapes flexarm shipped it with before the paper's own
# (its fastest mode 95 Hz with the joints free, against 70 Hz): the slow growth and the coarse
# plant steps below were found on it, and they test the verdict, not the arm
PAPER_CLAMPED_FREE = PAPER.read_text().replace("shape: polynomial", "shape: clamped_free")

# the new user's move on helpers.NEW_USER_ARM: with Kp [20, 20], Kd [4, 4], mu 0.9 at 200 Hz it
# diverged within 35 ms on the old code, reported as a stop with status 19 half a second later
NEW_USER_MOVE = """\
name: new_user_move
duration: 4.0
sample_rate: 200.0
trajectory:
  kind: task_quintic
  start: [0, pi/2]
  end: [pi/4, pi/4]
  move_time: 2.0
controller:
  mode: fixed
  mu: 0.9
  Kp: [20.0, 20.0]
  Kd: [4.0, 4.0]
"""


def _fixed(*replacements):
    """The paper's fixed-gain scenario with RK4 at 1 kHz (helpers.PAPER_RK4, as these cases were
    found) and `replacements`."""
    text = FIXED.read_text()
    for old, new in PAPER_RK4 + replacements:
        assert old in text, old
        text = text.replace(old, new)
    return text


# the paper's arm with its gains 40 times the paper's: the loop is unstable and the energy grows
# by about 2.3x a sample, past 1000x the scale at sample 31; the inverse kinematics then finds
# the measured tip out of reach (status 19)
GAINS_40 = (("Kp: [420.0, 560.0, 16.8]", "Kp: [16800.0, 22400.0, 672.0]"),
            ("Kd: [12.0, 16.0, 0.48]", "Kd: [480.0, 640.0, 19.2]"))
# realistic sensing with an 8 Hz rate filter on PAPER_CLAMPED_FREE (there, above 5 Hz the second
# mode destabilises the mu-tip rate feedback): a slow, oscillating growth over seconds, never
# 1000x, stopped by status 19 once the energy is 10x to 80x the scale
FAST_FILTER = (("sensing: {model: ideal}", "sensing: {model: realistic, rate_cutoff_hz: 8.0}"),
               ("duration: 6.0", "duration: 10.0"))


def _write(directory, name, text):
    from pathlib import Path
    path = Path(directory) / name
    path.write_text(text)
    return str(path)


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("verdicts")
    return {
        "new_user": _write(d, "new_user.yaml", NEW_USER_ARM),
        "new_user_move": _write(d, "new_user_move.yaml", NEW_USER_MOVE),
        "tight": _write(d, "tight.yaml", _fixed(("duration: 6.0", "duration: 6.0\nsettle_tolerance: "
                                                  "[1e-6, 1e-6, 1e-6]"))),
        "gains40": _write(d, "gains40.yaml", _fixed(*GAINS_40)),
        "soft": _write(d, "soft.yaml", PAPER.read_text().replace("EI: 37.8", "EI: 1.0")),
        "mu0": _write(d, "mu0.yaml", _fixed(("mu: 0.92", "mu: 0.0"))),
        "paper_cf": _write(d, "paper_clamped_free.yaml", PAPER_CLAMPED_FREE),
        "substeps1": _write(d, "substeps1.yaml", _fixed(("substeps: 5 ", "substeps: 1 "))),
        "substeps2": _write(d, "substeps2.yaml", _fixed(("substeps: 5 ", "substeps: 2 "))),
        "dir": d,
    }


def _cli(capsys, spec, scenario, *extra, json_path=None):
    argv = ["simulate", str(spec), "--scenario", str(scenario), *map(str, extra)]
    if json_path:
        argv += ["--json", str(json_path)]
    code = main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    result = json.loads(json_path.read_text()) if json_path else None
    return code, out, err, result


def _last_line(out):
    return out.strip().splitlines()[-1]


def _energy(model, x):
    """E = 1/2 qd^T M qd + 1/2 q_e^T K_ee q_e, sample by sample (independently of the module)."""
    num, n, nj = model.numeric(), model.n, model.nj
    K = model.K[nj:, nj:]
    return np.array([0.5 * row[n:] @ num.mass_matrix(row[:n]) @ row[n:]
                     + 0.5 * row[nj:n] @ K @ row[nj:n] for row in x])


def _check_growth_start(run, *, hard=True):
    """The verdict's sample: before the first sample with E > 1000x the scale (hard) or before
    the stop (not hard), with E there within 10x the scale, and the growth above 10x right after
    it (counted from the last sample at which E was within the scale)."""
    v = run.verdict
    assert v.kind == V.DIVERGED
    scale, _ = V.energy_scale(run.plant_model or run.model, run.setup)
    ratio = _energy(run.model, run["x"]) / scale
    k = v.sample
    assert ratio[k] <= V.GROWTH_RATIO
    if hard:
        first_1000 = int(np.argmax(ratio > V.DIVERGED_RATIO))
        assert ratio[first_1000] > V.DIVERGED_RATIO and k < first_1000
    else:
        assert k < len(ratio) and ratio.max() < V.DIVERGED_RATIO
    assert ratio[k + 1] > V.GROWTH_RATIO          # the growth starts here: the next sample is past 10x
    return k, ratio


# -- settled, not settled, too short ------------------------------------------------------------

def test_the_papers_fixed_run_is_settled_exit_0(tmp_path, capsys):
    code, out, err, r = _cli(capsys, PAPER, FIXED, json_path=tmp_path / "m.json")
    assert code == 0
    assert r["verdict"] == "settled" and isinstance(r["verdict_sample"], int)
    assert r["status"] == 0 and r["status_text"] == "completed"
    line = _last_line(out)
    assert line.startswith(f"verdict: settled at sample {r['verdict_sample']} (t = ")
    assert r["verdict_reason"] in line
    # the settling time is before the window (4 s) and every row stays within from there
    run = simulate(model_of("canterbury_arm"), load_scenario(FIXED), "c")
    k = run.verdict.sample
    error = np.abs(run["rho"] - run["rho_d"])[k:]
    assert k * run.setup.dt < 4.0 and (error <= np.array(V.DEFAULT_SETTLE_TOLERANCE)).all()
    assert (np.abs(run["rho"] - run["rho_d"])[k - 1] > np.array(V.DEFAULT_SETTLE_TOLERANCE)).any()


def test_a_tolerance_of_1e_6_is_not_settled_exit_1(files, tmp_path, capsys):
    code, out, err, r = _cli(capsys, PAPER, files["tight"], json_path=tmp_path / "m.json")
    assert code == 1
    assert r["verdict"] == "not settled" and r["status"] == 0 and r["completed"]
    assert r["verdict_sample"] * 0.005 >= 4.0            # in the settling window
    # the row and by how much: phi is the worst relative to 1e-6, its largest error in the window
    found = re.search(r"the phi error is ([0-9.]+) mrad .* above its tolerance of 0\.001 mrad",
                      r["verdict_reason"])
    run = simulate(model_of("canterbury_arm"), load_scenario(files["tight"]), "c")
    window = run.t >= 4.0
    phi = np.abs(run["rho"] - run["rho_d"])[window, 2].max()
    assert found and float(found[1]) == pytest.approx(1e3 * phi, rel=5e-3)
    assert _last_line(out).startswith("verdict: not settled at sample ")
    assert err.strip().splitlines()[-1].startswith("flexarm: not settled at sample ")


def test_a_short_run_is_too_short_to_judge_exit_0(tmp_path, capsys):
    code, out, err, r = _cli(capsys, PAPER, FIXED, "--duration", "0.1", json_path=tmp_path / "m.json")
    assert code == 0
    assert r["verdict"] == "too short to judge" and r["verdict_sample"] is None
    assert "before the settling window starts at t = 4.000 s" in r["verdict_reason"]
    assert _last_line(out).startswith("verdict: too short to judge: the run ends at t = 0.100 s")


def test_a_start_at_a_singularity_is_stopped(tmp_path, capsys):
    scenario = _write(tmp_path, "s.yaml", _fixed(("start: [-pi/8, pi/4, 0]", "start: [-pi/8, 0, 0]")))
    code, out, err, r = _cli(capsys, PAPER, scenario, "--duration", "0.05", json_path=tmp_path / "m.json")
    assert code == 1 and r["verdict"] == "stopped" and r["verdict_sample"] == 0
    assert "(status 21)" in r["verdict_reason"] and "no growth" in r["verdict_reason"]


# -- diverged ----------------------------------------------------------------------------------

@lru_cache(maxsize=None)
def _run(spec, scenario, backend="c"):
    model = model_of("canterbury_arm") if spec == str(PAPER) else derive(load_spec(spec))
    return simulate(model, load_scenario(scenario), backend)


def test_the_new_users_arm_diverges_where_its_energy_starts_growing(files, tmp_path, capsys):
    run = _run(files["new_user"], files["new_user_move"])
    assert run.status == 19                                # what the old code reported
    k, ratio = _check_growth_start(run)
    assert k * run.setup.dt <= 0.035                        # "within 35 ms"
    code, out, err, r = _cli(capsys, files["new_user"], files["new_user_move"],
                             json_path=tmp_path / "m.json")
    assert code == 1 and r["verdict"] == "diverged" and r["verdict_sample"] == k
    assert r["status"] == 19 and "out of the arm's reach" in r["status_text"]
    assert "then the run stopped at sample" in r["verdict_reason"] and "(status 19)" in r["verdict_reason"]
    assert _last_line(out).startswith(f"verdict: diverged at sample {k} (t = {k * 0.005:.3f} s)")
    assert err.strip().splitlines()[-1].startswith(f"flexarm: diverged at sample {k}")


@pytest.mark.parametrize("case", ["new_user", "gains40"])
def test_the_c_and_python_backends_agree_on_the_divergence(files, case):
    """Past the start of the growth the two diverging runs part (the new user's stop at
    different samples), yet the verdict and its sample, computed from the log by the same code,
    agree."""
    spec, scenario = ((files["new_user"], files["new_user_move"]) if case == "new_user"
                      else (str(PAPER), files["gains40"]))
    c, py = _run(spec, scenario, "c"), _run(spec, scenario, "python")
    assert c.verdict.kind == py.verdict.kind == V.DIVERGED
    assert c.verdict.sample == py.verdict.sample
    assert metrics(c)["verdict_sample"] == metrics(py)["verdict_sample"]


def test_the_papers_arm_with_40x_gains_diverges(files):
    run = _run(str(PAPER), files["gains40"])
    k, ratio = _check_growth_start(run)
    assert run.status == 19 and 0 < k < len(run.t)
    assert "(status 19)" in run.verdict.reason


def test_a_slow_growth_stopped_by_a_status_is_diverged_at_its_start(files, tmp_path):
    """The energy never reaches 1000x: the run stopped (status 19) after it passed 10x, so the
    stop is the consequence; the growth starts where E first passed 10x the scale, not at a
    later dip below 10x."""
    scenario = _write(tmp_path, "fast_filter.yaml", _fixed(*FAST_FILTER))
    run = simulate(derive(load_spec(files["paper_cf"])), load_scenario(scenario), "c")
    assert run.status == 19
    k, ratio = _check_growth_start(run, hard=False)
    assert (ratio[:k + 1] <= V.GROWTH_RATIO).all()          # the first rise past 10x
    assert (ratio[k + 1:] > V.GROWTH_RATIO).sum() > 0.8 * (len(ratio) - k - 1)


# -- outside the model -------------------------------------------------------------------------

def test_a_soft_beam_bent_past_10_percent_is_outside_the_model(files, tmp_path, capsys):
    """EI 1 N m^2 on the paper's beams with mu = 0 (a loop stable for any flexibility): the run
    completes with tip deflections of hundreds of millimetres, which was reported as completed."""
    code, out, err, r = _cli(capsys, files["soft"], files["mu0"], json_path=tmp_path / "m.json")
    assert code == 1 and r["status"] == 0 and r["completed"]
    assert r["verdict"] == "outside the model"
    k = r["verdict_sample"]
    beam = re.search(r"beam (\w+)'s tip deflection passes 10% of its length", r["verdict_reason"])[1]
    model = derive(load_spec(files["soft"]))
    length = next(b.length for b in model.spec.beams if b.name == beam)
    run = simulate(model, load_scenario(files["mu0"]), "c")
    u = np.abs(run["x"][:, list(model.beam_coords[beam])] @ model.integrals[beam].psi_tip)
    assert u[k] > 0.1 * length and (u[:k] <= 0.1 * length).all()
    assert r["max_tip_deflection"][beam] > 0.5 * length     # the figure the old summary showed


def test_a_plant_step_past_rk4s_bound_is_outside_the_model(files, tmp_path, capsys):
    code, out, err, r = _cli(capsys, files["paper_cf"], files["substeps1"], json_path=tmp_path / "m.json")
    assert code == 1 and r["verdict"] == "outside the model" and r["verdict_sample"] == 0
    assert "RK4's stability bound" in r["verdict_reason"] and "omega h = 3.00" in r["verdict_reason"]
    warnings = [line for line in err.splitlines() if "warning: the plant step" in line]
    assert len(warnings) == 1 and "set substeps to 5 or more" in warnings[0]


def test_a_coarse_step_within_rk4s_bound_is_a_warning_only(files, tmp_path, capsys):
    """2 substeps: 4.2 steps per period of the 95 Hz mode, under the rule of 10 (a warning on
    stderr, one line; the clamped-free basis's warning aside) but within RK4's stability bound:
    the verdict is the run's."""
    code, out, err, r = _cli(capsys, files["paper_cf"], files["substeps2"], json_path=tmp_path / "m.json")
    warnings = [line for line in err.splitlines() if "warning" in line and "warning: basis" not in line]
    assert len(warnings) == 1 and "4.19 steps per period" in warnings[0]
    assert "95.43 Hz, joints free, at the start pose" in warnings[0]
    assert code == 0 and r["verdict"] == "settled"
    # the bundled scenario (5 substeps, 10.5 steps a period) has no warning
    code, out, err, r = _cli(capsys, PAPER, FIXED, "--duration", "0.05")
    assert "warning" not in err


# -- the scenario key, the figures, the sweep ---------------------------------------------------

def test_settle_tolerance_is_validated_with_its_line(tmp_path, capsys):
    for value, words in (("[0.001, 0.001]", "settle_tolerance: expected 3 values, one per "
                                            "controlled task row (x, y, phi), got 2"),
                         ("[0.001, -1, 0.002]", "settle_tolerance[1]: expected a number > 0"),
                         ("[0.001, 0.0, 0.002]", "settle_tolerance[1]: expected a number > 0"),
                         ("[0.001, .nan, 0.002]", "settle_tolerance[1]: expected a finite number"),
                         ("[]", "settle_tolerance: expected 3 values, one per controlled task "
                                "row (x, y, phi), got 0"),
                         ("0.001", "settle_tolerance: expected a list")):
        scenario = _write(tmp_path, "t.yaml", _fixed(("duration: 6.0",
                                                      f"duration: 6.0\nsettle_tolerance: {value}")))
        code = main(["simulate", str(PAPER), "--scenario", scenario, "--duration", "0.05"])
        err = capsys.readouterr().err
        assert code == 2 and f"t.yaml:6: {words}" in err, err
    # on a two-row arm the default has two rows, and a given one is used as given
    text = _fixed(("duration: 6.0", "duration: 6.0\nsettle_tolerance: [0.002, 0.003]"))
    sc = load_scenario_text(text, "two.yaml")
    assert list(V.settle_tolerance(sc, model_of("planar_2r"))) == [0.002, 0.003]
    assert list(V.settle_tolerance(load_scenario(FIXED), model_of("planar_2r"))) == [0.001, 0.001]
    assert list(V.settle_tolerance(load_scenario(FIXED), model_of("canterbury_arm"))) == \
        list(V.DEFAULT_SETTLE_TOLERANCE)


def test_the_figures_mark_the_verdict(files, tmp_path, monkeypatch):
    import matplotlib
    import matplotlib.figure
    matplotlib.use("Agg")
    from flexarm.sim.plots import write_plots
    saved = {}
    real = matplotlib.figure.Figure.savefig

    def keep(fig, path, *args, **kwargs):
        saved[str(path).rsplit("/", 1)[-1]] = fig
        return real(fig, path, *args, **kwargs)
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    run = _run(files["new_user"], files["new_user_move"])
    write_plots(run, tmp_path)
    label = f"diverged (sample {run.verdict.sample})"
    for name in ("tracking.png", "errors.png", "deflections.png"):
        axes = [ax for ax in saved[name].axes if ax.get_lines()]
        marks = [[line for line in ax.get_lines() if line.get_label() == label] for ax in axes]
        assert marks and all(len(m) == 1 for m in marks), name
        assert all(m[0].get_xdata()[0] == pytest.approx(run.verdict.sample * run.setup.dt)
                   for m in marks)


def test_the_sweep_rows_carry_the_verdict(tmp_path):
    from flexarm.sim import sweep as sw
    scenario = load_scenario_text(_fixed(("duration: 6.0", "duration: 0.2")), "short.yaml")
    spec = load_spec(PAPER)
    rows = [sw.run_point_isolated(spec, scenario, p) for p in ({"gain_scale": 1.0},
                                                               {"gain_scale": 1000.0})]
    assert [r["verdict"] for r in rows] == ["too short to judge", "diverged"]
    assert "verdict" in sw.COLUMNS and rows[1]["status"] == 23 and "status 23" in rows[1]["error"]
    assert sw.failed_row(scenario, {"mu": 0.5}, "boom")["verdict"] is None
