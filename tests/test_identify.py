"""`flexarm identify` (generator/identify.py): the payload of a simulated rigid 2R arm identified
from a noisy log of a closed-loop run, the refusal of logs that do not excite the values, and the
errors of bad logs.

Where the expected values come from: the truth is the payload PLANT_PAYLOAD that the simulated
plant carries (flexarm.sim.run.simulate's plant_params; the controller is told it too, so that
it tracks), which differs from the spec's (0.8 kg, (0.04, 0) kg m, 0.004 kg m^2); the base
parameters' truth is base_map @ alpha(PLANT_PAYLOAD) (Model.rigid_parameters). planar_2r is a
rigid arm, so the rigid regressor is its exact model: the only errors are the noise we add, with
the levels of NOISE, seeded.

The intervals' coverage, measured once over 200 noise seeds of the exciting log (too slow for a
test): each 95% interval held the truth in 95% to 100% of them (the rate noise enters the
regressor, and the intervals err on the wide side), in 93% to 97% with torque noise alone. One
seed is asserted here.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from helpers import ROOT, model_of
from flexarm.cli import main
from flexarm.identify import design_filter
from flexarm.sim.run import simulate
from flexarm.spec.runtime import split_vector
from flexarm.spec.scenario import load_scenario_text

SPEC = str(ROOT / "robot_specs" / "planar_2r.yaml")
# the plant's payload, in Model.runtime order: mass (kg), first moment x, y (kg m), inertia
# about the payload frame's origin (kg m^2)
PLANT_PAYLOAD = np.array([1.3, 0.09, -0.03, 0.012])
# Gaussian noise added to the log, per column: a 16-bit encoder's step (rad), a rate sensor's
# noise (rad/s), a torque estimate's (N m, against torques up to 25 N m)
NOISE = {"theta": 1e-4, "thetadot": 2e-3, "tau": 0.05}
SEED = 0


def scenario(kind, start, end, moves=4, duration=5.0, move_time=1.0):
    """A closed-loop run logged at 1 kHz (the plant's RK4 at the same rate: a rigid arm)."""
    return load_scenario_text(f"""
name: identify_{kind}
duration: {duration}
sample_rate: 1000.0
substeps: 1
trajectory: {{kind: {kind}, start: {start}, end: {end}, move_time: {move_time},
             rest_time: 0.25, moves: {moves}}}
controller: {{mode: fixed, Kp: [400.0, 400.0], Kd: [40.0, 40.0]}}
""", f"identify_{kind}.yaml")


def write_log(path, model, run, noise=NOISE, seed=SEED):
    """The run as a log: t, theta_J, thetadot_J, tau_J (the torque held from each sample to
    the next, as the simulation applies it), with seeded Gaussian noise."""
    rng = np.random.default_rng(seed)
    nj, n = model.nj, model.n
    x = run["x"]
    signals = {"theta": x[:, :nj], "thetadot": x[:, n:n + nj], "tau": run["tau"]}
    columns, names = [run.t], ["t"]
    for kind, values in signals.items():
        noisy = values + noise[kind] * rng.standard_normal(values.shape) if noise else values
        columns += list(noisy.T)
        names += [f"{kind}_{j}" for j in model.joint_names]
    data = np.column_stack(columns)
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    return path


@pytest.fixture(scope="module")
def model():
    return model_of("planar_2r")


@pytest.fixture(scope="module")
def exciting_run(model):
    """A task-space quintic back and forth between two poses far apart: the joints accelerate
    in changing proportions (a joint quintic's would keep one ratio: see the test below)."""
    return simulate(model, scenario("task_quintic", "[-pi/3, pi/3]", "[pi/4, 2*pi/3]"), "c",
                    plant_params=PLANT_PAYLOAD, model_params=PLANT_PAYLOAD)


def identify_json(tmp_path, capsys, log, *options):
    out = tmp_path / "identified.json"
    code = main(["identify", SPEC, str(log), "--json", str(out), *options])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return json.loads(out.read_text()), captured.out


def test_identifies_the_plants_payload(model, exciting_run, tmp_path, capsys):
    assert exciting_run.completed, exciting_run.status_words
    log = write_log(tmp_path / "log.csv", model, exciting_run)
    result, text = identify_json(tmp_path, capsys, log)
    truth = split_vector(model.runtime, PLANT_PAYLOAD)
    values = {v["name"]: v for v in result["runtime"]["values"]}
    assert list(values) == ["payload.mass", "payload.first_moment.x", "payload.first_moment.y",
                            "payload.inertia"]
    for v in values.values():
        component = ("x", "y").index(v["component"]) if v["component"] else 0
        true = truth[v["key"]][component]
        assert abs(v["estimate"] - true) <= v["half_width"], (v, true)
    # tight: the mass to 1%, the first moment to 2% of its norm, the inertia to 5%
    assert values["payload.mass"]["half_width"] < 0.01 * 1.3
    for c in ("x", "y"):
        assert values[f"payload.first_moment.{c}"]["half_width"] < 0.02 * np.hypot(0.09, 0.03)
    assert values["payload.inertia"]["half_width"] < 0.05 * 0.012
    # the base parameters too, against base_map @ alpha(the plant's payload)
    beta = model.base.base_map @ model.rigid_parameters(PLANT_PAYLOAD)
    base = result["base"]["values"]
    assert [b["name"] for b in base] == list(model.base.names)
    for b, true in zip(base, beta):
        assert abs(b["estimate"] - true) <= b["half_width"], (b, true)
    # what the output states
    assert result["filter"]["window_samples"] == 51 and result["filter"]["torque"] == "held"
    assert result["confidence"] == 0.95 and result["samples"] == 5000
    assert set(result["runtime"]["residual_rms_Nm"]) == {"shoulder", "elbow"}
    assert "Savitzky-Golay" in text and "payload.mass" in text and "rotor2.I" in text


@pytest.mark.parametrize("window, residual", [(None, 2e-3), ("0.025", 1e-4)])
def test_a_noise_free_log_is_fitted_without_bias(model, exciting_run, tmp_path, capsys, window,
                                                 residual):
    """Without noise the fit is the truth, and the residual is the filter's error on this motion
    (measured, the shoulder's RMS: 9e-4 N m at the default 0.05 s window, 3e-5 at 0.025 s: it
    falls as the window's fourth power). The derivative-0 Savitzky-Golay smoother of the same
    log leaves 0.044 N m, and 0.004 N m after a half-sample shift of the held torque: the
    bounds 2e-3 and 1e-4 tell the filter of flexarm.identify from those."""
    log = write_log(tmp_path / "clean.csv", model, exciting_run, noise=None)
    result, _ = identify_json(tmp_path, capsys, log, *(["--window", window] if window else []))
    estimates = [v["estimate"] for v in result["runtime"]["values"]]
    np.testing.assert_allclose(estimates, PLANT_PAYLOAD, rtol=1e-3)
    assert max(result["runtime"]["residual_rms_Nm"].values()) < residual


def test_the_torque_filter_is_the_accelerations_on_a_held_torque():
    """For a double integrator driven by a torque held between samples (theta'' = tau), the
    filtered torque equals the filtered acceleration exactly, whatever the torque."""
    dt = 1e-3
    rng = np.random.default_rng(1)
    tau = rng.standard_normal(400)                      # no smoothness at all
    rate = np.concatenate([[0.3], 0.3 + dt * np.cumsum(tau)])[:len(tau)]
    f = design_filter(dt, 0.02)
    h = f.half
    for k in (h, 100, 250, len(tau) - h - 1):
        np.testing.assert_allclose(f.derivative @ rate[k - h:k + h + 1], f.held @ tau[k - h:k + h],
                                   rtol=1e-9, atol=1e-9)
    assert f.held.sum() == pytest.approx(1.0) and f.smooth.sum() == pytest.approx(1.0)


def test_an_arm_at_rest_is_refused(model, tmp_path, capsys):
    run = simulate(model, scenario("joint_quintic", "[pi/6, pi/3]", "[pi/6, pi/3]", moves=1,
                                   duration=2.0), "c",
                   plant_params=PLANT_PAYLOAD, model_params=PLANT_PAYLOAD)
    log = write_log(tmp_path / "rest.csv", model, run)
    assert main(["identify", SPEC, str(log)]) == 2
    err = capsys.readouterr().err
    assert "does not excite the runtime values" in err and "payload.inertia" in err
    assert "Traceback" not in err


def test_proportional_joint_motion_does_not_separate_a_rotor(model, tmp_path, capsys):
    """A joint quintic moves the joints with one time profile: their accelerations keep one
    ratio, so link1.Izz, link2.Izz and rotor2.I are seen through two combinations only and the
    base parameters are refused; the payload's four values are still excited (--no-base)."""
    run = simulate(model, scenario("joint_quintic", "[-pi/4, pi/6]", "[pi/3, 2*pi/3]"), "c",
                   plant_params=PLANT_PAYLOAD, model_params=PLANT_PAYLOAD)
    log = write_log(tmp_path / "joint.csv", model, run)
    assert main(["identify", SPEC, str(log)]) == 2
    err = capsys.readouterr().err
    assert "does not excite the base parameters" in err and "rotor2.I" in err
    result, _ = identify_json(tmp_path, capsys, log, "--no-base")
    assert result["base"] is None
    for v, true in zip(result["runtime"]["values"], PLANT_PAYLOAD):
        assert abs(v["estimate"] - true) <= v["half_width"], (v, true)


HEADER = "t,theta_shoulder,theta_elbow,thetadot_shoulder,thetadot_elbow,tau_shoulder,tau_elbow"


def rows(n, dt=1e-3):
    return [f"{k * dt:.6f},0.1,0.2,0,0,1,1" for k in range(n)]


@pytest.mark.parametrize("lines, message", [
    (["t,theta_shoulder,thetadot_shoulder,tau_shoulder", *rows(10)],
     "bad.csv:1: header: missing columns theta_elbow, thetadot_elbow, tau_elbow"),
    ([HEADER, *rows(3), "0.003,0.1,abc,0,0,1,1", *rows(3)],
     "bad.csv:5: theta_elbow: 'abc' is not a finite number"),
    ([HEADER, *rows(4), "0.0042,0.1,0.2,0,0,1,1"], "bad.csv:6: t: 0.0042 s after 0.003 s"),
    ([HEADER, "0,0.1,0.2,0,0,1"], "bad.csv:2: 6 cells, the header has 7"),
    ([HEADER, *rows(100)], "bad.csv: 100 samples (0.099 s): too few"),
])
def test_bad_logs_are_reported_with_their_line(tmp_path, capsys, lines, message):
    log = tmp_path / "bad.csv"
    log.write_text("\n".join(lines) + "\n")
    assert main(["identify", SPEC, str(log)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.parametrize("options, message", [
    (["--estimate", "payload.mas"], "--estimate: cannot estimate payload.mas"),
    (["--window", "0.003"], "--window: 0.003 s is 3 samples at 1000 Hz"),
    (["--confidence", "1.5"], "--confidence: need a level between 0 and 1"),
])
def test_bad_options_exit_2(tmp_path, capsys, options, message):
    log = tmp_path / "log.csv"
    log.write_text("\n".join([HEADER, *rows(2000)]) + "\n")
    assert main(["identify", SPEC, str(log), *options]) == 2
    assert message in capsys.readouterr().err


def test_values_no_motion_can_separate_are_refused(tmp_path, capsys):
    """upper.mass (the first body's mass alone, its first moment and inertia being their own
    values) sits on the first joint's axis: it enters no base parameter (`flexarm check`
    lists them), so no log can show it; refused before the log is read."""
    text = (ROOT / "robot_specs" / "planar_2r.yaml").read_text()
    spec = tmp_path / "arm.yaml"
    spec.write_text(text.replace("name: planar_2r\n", "name: planar_2r\nruntime: [payload, upper.mass]\n"))
    assert main(["identify", str(spec), str(tmp_path / "never_read.csv")]) == 2
    assert "no motion can show upper.mass" in capsys.readouterr().err


def test_a_spatial_arms_payload_is_identified(tmp_path):
    """The spatial 3-joint arm (flexible; here its rigid robot, the model identify fits) with a
    4 kg payload whose first moment is 0.25 kg m, its ten payload values estimated at once. The
    log: smooth sinusoids in every joint, the torque the emitted rigid inverse dynamics gives at
    each sample (a torque measured at the instant: --torque sampled), seeded noise. Expected:
    the values written into the log's torques (TRUTH)."""
    from flexarm import pipeline
    from flexarm.sim.backends import model_module, params_of
    model = model_of("spatial_3dof")
    py = model_module(pipeline.render(model, model_only=True))
    truth = model.runtime_defaults.copy()
    truth[:2] = 4.0, 0.25                        # payload.mass, payload.first_moment.x
    p = params_of(py, truth)
    t = np.arange(0.0, 6.0, 1e-3)
    w, amplitude = np.array([1.1, 1.7, 2.3]), np.array([0.8, 0.6, 0.7])
    theta = amplitude * np.sin(np.outer(t, w))
    rate = amplitude * w * np.cos(np.outer(t, w))
    accel = -amplitude * w * w * np.sin(np.outer(t, w))
    tau = np.array([py.rigid_inverse_dynamics(p, *row) for row in zip(theta, rate, rate, accel)])
    rng = np.random.default_rng(SEED)
    columns = ["t"] + [f"{s}_{j}" for s in ("theta", "thetadot", "tau") for j in model.joint_names]
    data = np.column_stack([t, theta + 1e-5 * rng.standard_normal(theta.shape),
                            rate + 1e-4 * rng.standard_normal(rate.shape),
                            tau + 0.01 * rng.standard_normal(tau.shape)])
    log = tmp_path / "spatial.csv"
    log.write_text(",".join(columns) + "\n" + "\n".join(",".join(repr(float(v)) for v in row)
                                                        for row in data) + "\n")
    out = tmp_path / "identified.json"
    assert main(["identify", str(ROOT / "robot_specs" / "spatial_3dof.yaml"), str(log),
                 "--torque", "sampled", "--no-base", "--estimate", "payload.mass,"
                 "payload.first_moment", "--json", str(out), "-q"]) == 0
    values = {v["name"]: v for v in json.loads(out.read_text())["runtime"]["values"]}
    for name, want in (("payload.mass", 4.0), ("payload.first_moment.x", 0.25),
                       ("payload.first_moment.y", 0.0), ("payload.first_moment.z", 0.0)):
        assert abs(values[name]["estimate"] - want) <= values[name]["half_width"], name
    assert values["payload.mass"]["half_width"] < 0.01 * 4.0
