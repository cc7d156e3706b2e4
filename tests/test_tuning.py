"""`flexarm tune` (flexarm.tuning): gains chosen from the model, certified by the spectral radius of
the sampled closed loop linearised at rest, and checked against simulation, the reference here:

* on the paper's arm the tuned gains certify, decay faster than the paper's hand-tuned ones on the
  same grid, and do at least as well in the paper's fixed-gain experiment (max error, residual
  error 1 s after the motion; the paper's gains run in the same test);
* on other arms (the bundled two-link flexible arm, a random payload-carrying 3-joint arm) the
  tuned scenario certifies and settles;
* 10x the tuned K_d on an arm with a light joint is refused by the certificate and its run is
  diverged with a nonzero exit code, its energy growing by the certificate's rho^2 a sample, the
  verdict where that energy reaches the motion's scale;
* the certificate's spectral radius is the growth (or decay) rate the simulation shows;
* `flexarm generate` emits the tuned gains as the defaults, and says where they came from.
"""
from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np
import pytest

from helpers import NEW_USER_ARM, ROOT, generate, import_module, model_of
from flexarm import derive, load_spec
from flexarm.cli import main
from flexarm.sim.run import metrics, simulate
from flexarm.sim.verdict import energy_scale
from flexarm.spec.scenario import load_scenario, load_scenario_text
from flexarm.tuning import motion
from flexarm.tuning.certificate import Grid, closed_loop, grid_point, spectral_radius
from flexarm.tuning.defaults import tuned_defaults
from flexarm.tuning.report import gains_of_scenario
from flexarm.tuning.synthesis import tune

PAPER = ROOT / "robot_specs" / "canterbury_arm.yaml"
FIXED = ROOT / "robot_specs" / "scenarios" / "paper_fixed.yaml"



def random_arm(seed) -> str:
    """A planar 3-joint arm that carries a heavy payload (the paper's kind of arm): a light hub and
    a flexible link per joint, drawn from the ranges of lightweight arms (no gravity: the paper's
    laws leave (1 - mu) of a static sag)."""
    rng = np.random.default_rng(seed)
    lines = [f"name: random_tuned_{seed}", "chain:"]
    for j in range(3):
        lines.append(f"  - joint: {{name: j{j + 1}, rotor_inertia: {rng.uniform(0.05, 0.5):.4f}}}")
        m = rng.uniform(0.1, 0.5)
        lines.append(f"  - body: {{name: hub{j + 1}, length: 0.05, mass: {m:.4f}, "
                     f"first_moment: {m * 0.025:.5f}, inertia: {m * 0.002:.6f}}}")
        lines.append(f"  - body: {{name: link{j + 1}, length: {rng.uniform(0.25, 0.5):.4f}, "
                     f"mass: {rng.uniform(0.1, 0.4):.4f}, flexible: {{EI: {rng.uniform(30, 120):.3f}, "
                     f"modes: 2, shape: clamped_mass, damping_ratio: {rng.uniform(0.01, 0.03):.4f}}}}}")
    pm = rng.uniform(4.0, 10.0)
    lines.append(f"payload: {{mass: {pm:.4f}, first_moment: {pm * 0.05:.4f}, inertia: {pm * 0.01:.5f}}}")
    return "\n".join(lines) + "\n"


def _tune(tmp_path, spec, *extra):
    out, js = tmp_path / "tuned.yaml", tmp_path / "tuned.json"
    code = main(["tune", str(spec), "-o", str(out), "--json", str(js), *map(str, extra)])
    return code, out, (json.loads(js.read_text()) if js.exists() else None)


@pytest.fixture(scope="module")
def paper_tuned(tmp_path_factory):
    d = tmp_path_factory.mktemp("paper_tuned")
    code, scenario, report = _tune(d, PAPER, "--scenario", FIXED)
    assert code == 0
    return scenario, report


