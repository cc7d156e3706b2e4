"""The paper's controllers on a spatial arm (the bundled spatial_3dof.yaml, its position task, with
gravity): the rotations of the task space against SciPy's, the emitted C and Python controllers
along a closed-loop run, the gravity feedforward, the spatial trajectory and the damped
least-squares inverse kinematics."""
from __future__ import annotations

import ctypes
import dataclasses
from functools import lru_cache

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from helpers import ROOT, model_of, relative_error
import flexarm
from flexarm import controller as library
from flexarm.sim.backends import load_library, python_modules
from flexarm.sim.cstructs import control_structs
from flexarm.sim.run import metrics, rendered, simulate
from flexarm.spec.scenario import load_scenario

SCENARIOS = ROOT / "robot_specs" / "scenarios"
SPATIAL_FIXED = SCENARIOS / "spatial_fixed.yaml"
SPATIAL_ADAPTIVE = SCENARIOS / "spatial_adaptive.yaml"
UR5_POSE = SCENARIOS / "ur5_pose.yaml"
ARMS = {SPATIAL_FIXED: "spatial_3dof", SPATIAL_ADAPTIVE: "spatial_3dof", UR5_POSE: "ur5_flexible"}
BACKENDS_AGREE = 1e-9


@lru_cache(maxsize=None)
def run(backend="c", duration=None, scenario=SPATIAL_FIXED, mu=None):
    return simulate(model_of(ARMS[scenario]), load_scenario(scenario), backend, mu=mu, duration=duration)


@lru_cache(maxsize=None)
def controller():
    made = rendered(model_of("spatial_3dof"))
    return python_modules(made, made)[0]


def _matrix(R):
    return np.array(R, dtype=float)


def test_rotation_log_and_exp_agree_with_scipy_at_every_angle():
    """The controller library's SO(3) exp and log (flexarm_so3.h, mirrored in Python) against
    SciPy's Rotation, from 1e-9 rad up to pi, where the log takes its axis from the symmetric part."""
    rng = np.random.default_rng(7)
    for angle in (1e-9, 1e-5, 0.3, 1.5, 2.2, 3.0, np.pi - 1e-7, np.pi):
        for _ in range(5):
            axis = rng.standard_normal(3)
            w = angle * axis / np.linalg.norm(axis)
            R = _matrix(library._so3_exp(w))
            assert np.allclose(R, Rotation.from_rotvec(w).as_matrix(), atol=1e-14)
            back = np.array(library._so3_log(R.tolist()))
            if angle < np.pi - 1e-6:
                assert np.allclose(back, w, rtol=0, atol=1e-14)
            else:   # at pi, w and -w are the same rotation
                assert np.allclose(Rotation.from_rotvec(back).as_matrix(), R, atol=1e-12)


# the Python backend is ~300 times slower: windows long enough to move, adapt and vibrate
@pytest.mark.parametrize("scenario,duration", [(SPATIAL_FIXED, 2.0), (SPATIAL_ADAPTIVE, 1.0), (UR5_POSE, 0.15)],
                         ids=["spatial_fixed", "spatial_adaptive", "ur5_pose"])
def test_c_and_python_controllers_agree_along_every_spatial_scenario(scenario, duration):
    c, py = run("c", duration, scenario), run("python", duration, scenario)
    steps = round(duration * load_scenario(scenario).sample_rate)
    assert c.status == 0 and py.status == 0 and len(c.t) == len(py.t) == steps
    for key in ("tau", "x", "rho", "rho_d", "rho_measured", "alpha_hat"):
        assert relative_error(c[key], py[key]) < BACKENDS_AGREE, key


def test_the_fixed_gain_spatial_move_settles_below_a_millimetre():
    """1 s after the move the position error is below 1 mm on every axis (the default settle
    tolerance), with the payload's 3 kg held against gravity: the verdict says settled."""
    m = metrics(run())
    assert m["verdict"] == "settled", m["verdict_reason"]
    assert max(m["residual_error_after_motion"][:3]) < 1e-3


def test_the_ur5_pose_move_settles_in_position_and_orientation():
    """The six-row task: 1 s after the move, below 1 mm in position and 2 mrad in orientation
    (the rotation vector of R R_d^T)."""
    m = metrics(run(scenario=UR5_POSE))
    assert m["verdict"] == "settled", m["verdict_reason"]
    residual = m["residual_error_after_motion"]
    assert max(residual[:3]) < 1e-3 and max(residual[3:]) < 2e-3


