"""FMU export (`flexarm fmu`), judged by a real importer, FMPy: its validation finds nothing in the
FMU of every bundled arm (both kinds, FMI 2.0 and 3.0); the Co-Simulation FMU of the paper's
scenarios, stepped by FMPy, gives `flexarm simulate`'s tip path, torques and estimates; the Model
Exchange FMU integrated by FMPy's CVode under the torques of a run gives the arm's motion as an
independent integration (SciPy's DOP853 at 1e-12 on the model's own CasADi functions) does, to
the integrator's tolerance, and with the payload parameters changed as the regenerated arm does;
and bad use, under ASan and UBSan, gets an error status and a message."""
from __future__ import annotations

import dataclasses
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu
from scipy.integrate import solve_ivp

import flexarm
from flexarm.cli import main
from flexarm.fmu import build_fmu, write_fmu
from flexarm.fmu.variables import task_names
from flexarm.sim.run import simulate
from flexarm.spec.variants import plant_variant
from flexarm.spec.scenario import load_scenario, load_scenario_text
from flexarm.tuning.report import default_scenario

from helpers import ALL_SPEC_IDS, ROOT, model_of

SCENARIOS = ROOT / "robot_specs" / "scenarios"
SANITIZE = ["-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror", "-pedantic",
            "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]
WRAP = ["-Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc"]
_BUILT = {}


@pytest.fixture(scope="module")
def fmu_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fmus")


def fmu_file(directory, spec, kind, version, scenario=None, optimization="-O2"):
    """The FMU, built once per module run."""
    key = (spec, kind, version, scenario, optimization)
    if key not in _BUILT:
        sc = load_scenario(SCENARIOS / f"{scenario}.yaml") if scenario else \
            (default_scenario(model_of(spec)) if kind == "cs" else None)
        made = build_fmu(model_of(spec), kind, version, sc, optimization)
        path = write_fmu(made, Path(directory) / f"{spec}_{kind}{version}_{scenario}.fmu")
        _BUILT[key] = (path, made)
    return _BUILT[key]


def outputs(path):
    return [v.name for v in fmpy.read_model_description(str(path)).modelVariables
            if v.causality == "output"]


# ---- what an importer checks ----

@pytest.mark.parametrize("version", ["2", "3"])
@pytest.mark.parametrize("kind", ["me", "cs"])
@pytest.mark.parametrize("spec", ALL_SPEC_IDS)
def test_fmpy_validation_finds_no_problem(fmu_dir, spec, kind, version):
    # -O0: the model description and the binary's interface are what is checked here
    path, made = fmu_file(fmu_dir, spec, kind, version, optimization="-O0")
    assert validate_fmu(str(path)) == []
    names = zipfile.ZipFile(path).namelist()
    assert "modelDescription.xml" in names
    assert any(n.startswith("binaries/") and n.endswith(f"{spec}.so") for n in names)
    # the sources rebuild it: every file the description lists, and the FMI headers
    assert "sources/fmu.c" in names and f"sources/{spec}_model.c" in names
    assert f"sources/fmi{version}Functions.h" in names
    if version == "3":
        assert "sources/buildDescription.xml" in names
    md = fmpy.read_model_description(str(path))
    assert md.fmiVersion == f"{version}.0"
    model = model_of(spec)
    by_name = {v.name: v for v in md.modelVariables}
    # every variable carries its unit but the pure numbers: mu and the modal amplitudes
    modal = set(model.coordinate_names[model.nj:])
    assert {v.name for v in md.modelVariables if not v.unit} <= {"mu"} | modal
    assert by_name["tip.x"].unit == "m" and by_name["time"].unit == "s"
    assert by_name[f"{model.joint_names[0]}.angle"].unit == "rad"
    assert by_name[f"tau.{model.joint_names[0]}"].unit == "N.m"
    if kind == "me":
        assert len(md.derivatives) == 2 * model.n
    for r in model.runtime:
        for name in r.names:
            assert (name if kind == "me" else f"plant.{name}") in by_name
    # and FMPy runs it: a few control periods of the closed loop, 10 ms of the plant
    step = float(md.defaultExperiment.stepSize) if kind == "cs" else 1e-3
    run = lambda: fmpy.simulate_fmu(str(path), stop_time=3 * step if kind == "cs" else 0.01,  # noqa: E731
                                    output_interval=step, output=["tip.x"])
    if kind == "cs" and not simulate(model, default_scenario(model), duration=3 * step).completed:
        # spinning_beam: one joint cannot move the three rows of its default task (the position),
        # and flexarm simulate stops at the first sample; the FMU stops there too, with an error
        with pytest.raises(fmpy.fmi1.FMICallException):
            run()
        return
    result = run()
    assert len(result) >= 4 and np.all(np.isfinite(result["tip.x"]))


def test_every_unit_is_defined_in_si_base_units(fmu_dir):
    path, made = fmu_file(fmu_dir, "canterbury_arm", "cs", "2", "paper_adaptive")
    md = fmpy.read_model_description(str(path))
    defined = {u.name: u.baseUnit for u in md.unitDefinitions}
    used = {v.unit for v in md.modelVariables if v.unit}
    assert used <= set(defined)
    # N.m/rad = kg m^2 s^-2 rad^-1 (the moment per radian of an angle gain)
    torque_per_rad = defined["N.m/rad"]
    assert (torque_per_rad.kg, torque_per_rad.m, torque_per_rad.s, torque_per_rad.rad) == (1, 2, -2, -1)
    assert defined["kg.m2"].kg == 1 and defined["kg.m2"].m == 2


# ---- Co-Simulation: the closed loop ----

@pytest.mark.parametrize("version", ["2", "3"])
def test_cs_fmu_reproduces_flexarm_simulate(fmu_dir, version):
    """The paper's fixed-gain scenario: tip path and torques to 1e-9 (m, N m) at every sample."""
    model, scenario = model_of("canterbury_arm"), load_scenario(SCENARIOS / "paper_fixed.yaml")
    run = simulate(model, scenario)
    path, _ = fmu_file(fmu_dir, "canterbury_arm", "cs", version, "paper_fixed")
    dt = 1 / scenario.sample_rate
    result = fmpy.simulate_fmu(str(path), stop_time=scenario.duration, output_interval=dt,
                               output=outputs(path))
    n = len(run.t)
    assert len(result) == n + 1 and np.allclose(result["time"][:n], run.t, rtol=0, atol=1e-12)
    tip = np.column_stack([result[f"tip.{c}"] for c in task_names(model)])[:n]
    tau = np.column_stack([result[f"tau.{j}"] for j in model.joint_names])[:n]
    desired = np.column_stack([result[f"tip_desired.{c}"] for c in task_names(model)])[:n]
    assert np.abs(tip - run["rho"]).max() < 1e-9
    assert np.abs(tau - run["tau"]).max() < 1e-9
    assert np.abs(desired - run["rho_d"]).max() < 1e-9
    angles = np.column_stack([result[f"{j}.angle"] for j in model.joint_names])[:n]
    assert np.abs(angles - run["x"][:, :model.nj]).max() < 1e-9
    # the run moves: these are not zeros compared with zeros
    assert np.ptp(tip[:, 0]) > 0.1 and np.abs(tau).max() > 1.0


def test_cs_fmu_of_the_lqg_law_through_a_shaper_reproduces_flexarm_simulate(fmu_dir):
    """The paper's motion under the lqg law (its schedule designed for the scenario) through an
    EI shaper: the FMU carries both, tip path and torques to 1e-9 at every sample."""
    model = model_of("canterbury_arm")
    text = (SCENARIOS / "paper_fixed.yaml").read_text().replace(
        "  mode: fixed", "  mode: lqg\n  lqg: {bandwidth: 20, entries: 3}").replace(
        "  move_time: 3.0", "  move_time: 3.0\n  shaper: {kind: ei, frequencies_hz: [4.4], "
        "damping_ratios: [0.02]}")
    scenario = load_scenario_text(text, "paper_lqg_ei.yaml")
    run = simulate(model, scenario)
    assert run.setup.lqg is not None and run.setup.shaper is not None
    made = build_fmu(model, "cs", "2", scenario)
    path = write_fmu(made, Path(fmu_dir) / "paper_lqg_ei.fmu")
    dt = 1 / scenario.sample_rate
    result = fmpy.simulate_fmu(str(path), stop_time=scenario.duration, output_interval=dt,
                               output=outputs(path))
    n = len(run.t)
    tip = np.column_stack([result[f"tip.{c}"] for c in task_names(model)])[:n]
    tau = np.column_stack([result[f"tau.{j}"] for j in model.joint_names])[:n]
    assert np.abs(tip - run["rho"]).max() < 1e-9
    assert np.abs(tau - run["tau"]).max() < 1e-9
    assert np.ptp(tip[:, 0]) > 0.1 and np.abs(tau).max() > 1.0


def test_cs_fmu_replays_the_scenarios_events_and_gauge_noise(fmu_dir, tmp_path):
    """The pick-up (payload events: the plant's payload, the controller told, mu switched) and
    the paper's run under realistic sensing with gauge noise: the FMU's tip path and torques are
    flexarm simulate's, to 1e-9, quantised encoders and all."""
    model = model_of("canterbury_arm")
    noisy = tmp_path / "noisy.yaml"
    noisy.write_text((SCENARIOS / "paper_fixed.yaml").read_text()
                     .replace("sensing: {model: ideal}",
                              "sensing: {model: realistic, curvature_noise: 0.002, seed: 3}")
                     .replace("name: paper_fixed", "name: paper_noisy"))
    for scenario in (load_scenario(SCENARIOS / "paper_pickup.yaml"), load_scenario(noisy)):
        assert scenario.events or scenario.sensing.curvature_noise > 0
        run = simulate(model, scenario)
        made = build_fmu(model, "cs", "3", scenario)
        path = write_fmu(made, fmu_dir / f"{scenario.name}.fmu")
        result = fmpy.simulate_fmu(str(path), stop_time=scenario.duration,
                                   output_interval=1 / scenario.sample_rate, output=outputs(path))
        n = len(run.t)
        tip = np.column_stack([result[f"tip.{c}"] for c in task_names(model)])[:n]
        tau = np.column_stack([result[f"tau.{j}"] for j in model.joint_names])[:n]
        assert np.abs(tip - run["rho"]).max() < 1e-9, scenario.name
        assert np.abs(tau - run["tau"]).max() < 1e-9, scenario.name


def test_cs_fmu_adaptive_estimates_follow_flexarm_simulate(fmu_dir):
    model, scenario = model_of("canterbury_arm"), load_scenario(SCENARIOS / "paper_adaptive.yaml")
    run = simulate(model, scenario)
    path, made = fmu_file(fmu_dir, "canterbury_arm", "cs", "3", "paper_adaptive")
    names = [v.name for v in made.layout.variables if v.name.startswith("estimate.")]
    result = fmpy.simulate_fmu(str(path), stop_time=scenario.duration,
                               output_interval=1 / scenario.sample_rate, output=names + ["tip.x"])
    n = len(run.t)
    estimates = np.column_stack([result[name] for name in names])[:n]
    assert np.abs(estimates - run["alpha_hat"]).max() < 1e-9
    assert np.abs(result["tip.x"][:n] - run["rho"][:, 0]).max() < 1e-9
    assert np.abs(estimates[-1] - estimates[0]).max() > 0.1    # the estimates moved


def test_cs_fmu_of_a_spatial_arm(fmu_dir):
    model, scenario = model_of("spatial_3dof"), load_scenario(SCENARIOS / "spatial_fixed.yaml")
    run = simulate(model, scenario, duration=1.0)
    path, _ = fmu_file(fmu_dir, "spatial_3dof", "cs", "3", "spatial_fixed", optimization="-O0")
    result = fmpy.simulate_fmu(str(path), stop_time=1.0, output_interval=1 / scenario.sample_rate,
                               output=outputs(path))
    n = len(run.t)
    tip = np.column_stack([result[f"tip.{c}"] for c in task_names(model)])[:n]
    tau = np.column_stack([result[f"tau.{j}"] for j in model.joint_names])[:n]
    assert np.abs(tip - run["rho"]).max() < 1e-9 and np.abs(tau - run["tau"]).max() < 1e-9


def test_cs_fmu_gains_are_parameters(fmu_dir):
    """Kp and mu of the FMU are the controller's: a stiffer Kp changes the loop as it does in
    flexarm simulate with that gain."""
    model, scenario = model_of("canterbury_arm"), load_scenario(SCENARIOS / "paper_fixed.yaml")
    path, made = fmu_file(fmu_dir, "canterbury_arm", "cs", "2", "paper_fixed")
    start = {v.name: 2 * v.start for v in made.layout.variables if v.name.startswith("Kp[")}
    start["mu"] = 0.5
    result = fmpy.simulate_fmu(str(path), stop_time=1.0, output_interval=1 / scenario.sample_rate,
                               output=["tau.j1"], start_values=start)
    ctl = scenario.controller
    stiffer = dataclasses.replace(scenario, controller=dataclasses.replace(
        ctl, Kp=(2 * made_matrix(made, "Kp[")).tolist()))
    run = simulate(model, stiffer, mu=0.5, duration=1.0)
    n = len(run.t)
    assert np.abs(result["tau.j1"][:n] - run["tau"][:, 0]).max() < 1e-9
    default = simulate(model, scenario, duration=1.0)
    assert np.abs(default["tau"][:, 0] - run["tau"][:, 0]).max() > 1e-3


def made_matrix(made, prefix):
    values = [v.start for v in made.layout.variables if v.name.startswith(prefix)]
    n = int(round(len(values) ** 0.5))
    return np.reshape(values, (n, n))


def test_cs_without_a_scenario_runs_the_default_closed_loop(fmu_dir):
    path, made = fmu_file(fmu_dir, "planar_2r", "cs", "2")
    model = model_of("planar_2r")
    scenario = default_scenario(model)
    run = simulate(model, scenario)
    result = fmpy.simulate_fmu(str(path), output_interval=1 / scenario.sample_rate, output=["tip.x"])
    assert result["time"][-1] == pytest.approx(scenario.duration)
    assert np.abs(result["tip.x"][:len(run.t)] - run["rho"][:, 0]).max() < 1e-9


# ---- Model Exchange: the plant under a recorded torque ----

def _zero_order_hold(model, times, tau):
    """An FMPy input signal holding each torque over its period: each sample time twice, the
    previous torque then the new (FMPy steps its integrator to each such discontinuity)."""
    signal = np.zeros(2 * len(times), dtype=[("time", float)] + [(f"tau.{j}", float)
                                                                 for j in model.joint_names])
    signal["time"] = np.repeat(times, 2)
    for i, j in enumerate(model.joint_names):
        held = np.repeat(tau[:, i], 2)
        signal[f"tau.{j}"] = np.concatenate([[held[0]], held[:-1]])
    return signal


def _reference(model, x0, tau, dt):
    """The arm's motion under the held torques by SciPy's DOP853 at rtol 1e-12 on the model's own
    CasADi functions (flexarm.model.numeric), independent of the emitted C and of CVode."""
    num, n = model.numeric(), model.n
    x, out = np.array(x0, float), [np.array(x0[:n], float)]
    for k in range(len(tau) - 1):
        sol = solve_ivp(lambda t, y: np.concatenate([y[n:], num.forward_dynamics(y[:n], y[n:], tau[k])]),
                        (0, dt), x, method="DOP853", rtol=1e-12, atol=1e-14)
        x = sol.y[:, -1]
        out.append(x[:n].copy())
    return np.array(out)


def _me_run(path, model, times, tau, rtol, start_values=None):
    result = fmpy.simulate_fmu(str(path), stop_time=times[-1], output_interval=times[1] - times[0],
                               input=_zero_order_hold(model, times, tau), relative_tolerance=rtol,
                               output=list(model.coordinate_names), start_values=start_values or {})
    _, first = np.unique(result["time"], return_index=True)    # events repeat a time
    return np.column_stack([result[c] for c in model.coordinate_names])[first]


@pytest.fixture(scope="module")
def recorded(fmu_dir):
    """One second of the paper's fixed-gain run: its torques and its start, and the ME FMU that
    starts there (built with the scenario)."""
    model, scenario = model_of("canterbury_arm"), load_scenario(SCENARIOS / "paper_fixed.yaml")
    run = simulate(model, scenario, duration=1.0)
    path, _ = fmu_file(fmu_dir, "canterbury_arm", "me", "2", "paper_fixed")
    return model, run.t, run["tau"], run["x"][0], path


def _tolerance(model, reference, periods, rtol):
    """What CVode is asked to hold, added over the run's periods (it restarts at each torque
    step): FMPy gives it rtol and the absolute tolerance rtol x the FMU's nominals (1 rad for a
    joint, for a mode the amplitude that moves its tip 1 mm)."""
    from flexarm.fmu.variables import nominals
    return periods * rtol * np.maximum(np.abs(reference).max(axis=0), nominals(model))


def test_me_fmu_under_cvode_reproduces_the_plant_to_the_integrators_tolerance(recorded):
    model, times, tau, x0, path = recorded
    reference = _reference(model, x0, tau, times[1] - times[0])
    errors = {}
    for rtol in (1e-8, 1e-10):
        error = np.abs(_me_run(path, model, times, tau, rtol) - reference).max(axis=0)
        assert np.all(error < _tolerance(model, reference, len(times), rtol)), (rtol, error)
        errors[rtol] = error.max()
    # the difference is the integrator's: it shrinks with the tolerance
    assert errors[1e-10] < errors[1e-8] / 10


@pytest.mark.parametrize("version", ["2", "3"])
def test_me_fmu_payload_parameter_acts_as_the_regenerated_arm(fmu_dir, recorded, version):
    model, times, tau, x0, _ = recorded
    path, _ = fmu_file(fmu_dir, "canterbury_arm", "me", version, "paper_fixed")
    heavier = flexarm.derive(plant_variant(model.spec, payload_scale=2.0, name="canterbury_heavy"))
    start = {name: 2 * value for r in model.runtime for name, value in zip(r.names, r.values)}
    rtol = 1e-10
    moved = _me_run(path, model, times, tau, rtol, start)
    reference = _reference(heavier, x0, tau, times[1] - times[0])
    assert np.all(np.abs(moved - reference).max(axis=0) < _tolerance(model, reference, len(times), rtol))
    # and it is another motion than the spec's payload gives
    spec_payload = _me_run(path, model, times, tau, rtol)
    assert np.abs(spec_payload - moved)[:, :model.nj].max() > 1e-3


def test_me_fmu_outputs_are_the_models(fmu_dir):
    """Pose, tip deflections and gauge readings of the ME FMU at a state against the model's own
    numbers: numeric().tip_pose, the mode shapes at the tip and their second derivatives at the
    paper's gauge stations x_i = i L / 4."""
    model = model_of("two_link_flexible")
    path, _ = fmu_file(fmu_dir, "two_link_flexible", "me", "3", optimization="-O0")
    q = np.random.default_rng(5).uniform(-0.5, 0.5, model.n)
    result = fmpy.simulate_fmu(str(path), stop_time=1e-6, output_interval=1e-6,
                               start_values=dict(zip(model.coordinate_names, q)),
                               output=outputs(path))[0]
    assert np.allclose([result[f"tip.{c}"] for c in task_names(model)],
                       model.numeric().tip_pose(q), rtol=0, atol=1e-12)
    for beam in model.spec.beams:
        amplitudes = q[list(model.beam_coords[beam.name])]
        shapes = model.shapes[beam.name]
        tip = shapes.evaluate(np.array([beam.length]), 0).T @ amplitudes
        assert result[f"{beam.name}.v_tip"] == pytest.approx(float(tip[0]), abs=1e-12)
        for i in (1, 2, 3):
            curvature = shapes.evaluate(np.array([i * beam.length / 4]), 2).T @ amplitudes
            assert result[f"{beam.name}.gauge{i}.curvature"] == pytest.approx(float(curvature[0]),
                                                                             rel=1e-12, abs=1e-12)


# ---- bad use, under ASan and UBSan ----

def _bad_use_driver(tmp_path, made, kind, version):
    sources = tmp_path / "sources"
    sources.mkdir()
    for name, data in made.files.items():
        if name.startswith("sources/"):
            (sources / name[len("sources/"):]).write_bytes(data)
    layout = made.layout
    index = {v.name: i for i, v in enumerate(layout.variables)}
    model = model_of("canterbury_arm")
    macros = {"TOKEN": f'"{made.token}"', "KIND_CS": int(kind == "cs"), "VR_OUTPUT": index["tip.x"]}
    if kind == "me":
        macros.update(VR_TUNABLE=index["payload.mass"], VR_INPUT=index["tau.j1"],
                      VR_STATE=index["theta_j1"], NSTATES=2 * model.n, STOP=1.0)
    else:
        dt = 1 / 200
        macros.update(VR_TUNABLE=index["plant.payload.mass"], VR_FIXED=index["reference.move_time"],
                      VR_GAIN=index["Kp[x,x]"], DT=repr(dt), STOP=repr(10 * dt))
    compiled = [str(sources / n) for n in ("fmu.c", "canterbury_arm_model.c")] + \
        ([str(sources / "canterbury_arm_control.c")] if kind == "cs" else [])
    exe = tmp_path / "bad_use"
    built = subprocess.run(["cc", *SANITIZE, *(f"-D{k}={v}" for k, v in macros.items()), "-I",
                            str(sources), str(ROOT / "tests" / "c" / f"fmu{version}_bad_use.c"),
                            *compiled, "-o", str(exe), "-lm", *WRAP], capture_output=True, text=True)
    assert built.returncode == 0, built.stderr[-3000:]
    result = subprocess.run([str(exe)], capture_output=True, text=True, timeout=120,
                            env={"ASAN_OPTIONS": "detect_leaks=1:abort_on_error=1",
                                 "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1"})
    assert result.returncode == 0, result.stderr[-3000:]
    checks = {}
    for line in result.stdout.splitlines():
        name, status, *message = line.split(" ", 2)
        checks[name] = (int(status), message[0] if message else "")
    return checks


ERROR = 3    # fmi2Error, fmi3Error


@pytest.mark.parametrize("version", ["2", "3"])
@pytest.mark.parametrize("kind", ["me", "cs"])
def test_bad_use_gets_an_error_status_and_a_message(tmp_path, fmu_dir, kind, version):
    scenario = "paper_fixed" if kind == "cs" else None
    _, made = fmu_file(fmu_dir, "canterbury_arm", kind, version, scenario)
    checks = _bad_use_driver(tmp_path, made, kind, version)
    refused = {"wrong_guid": "not this FMU's", "wrong_kind": "only",
               "nan_parameter": "non-finite", "unknown_reference": "not a variable",
               "set_output": "an output", "after_terminate": "terminated"}
    if kind == "cs":
        refused.update({"fixed_after_init": "a fixed parameter and cannot be set in step mode",
                        "nan_gain": "non-finite", "half_period": "whole number",
                        "wrong_time": "communication point", "me_call_on_cs": "not supported",
                        "past_stop": "stop time"})
        ok = ["instantiate", "setup", "enter_init", "exit_init", "steps_done"]
    else:
        refused.update({"tunable_in_continuous": "cannot be set in continuous-time mode",
                        "state_after_init": "continuous state", "nan_input": "non-finite",
                        "nan_state": "NaN or infinite", "wrong_size": "13 derivatives given, the FMU has 14",
                        "cs_call_on_me": "not supported",
                        "not_positive_definite": "not positive definite"})
        ok = ["instantiate", "setup", "enter_init", "exit_init", "continuous", "state_kept",
              "integrated", "event_mode", "tunable_in_event"]
    for name, words in refused.items():
        status, message = checks[name]
        assert status == ERROR and words in message, (name, status, message)
    for name in ok + ["terminate"]:
        assert checks[name][0] == 0, (name, checks[name])
    assert checks["allocations"][0] == 0     # the step path allocates nothing


# ---- the command ----

def test_flexarm_fmu_command(tmp_path, capsys):
    out = tmp_path / "arm.fmu"
    assert main(["fmu", str(ROOT / "robot_specs" / "pendulum.yaml"), "-o", str(out), "--fmi", "3"]) == 0
    said = capsys.readouterr().out
    assert str(out) in said and "FMI 3.0 Model Exchange" in said
    assert validate_fmu(str(out)) == []


def test_flexarm_fmu_refuses_bad_input(tmp_path, capsys):
    spec = str(ROOT / "robot_specs" / "canterbury_arm.yaml")
    out = tmp_path / "arm.fmu"
    code = main(["fmu", str(ROOT / "robot_specs" / "pendulum.yaml"), "--kind", "cs", "--scenario",
                 str(SCENARIOS / "paper_fixed.yaml"), "-o", str(out)])     # three joints, not one
    assert code == 2 and "paper_fixed.yaml" in capsys.readouterr().err and not out.exists()
    assert list(tmp_path.iterdir()) == []         # nothing half-written
    code = main(["fmu", spec, "-o", str(out), "--kind", "bogus"])
    assert code == 2 and "--kind" in capsys.readouterr().err
    (tmp_path / "folder.fmu").mkdir()
    code = main(["fmu", spec, "-o", str(tmp_path / "folder.fmu")])
    assert code == 2 and "is a folder" in capsys.readouterr().err
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: arm\nchain:\n  - joint: {name: j1}\n  - body: {name: b, length: -1, mass: 1}\n")
    code = main(["fmu", str(bad), "-o", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "bad.yaml:4" in err and not out.exists()