def test_paper_arm_tune_certifies_and_beats_the_papers_gains(paper_tuned):
    scenario_path, r = paper_tuned
    cert = r["certificate"]
    for key in ("max_spectral_radius", "worst_pose", "worst_payload_scale", "poses", "payload_scales"):
        assert key in cert
    assert cert["certified"] and cert["max_spectral_radius"] < 1.0
    assert cert["payload_scales"] == [0.5, 1.0, 2.0]
    # mu in [0, 1): mu >= 1 is not passive even when the payload dominates (the theory's bound)
    assert 0.0 <= r["mu"] < 1.0
    p = r["passivity_deficit"]
    assert p["mu"] == r["mu"] and len(p["deficit"]) == len(cert["payload_scales"])
    assert all(d <= 0.0 for d in p["deficit"])

    model = model_of("canterbury_arm")
    tuned = load_scenario(scenario_path)
    paper = load_scenario(FIXED)
    # the same experiment (the scenario keeps the paper's trajectory, rate, steps and duration)
    assert tuned.trajectory == paper.trajectory and tuned.duration == paper.duration
    assert np.allclose(np.array(tuned.controller.Kp, float), r["Kp"])

    # the paper's gains on the same grid certify too, but decay more slowly
    grid = Grid(model.spec, model, 200.0, cert["poses"], cert["payload_scales"], "fixed")
    paper_cert = grid.certify(gains_of_scenario(model, paper))
    assert paper_cert.certified and paper_cert.max_spectral_radius > cert["max_spectral_radius"]

    m_tuned, m_paper = metrics(simulate(model, tuned)), metrics(simulate(model, paper))
    assert m_tuned["verdict"] == "settled" and m_paper["verdict"] == "settled"
    for row in range(3):
        assert m_tuned["max_tracking_error"][row] <= m_paper["max_tracking_error"][row]
        assert m_tuned["residual_error_after_motion"][row] <= m_paper["residual_error_after_motion"][row]


def test_the_scenario_reads_back_and_the_json_holds_the_gains(paper_tuned):
    scenario_path, r = paper_tuned
    text = scenario_path.read_text()
    assert "largest spectral radius" in text and "flexarm tune" in text
    s = load_scenario(scenario_path)
    assert s.controller.mode == "fixed" and s.controller.mu == r["mu"]
    assert np.allclose(np.array(s.controller.Kd, float), r["Kd"])
    assert np.allclose(np.array(s.controller.Kp, float), np.array(s.controller.Kp, float).T)


@pytest.mark.parametrize("arm", ["two_link_flexible", "random"])
def test_tuned_gains_certify_and_settle(tmp_path, arm):
    if arm == "random":
        spec = tmp_path / "random.yaml"
        spec.write_text(random_arm(12))
    else:
        spec = ROOT / "robot_specs" / f"{arm}.yaml"
    code, scenario, report = _tune(tmp_path, spec)
    assert code == 0 and report["certificate"]["certified"]
    assert main(["simulate", str(spec), "--scenario", str(scenario), "--json",
                 str(tmp_path / "run.json")]) == 0
    run = json.loads((tmp_path / "run.json").read_text())
    assert run["verdict"] == "settled", run["verdict_reason"]


LIGHT_JOINT_RATE = 2000.0   # Hz: the first of 2, 5, 10 x 200 Hz at which the light-joint arm tunes


def test_no_certified_gains_is_an_error_in_words_with_a_rate_that_works(tmp_path, capsys):
    spec = tmp_path / "new_user.yaml"
    spec.write_text(NEW_USER_ARM)
    code, scenario, _ = _tune(tmp_path, spec)
    err = capsys.readouterr().err
    assert code == 1 and not scenario.exists()
    assert "no gains of the search certify" in err and "Traceback" not in err
    # the rate the hint names does certify
    hinted = re.search(r"--sample-rate (\d+)", err)
    assert hinted and float(hinted.group(1)) == LIGHT_JOINT_RATE
    code, scenario, report = _tune(tmp_path, spec, "--sample-rate", hinted.group(1))
    assert code == 0 and report["certificate"]["certified"]