def test_mu_orders_the_residual_vibration_as_the_paper_says():
    """After the move, the vibration about the mean error (RMS over 4 to 8 s) is larger at mu = 0
    (the rigid tip: the modes are not fed back) and at mu = 1 (the real tip: non-collocated, the
    loop leaves the model) than at the scenario's tuned mu = 0.5."""
    vibration = {}
    for mu in (0.0, 0.5, 1.0):
        r = run(duration=8.0, mu=mu)
        late = r.t >= 4.0
        e = (r["rho"] - r["rho_d"])[late, :3]
        vibration[mu] = float(np.sqrt(((e - e.mean(axis=0)) ** 2).sum(axis=1).mean()))
    assert vibration[0.0] > 1.5 * vibration[0.5]
    assert not vibration[1.0] <= 10 * vibration[0.5]       # a NaN (diverged) is larger too


def test_adaptation_improves_over_the_moves_and_the_estimates_settle():
    """The back-and-forth from zero estimates: the RMS position error of each move (and its rest)
    falls from the first to the last; the estimates settle: at the end of the fourth and of the
    sixth move (the same end point) they differ by under 2 % of what they moved in the first."""
    r = run(scenario=SPATIAL_ADAPTIVE)
    m = metrics(r)
    assert m["completed"], m["status_text"]
    rms = m["cycle_rms_position_error"]
    assert len(rms) == 6 and all(b < a for a, b in zip(rms, rms[1:]))
    period = r.setup.move_time + r.setup.rest_time
    alpha = r["alpha_hat"]

    def at(t):
        return alpha[int(np.searchsorted(r.t, t)) - 1]

    first = np.abs(at(period) - alpha[0]).sum()
    drift = np.abs(at(6 * period) - at(4 * period)).sum()
    assert drift < 0.02 * first



def test_the_spatial_move_lifts_the_payload_and_completes():
    """The move of the scenario rises 0.47 m and turns the base 45 degrees; the run completes with
    the tracking error under a millimetre, its links bending in both planes and twisting."""
    r = run()
    m = metrics(r)
    assert m["completed"]
    rise = r["rho_d"][-1, 2] - r["rho_d"][0, 2]
    assert rise == pytest.approx(0.466, abs=0.01)
    assert max(m["max_tracking_error"][:3]) < 1e-3
    assert all(v > 0 for v in m["max_tip_deflection"].values())
    assert set(m["max_tip_twist"]) == {"upper", "fore"}


def test_gravity_feedforward_removes_the_steady_state_error():
    """The same loop with a controller that knows no gravity (its arm's gravity set to zero; the
    plant keeps it) is held up by its PD alone, which leaves a steady error of about
    K_p^-1 J^-T g (tens of millimetres); with gravity in the feedforward the error 2 s after the
    move is a hundred times smaller (below a millimetre)."""
    model = model_of("spatial_3dof")
    weightless = flexarm.derive(dataclasses.replace(model.spec, gravity=(0.0, 0.0, 0.0),
                                                    name="spatial_3dof_weightless"))
    without = simulate(weightless, load_scenario(SPATIAL_FIXED), "c", plant_model=model)
    with_ff = run()
    late = with_ff.t >= 5.0
    error_with = np.linalg.norm((with_ff["rho"] - with_ff["rho_d"])[late, :3], axis=1).max()
    error_without = np.linalg.norm((without["rho"] - without["rho_d"])[late, :3], axis=1).max()
    assert error_without > 0.02 and error_with < 1e-3
    assert error_without > 100 * error_with