def test_ten_times_the_tuned_kd_on_the_light_joint_arm_is_refused_and_diverges(tmp_path, capsys):
    spec_path = tmp_path / "new_user.yaml"
    spec_path.write_text(NEW_USER_ARM)
    code, scenario_path, report = _tune(tmp_path, spec_path, "--sample-rate", LIGHT_JOINT_RATE)
    assert code == 0 and report["certificate"]["certified"]
    model = derive(load_spec(spec_path))
    tuned = load_scenario(scenario_path)
    bad_kd = tuple(tuple(10 * v for v in row) for row in tuned.controller.Kd)
    bad = dataclasses.replace(tuned, controller=dataclasses.replace(tuned.controller, Kd=bad_kd),
                              duration=2.0)
    grid = Grid(model.spec, model, bad.sample_rate, report["certificate"]["poses"],
                report["certificate"]["payload_scales"], "fixed")
    cert = grid.certify(gains_of_scenario(model, bad))
    assert not cert.certified
    start_radius = spectral_radius(grid.points[0][1], gains_of_scenario(model, bad))
    assert start_radius > 1.0

    bad_path = tmp_path / "bad.yaml"
    text = scenario_path.read_text()
    text = text.replace(f"  Kd: {_matrix_text(tuned.controller.Kd)}", f"  Kd: {_matrix_text(bad_kd)}")
    text = text.replace(f"duration: {tuned.duration:g}", "duration: 2")
    bad_path.write_text(text)
    assert load_scenario(bad_path).controller.Kd == bad_kd
    capsys.readouterr()
    exit_code = main(["simulate", str(spec_path), "--scenario", str(bad_path), "--json",
                      str(tmp_path / "bad.json")])
    result = json.loads((tmp_path / "bad.json").read_text())
    assert exit_code != 0 and result["verdict"] == "diverged"
    # the energy grows by rho^2 a sample while the motion is small (the linear range), and the
    # verdict is at the sample where the growing mode's energy reaches the motion's own scale
    run = simulate(model, bad)
    energy = _energy(model, run["x"])
    scale, _ = energy_scale(model, run.setup)
    linear = [k for k in range(1, len(energy) - 1) if 1e-12 * scale < energy[k] < 1e-2 * scale]
    assert len(linear) >= 3
    per_sample = np.median([math.log(energy[k + 1] / energy[k]) for k in linear])
    assert abs(per_sample - 2 * math.log(start_radius)) < 0.1 * 2 * math.log(start_radius)
    reaches = int(np.argmax(energy > scale))
    assert abs(result["verdict_sample"] - reaches) <= 2


def _energy(model, x):
    """E = 1/2 qd^T M qd + 1/2 q_e^T K_ee q_e, sample by sample."""
    num, n, nj = model.numeric(), model.n, model.nj
    K = model.K[nj:, nj:]
    return np.array([0.5 * row[n:] @ num.mass_matrix(row[:n]) @ row[n:]
                     + 0.5 * row[nj:n] @ K @ row[nj:n] for row in x])


def _matrix_text(m):
    from flexarm.tuning.report import _matrix
    return _matrix(np.array(m, dtype=float))


HOLD = """\
name: hold
duration: {duration}
sample_rate: 200.0
substeps: 5
trajectory: {{kind: joint_quintic, start: [-0.39269908169872414, 0.7853981633974483, 0.0],
             end: [-0.39269808169872414, 0.7853991633974483, 0.000001], move_time: 0.5}}
controller: {{mode: fixed, mu: {mu}, Kp: {Kp}, Kd: {Kd}}}
"""


@pytest.mark.parametrize("case", ["tuned", "unstable"])
def test_the_spectral_radius_is_the_growth_rate_of_the_simulation(case):
    """A 1 urad move on the paper's arm, then holding still: from the end of the move on, the
    sampled deviation from the end point (joint angles, elastic coordinates and their rates) of
    the nonlinear simulation is the certificate's linear loop x_{k+1} = A x_k run from the same
    sample, to 1e-3 of its size while it stays within 20 times its start (beyond, the quadratic
    terms of the dynamics show), so that it grows or decays as A's eigenvalues, rho the largest
    (the tuned gains, and the same with mu = 0.99, past the edge; several modes of these gains
    have nearly the same rho, so no single envelope shows it alone)."""
    model = model_of("canterbury_arm")
    tuned = tune(model.spec, model, 200.0, trajectory=load_scenario(FIXED).trajectory).gains
    g = tuned if case == "tuned" else dataclasses.replace(tuned, mu=0.99)
    end = np.array([-0.39269808169872414, 0.7853991633974483, 0.000001])
    point = grid_point(model, model, end, 1.0, 1 / 200.0, "fixed")
    rho = spectral_radius(point, g)
    assert (rho < 1.0) == (case == "tuned")
    A = closed_loop(point, g)
    text = HOLD.format(duration=6.0, mu=g.mu, Kp=g.Kp.tolist(), Kd=g.Kd.tolist())
    run = simulate(model, load_scenario_text(text))
    x = run["x"]
    n, nj = model.n, model.nj
    dev = np.concatenate([x[:, :nj] - end, x[:, nj:n], x[:, n:]], axis=1)
    k0 = 100                                   # the move ends at 0.5 s
    predicted, worst, size = dev[k0].copy(), 0.0, 0.0
    start = np.abs(dev[k0]).max()
    for k in range(k0 + 1, len(dev)):
        predicted = A @ predicted
        if np.abs(predicted).max() > 20 * start:     # the linear range (the unstable one) ends
            break
        worst = max(worst, np.abs(dev[k] - predicted).max())
        size = max(size, np.abs(predicted).max())
    assert k - k0 > 300
    assert worst < 1e-3 * size, (worst, size)
    # the deviation grows or decays at A's rate: over the run at most rho^k times its start
    growth = np.abs(dev[k - 1]).max() / start
    assert (growth > 10) if case == "unstable" else (growth < 1e-2)


def test_generate_emits_the_tuned_gains_as_defaults(tmp_path):
    model = model_of("canterbury_arm")
    d = tuned_defaults(model)
    expected = tune(model.spec, model, 200.0, trajectory=motion.default_trajectory(model))
    assert d.certified
    assert np.allclose(np.reshape(d.Kp, (3, 3)), expected.gains.Kp)
    assert np.allclose(np.reshape(d.Kd, (3, 3)), expected.gains.Kd) and d.mu == expected.gains.mu
    made = generate(model, tmp_path / "out")
    header = (made.outdir / "canterbury_arm_control.h").read_text()
    assert "Tuned by `flexarm tune`" in header
    assert f"{expected.certificate.max_spectral_radius:.6f}" in header
    py = import_module(made.outdir / "canterbury_arm_control.py", "canterbury_arm_control_tuned")
    p = py.ControlParams()
    assert np.allclose(p.Kp, expected.gains.Kp) and p.mu == expected.gains.mu and p.dt == 1 / 200.0
    assert not np.allclose(p.Kp, np.eye(3))


@pytest.mark.parametrize("argv, words", [
    (["--payload-range", "2:1"], "need 0 < LO <= HI"),
    (["--payload-range", "x"], "expected LO:HI"),
    (["--sample-rate", "nan"], "--sample-rate"),
])
def test_bad_arguments_are_errors_in_words(tmp_path, capsys, argv, words):
    code = main(["tune", str(PAPER), "-o", str(tmp_path / "t.yaml"), *argv])
    err = capsys.readouterr().err
    assert code == 2 and words in err and "Traceback" not in err
    assert not (tmp_path / "t.yaml").exists()