def test_the_task_quintic_interpolates_the_orientation_on_so3():
    """d.rho at the ends is the end poses; in between its angular rate (the twist's omega) is the
    derivative of the orientation, checked by central differences of log(R(t + h) R(t - h)^T)."""
    ctl = controller()
    start = [0.5, -0.2, 0.3, 0.2, -0.4, 0.9]
    end = [0.3, 0.4, 0.6, -0.7, 0.3, 1.8]
    tr = ctl.Trajectory(ctl.TRAJ_TASK_QUINTIC, start, end, 2.0)
    for t, pose in ((0.0, start), (2.0, end)):
        status, d = ctl.trajectory_point(tr, t)
        assert status == 0
        assert np.allclose(d.rho, library.coordinates_transform(pose), atol=1e-14)
    h = 1e-6    # central differences: truncation ~h^2 = 1e-12, rounding ~eps / h = 2e-10
    for t in (0.4, 1.0, 1.7):
        _, d = ctl.trajectory_point(tr, t)
        _, a = ctl.trajectory_point(tr, t + h)
        _, b = ctl.trajectory_point(tr, t - h)
        rate = np.array(library.transform_error(a.rho, b.rho)) / (2 * h)
        assert np.allclose(rate, d.rhodot, rtol=0, atol=1e-9)
        accel = (np.array(a.rhodot) - np.array(b.rhodot)) / (2 * h)
        assert np.allclose(accel, d.rhoddot, rtol=0, atol=1e-9)


def test_inverse_kinematics_converges_from_warm_starts_along_the_move():
    """theta = F_r^-1(rho_d) by damped least squares, warm-started from the last solution, at every
    tenth sample of the scenario's desired path: each reaches ik_tolerance and F_r of it is the
    desired point."""
    r = run()
    ctl = controller()
    p = ctl.ControlParams()
    theta = np.array(r.setup.theta0)
    for coordinates in r["rho_d"][::10]:
        pose = library.coordinates_transform(coordinates)
        status, theta = ctl.inverse_kinematics(p, pose, theta)
        assert status == ctl.OK
        reached = ctl._rigid_tip_pose(p.model, theta)
        assert np.abs(np.array(reached) - pose)[[3, 7, 11]].max() < 1e-9


def test_inverse_kinematics_reports_an_unreachable_pose():
    """A point 3 m away (the arm reaches under 1 m) is no solution: the status says it did not
    converge, and the step's torque is zero."""
    ctl = controller()
    p = ctl.ControlParams()
    far = library.coordinates_transform([3.0, 0.0, 0.3, 0.0, 0.0, 0.0])
    status, _ = ctl.inverse_kinematics(p, far, np.array([0.0, -0.5, 1.0]))
    assert status == ctl.ERR_IK_NOT_CONVERGED
    s = ctl.ControlState()
    assert ctl.control_init(p, s, [0.0, -0.5, 1.0]) == ctl.OK
    m = ctl.Measurement([0.0, -0.5, 1.0], [0.0] * 3, far, [0.0] * 6)
    status, tau = ctl.control_step(p, s, 0.0, m, ctl.Desired(far))
    assert status == ctl.ERR_IK_NOT_CONVERGED and not np.any(tau)
    # the emitted C, in the simulation library: the same status, from the same warm start
    made = rendered(model_of("spatial_3dof"))
    lib = load_library(made, made)
    Params = control_structs(made.kernels)[0]
    pc = Params()
    lib.spatial_3dof_control_default_params(ctypes.byref(pc))
    D = ctypes.c_double
    theta = (D * 3)()
    status = lib.spatial_3dof_inverse_kinematics(ctypes.byref(pc), (D * 16)(*far), (D * 3)(0.0, -0.5, 1.0),
                                                 theta)
    assert status == ctl.ERR_IK_NOT_CONVERGED

def _with_task(name, task):
    text = (ROOT / "robot_specs" / f"{name}.yaml").read_text()
    return flexarm.spec.load_spec_text(text + f"task: {task}\n", f"{name}.yaml")


def test_a_spec_chooses_its_task_coordinates():
    """`task:` picks the controlled rows: the model's task, the emitted header's NT and rows, and
    a planar 2R chain with another task than (x, y) leaves the closed form for damped least
    squares."""
    model = flexarm.derive(_with_task("spatial_3dof", "[x, z, rz]"))
    assert model.task.rows == (0, 2, 5) and model.task.names == ("x", "z", "rz")
    planar = flexarm.derive(_with_task("planar_2r", "[x, phi]"))
    assert planar.task.rows == (0, 2) and planar.arm_data.ik.kind == "newton"
    assert flexarm.derive(_with_task("planar_2r", "[x, y]")).arm_data.ik.kind == "planar2"