def test_adaptive_tuning_certifies_and_beats_the_papers_adaptive_gains(tmp_path):
    """--mode adaptive on the paper's arm, keeping the paper's adaptive scenario (two of its
    eight moves, the estimates from zero): Lambda, K_d and Gamma certified with the estimates at
    zero and converged, and a smaller tracking error in every cycle and after the motion than
    with the paper's adaptive gains (neither settles in two moves: the estimates still learn)."""
    adaptive = ROOT / "robot_specs" / "scenarios" / "paper_adaptive.yaml"
    short = tmp_path / "short.yaml"
    short.write_text(adaptive.read_text().replace("moves: 8", "moves: 2").replace("duration: 48.0",
                                                                                   "duration: 12.0"))
    code, scenario, report = _tune(tmp_path, PAPER, "--mode", "adaptive", "--scenario", short)
    assert code == 0 and report["certificate"]["certified"] and report["mode"] == "adaptive"
    assert len(report["Gamma"]) == len(report["adapt"]) and "Lambda" in report
    s = load_scenario(scenario)
    assert s.controller.mode == "adaptive" and s.controller.initial == "zero"
    model = model_of("canterbury_arm")
    tuned, paper = metrics(simulate(model, s)), metrics(simulate(model, load_scenario(short)))
    assert tuned["verdict"] in ("settled", "not settled")
    assert all(a < b for a, b in zip(tuned["cycle_rms_position_error"], paper["cycle_rms_position_error"]))
    assert all(a < b for a, b in zip(tuned["residual_error_after_motion"], paper["residual_error_after_motion"]))


REALISTIC_HOLD = """\
name: hold_realistic
duration: 30.0
sample_rate: 200.0
substeps: 5
trajectory: {{kind: joint_quintic, start: {start}, end: {end}, move_time: 0.5}}
controller: {{mode: fixed, mu: 0.92, Kp: [420.0, 560.0, 16.8], Kd: [12.0, 16.0, 0.48]}}
sensing: {{model: realistic, rate_cutoff_hz: {hz}, encoder_counts: 1099511627776}}
"""


@pytest.mark.parametrize("hz", [3.0, 8.0])
def test_the_realistic_sensings_certificate_is_the_simulated_growth(hz):
    """The paper's gains under the rig's sensing (rates by differencing through the Butterworth
    filter, the tip from the gauges' cubic fit; 2^40-count encoders so that quantisation does not
    hide the linear behaviour), holding the paper's end pose after a 1 urad move: the certificate
    with the filters' states has the growth rate the simulation shows. Both are unstable there,
    the 3 Hz filter slowly (the paper's 6 s run ends before the growth shows)."""
    from flexarm.spec.scenario import SensingSpec
    from flexarm.tuning.certificate import rate_filter_of
    model = model_of("canterbury_arm")
    start = [math.pi / 8, 7 * math.pi / 16, math.pi / 3]
    end = [start[0] + 1e-6, start[1], start[2]]
    scenario = load_scenario_text(REALISTIC_HOLD.format(start=start, end=end, hz=hz))
    f = rate_filter_of(SensingSpec(model="realistic", rate_cutoff_hz=hz), 200.0)
    rho = spectral_radius(grid_point(model, model, np.array(end), 1.0, 1 / 200.0, "fixed", f),
                          gains_of_scenario(model, scenario))
    assert rho > 1.0
    run = simulate(model, scenario)
    x = run["x"]
    dev = np.abs(np.concatenate([x[:, :model.nj] - end, x[:, model.nj:]], axis=1)).max(axis=1)
    k = np.arange(400, len(dev) - 100, 100)       # 0.5 s windows from 2 s on, until a stop
    peaks = np.array([dev[i:i + 100].max() for i in k])
    inside = peaks < 1e-1
    slope = np.polyfit(k[inside], np.log(peaks[inside]), 1)[0]
    assert abs(slope - math.log(rho)) < 0.1 * math.log(rho)


def test_a_torque_limit_bounds_the_bandwidth(tmp_path):
    """joint.torque_limit: the PD may ask at most the limit for a 10 mm task error, so a small
    limit on the wrist lowers the bandwidth bound below the elastic-mode one, and says so."""
    spec_path = tmp_path / "limited.yaml"
    spec_path.write_text(PAPER.read_text().replace("{name: j3, rotor_inertia: 0.0161}",
                                                   "{name: j3, rotor_inertia: 0.0161, torque_limit: 0.05}"))
    spec = load_spec(spec_path)
    assert spec.joints[2].torque_limit == 0.05
    model = derive(spec)
    limited = tune(spec, model, 200.0)
    free = tune(model_of("canterbury_arm").spec, model_of("canterbury_arm"), 200.0)
    assert "j3's torque limit (0.05 N m)" in limited.bound_reason
    assert limited.bandwidth_bound < free.bandwidth_bound and limited.certificate.certified
    # the bound itself: |J^T Lambda_t e| w^2 at most the limit for a 10 mm error in any one row
    from flexarm.tuning.certificate import task_inertia
    theta = np.array(motion.default_trajectory(model).start)
    L = task_inertia(model.numeric(), theta, [0, 1, 2], model.parameter_values)
    J = model.numeric().jacobians(np.concatenate([theta, np.zeros(model.ne)]))[0]
    assert np.abs(J.T @ L)[2].max() * 0.01 * limited.bandwidth_bound ** 2 == pytest.approx(0.05)