@pytest.mark.parametrize("task,words", [
    ("[x, x]", "task[1]: 'x' is listed twice"),
    ("[x, y, z, rx]", "task: 4 task coordinates for 3 joints"),
    ("[phi]", "task[0]: unknown task coordinate 'phi' of a spatial arm"),
    ("[]", "task: the task is empty"),
])
def test_a_bad_task_names_the_file_line_and_key(task, words):
    with pytest.raises(flexarm.SpecError) as caught:
        _with_task("spatial_3dof", task)
    line = len((ROOT / "robot_specs" / "spatial_3dof.yaml").read_text().splitlines()) + 1
    assert f"spatial_3dof.yaml:{line}: {words}" in str(caught.value)


@lru_cache(maxsize=None)
def _built(name, root):
    from helpers import CControl, compile_shared, generate, import_module
    made = generate(model_of(name), f"{root}/{name}")
    lib = compile_shared(made.outdir, [f"{name}_model.c", f"{name}_control.c"], f"{name}_all")
    py = import_module(made.outdir / f"{name}_control.py", f"{name}_control_steps")
    return CControl(lib, made.kernels), py


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return str(tmp_path_factory.mktemp("spatial_steps"))


@pytest.mark.parametrize("name", ["spatial_3dof", "ur5_flexible"])
@pytest.mark.parametrize("mode", [0, 1, 2], ids=["fixed", "fixed_full", "adaptive"])
def test_one_control_step_is_the_same_in_c_and_python_at_random_states(name, mode, root):
    """Single steps from random deflected states and desired poses far from the measured one
    (orientation errors up to 0.5 rad, deflections, rates), every mode: the C torques, the logged
    errors, the estimator and the estimates equal Python's to 1e-12 relative per quantity."""
    from helpers import get, set_fields
    c, py = _built(name, root)
    m = model_of(name)
    rng = np.random.default_rng(11 + mode)
    start = np.array(load_scenario(UR5_POSE if name == "ur5_flexible" else SPATIAL_FIXED).trajectory.start)
    for trial in range(4):
        q = np.concatenate([start + rng.uniform(-0.2, 0.2, m.nj), rng.uniform(-0.02, 0.02, m.ne)])
        qd = rng.uniform(-0.3, 0.3, m.n)
        meas = py.measure_ideal(np.concatenate([q, qd]))
        w = rng.standard_normal(3)
        desired_pose = library.coordinates_transform(np.concatenate(
            [library.transform_coordinates(meas.rho)[:3] + rng.uniform(-0.02, 0.02, 3),
             (Rotation.from_rotvec(0.5 * w / np.linalg.norm(w))
              * Rotation.from_matrix(np.reshape(meas.rho, (4, 4))[:3, :3])).as_rotvec()]))
        des = py.Desired(desired_pose, rng.uniform(-0.1, 0.1, 6), rng.uniform(-0.5, 0.5, 6))
        p_py = py.ControlParams()
        p_py.mode, p_py.mu = mode, 0.7
        if mode == 2:
            p_py.adapt = np.ones(m.arm_data.np, dtype=int)
            p_py.Gamma = np.full(m.arm_data.np, 0.1)
        p_c = c.default_params()
        set_fields(p_c, mode=mode, mu=0.7, adapt=p_py.adapt, Gamma=p_py.Gamma)
        s_py = py.ControlState()
        assert py.control_init(p_py, s_py, q[:m.nj]) == 0
        status_c, s_c = c.init(p_c, q[:m.nj])
        assert status_c == 0
        meas_c = set_fields(c.Measurement(), theta=meas.theta, thetadot=meas.thetadot, rho=meas.rho,
                            rhodot=meas.rhodot, q_e=meas.q_e, q_edot=meas.q_edot)
        des_c = set_fields(c.Desired(), rho=des.rho, rhodot=des.rhodot, rhoddot=des.rhoddot)
        for k in range(3):      # a few steps: the estimator and the estimates move
            status_py, tau_py = py.control_step(p_py, s_py, 0.005 * k, meas, des)
            status_c, tau_c = c.step(p_c, s_c, 0.005 * k, meas_c, des_c)
            assert status_py == status_c == 0, (trial, k, status_py, status_c)
            assert relative_error(tau_c, tau_py) < 1e-12
            for field in ("error_mu", "s_mu", "q_ed", "q_ed_dot", "alpha_hat", "tau_ff"):
                got, want = get(getattr(s_c, field)), np.asarray(getattr(s_py, field), dtype=float)
                assert np.allclose(got, want, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(want).max())), field
        assert np.linalg.norm(s_py.error_mu) > 1e-3      # far from the desired pose: a real error