def test_null_damping_is_validated_with_its_line(tmp_path, capsys):
    """One value per joint, each >= 0: errors name the scenario's file, line and key."""
    text = FIXED.read_text().replace("  mu: 0.92\n", "  mu: 0.92\n  null_damping: [1.0, -2.0]\n")
    scenario = tmp_path / "bad.yaml"
    scenario.write_text(text)
    line = text.splitlines().index("  null_damping: [1.0, -2.0]") + 1
    code = main(["simulate", str(PAPER), "--scenario", str(scenario)])
    err = capsys.readouterr().err
    assert code == 2 and f"bad.yaml:{line}: controller.null_damping: expected 3 values" in err
    assert "each value must be >= 0" in err and "Traceback" not in err


def test_with_gravity_the_adaptive_estimates_are_states_of_the_certified_loop(tmp_path):
    """The pendulum hangs in gravity: at rest the regressor is Y_g(theta) != 0, so the estimates
    move at first order (eq. 49) and feed back through Y_g alpha, an integral action. The
    certificate carries them: the tuned Gamma certifies, 10^4 times it on the first moments (the
    parameters gravity sees) does not, and so it goes in simulation, holding the end pose after
    a 1 urad move with the estimates starting at the arm's values, where the certificate
    linearises (from zero estimates the run can end at other estimates, the motion not telling
    the inertias apart)."""
    pendulum = ROOT / "robot_specs" / "pendulum.yaml"
    code, scenario_path, report = _tune(tmp_path, pendulum, "--mode", "adaptive")
    assert code == 0 and report["certificate"]["certified"]
    model = model_of("pendulum")
    tuned = load_scenario(scenario_path)
    end = tuned.trajectory.end[0]
    hold = dataclasses.replace(
        tuned, duration=4.0, settle_time=1.0,
        trajectory=dataclasses.replace(tuned.trajectory, start=(end - 1e-6,), end=(end,), move_time=0.5),
        controller=dataclasses.replace(tuned.controller, initial="true"))
    scale = [1e4 if name in ("link1.mx", "link1.my") else 1.0 for name in hold.controller.adapt]
    fast = dataclasses.replace(hold, controller=dataclasses.replace(
        hold.controller, Gamma=tuple(g * k for g, k in zip(hold.controller.Gamma, scale))))
    for scenario, stable in ((hold, True), (fast, False)):
        grid = Grid(model.spec, model, scenario.sample_rate, [np.array([end])], [1.0], "adaptive")
        assert grid.certify(gains_of_scenario(model, scenario)).certified == stable
        verdict = metrics(simulate(model, scenario))["verdict"]
        assert verdict == ("settled" if stable else "diverged")


def test_every_bundled_arm_tunes_or_is_refused_in_words(tmp_path, capsys):
    """The spinning beam (one joint, a spatial arm's default task: the tip's position, three rows)
    ended in numpy's traceback; it is refused in words that name the task and its fix, with
    exit 1, and its emitted defaults say the same. (The other bundled arms tune: the table of
    the README and test_tuned_gains_certify_and_settle.)"""
    spec = ROOT / "robot_specs" / "spinning_beam.yaml"
    assert main(["tune", str(spec), "-o", str(tmp_path / "t.yaml")]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and not (tmp_path / "t.yaml").exists()
    assert "1 joint(s) and its task 3 rows (x, y, z)" in err and "`task:`" in err
    defaults = tuned_defaults(model_of("spinning_beam"))
    assert not defaults.certified and any("task 3 rows" in line for line in defaults.provenance)
