"""The emitted controllers (NAME_control.c through ctypes, NAME_control.py) on the paper's arm and
the other bundled specs: C against Python along closed-loop runs, and the control laws (eqs. 20,
27, 44-49) recomputed here independently with numpy and model.numeric()."""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest

from helpers import CControl, compile_shared, generate, get, import_module, set_fields
from helpers import SPEC_IDS, model_of, relative_error
from flexarm.model.arm_data import gauge_positions

AGREE = 1e-12
PI = np.pi
PAPER_ALPHA = ["link2.m", "link3.m", "link1.Izz", "link2.Izz", "link3.Izz", "link2.mx", "link3.mx",
               "rotor1.I", "rotor2.I", "rotor3.I"]
PAPER_GAMMA = [14, 10, 8, 0.7, 0.05, 15, 1, 8, 7, 2]


@lru_cache(maxsize=None)
def built(name, root):
    m = model_of(name)
    made = generate(m, f"{root}/{name}")
    out, ks = made.outdir, made.kernels
    lib = compile_shared(out, [f"{name}_model.c", f"{name}_control.c"], f"{name}_all")
    py = import_module(out / f"{name}_control.py", f"{name}_control")
    return m, ks, CControl(lib, ks), py


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return str(tmp_path_factory.mktemp("control"))


def paper_params(c, py, m, mode):
    """The paper's gains (CONVENTIONS section 5) in both the C and the Python params."""
    p_c, p_py = c.default_params(), py.ControlParams()
    values = dict(mode=mode, mu=0.92, dt=0.005)
    if mode == py.MODE_ADAPTIVE:
        adapt = [1 if n in PAPER_ALPHA else 0 for n in m.parameter_names]
        gamma = [PAPER_GAMMA[PAPER_ALPHA.index(n)] if n in PAPER_ALPHA else 0.0
                 for n in m.parameter_names]
        alpha0 = [0.0 if a else v for a, v in zip(adapt, m.parameter_values)]
        values.update(Kd=np.diag([22.7, 35.2, 0.97]), Kp=np.zeros((3, 3)), Lambda=np.eye(3),
                      Gamma=gamma, adapt=adapt, alpha0=alpha0)
    else:
        values.update(Kp=np.diag([420.0, 560.0, 16.8]), Kd=np.diag([12.0, 16.0, 0.48]))
    set_fields(p_c, **values)
    for k, v in values.items():
        setattr(p_py, k, np.array(v) if isinstance(v, (list, np.ndarray)) else v)
    return p_c, p_py


def c_measurement(c, meas):
    return set_fields(c.Measurement(), theta=meas.theta, thetadot=meas.thetadot, rho=meas.rho,
                      rhodot=meas.rhodot, q_e=meas.q_e, q_edot=meas.q_edot)


def c_desired(c, des):
    return set_fields(c.Desired(), rho=des.rho, rhodot=des.rhodot, rhoddot=des.rhoddot)


def rk4(f, x, u, h):
    k1 = f(x, u)
    k2 = f(x + h / 2 * k1, u)
    k3 = f(x + h / 2 * k2, u)
    k4 = f(x + h * k3, u)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def closed_loop(m, c, py, mode, trajectory, duration, substeps=10, on_step=None):
    """Run the Python controller on the plant (integrated with model.numeric(), independent of the
    emitted code); at every sample feed the same measurement to the C controller too."""
    num = m.numeric()

    def f(x, u):
        return np.concatenate([x[m.n:], num.forward_dynamics(x[:m.n], x[m.n:], u)])

    p_c, p_py = paper_params(c, py, m, mode)
    theta0 = trajectory.start[:m.nj] if trajectory.kind == py.TRAJ_JOINT_QUINTIC else None
    if theta0 is None:
        raise ValueError("start from a joint configuration")
    status_c, s_c = c.init(p_c, theta0)
    s_py = py.ControlState()
    assert status_c == 0 and py.control_init(p_py, s_py, theta0) == 0
    x = np.concatenate([theta0, np.zeros(m.ne), np.zeros(m.n)])
    dt = p_py.dt
    worst = 0.0
    for k in range(int(round(duration / dt))):
        t = k * dt
        meas = py.measure_ideal(x)
        status, des = py.trajectory_point(trajectory, t)
        assert status == 0
        before = (s_py.alpha_hat.copy(), s_py.theta_warm.copy())
        status_py, tau_py = py.control_step(p_py, s_py, t, meas, des)
        status_c, tau_c = c.step(p_c, s_c, t, c_measurement(c, meas), c_desired(c, des))
        assert status_py == 0 and status_c == 0, (k, status_py, status_c)
        worst = max(worst, relative_error(tau_c, tau_py))
        assert relative_error(get(s_c.alpha_hat), s_py.alpha_hat) < AGREE
        if on_step:
            on_step(t, x, meas, des, tau_py, s_py, before, p_py)
        for _ in range(substeps):
            x = rk4(f, x, tau_py, dt / substeps)
    return worst, x


def paper_fixed_trajectory(py):
    """Issue 4's fixed experiment, here as the rigid image of the joint quintic so it starts from
    a joint configuration (the task quintic is tested separately)."""
    return py.Trajectory(py.TRAJ_JOINT_QUINTIC, [-PI / 8, PI / 4, 0.0], [PI / 8, 7 * PI / 16, PI / 3], 3.0)


@pytest.mark.parametrize("mode", [0, 1, 2], ids=["fixed", "fixed_full", "adaptive"])
def test_c_and_python_controllers_give_identical_torques(root, mode):
    m, ks, c, py = built("canterbury_arm", root)
    traj = (paper_fixed_trajectory(py) if mode != 2 else
            py.Trajectory(py.TRAJ_JOINT_QUINTIC, [PI / 4, PI / 4, 0.0], [7 * PI / 16, 7 * PI / 16, PI / 3],
                          3.0, 3.0, 8))
    worst, x = closed_loop(m, c, py, mode, traj, duration=1.5)
    assert worst < AGREE
    assert np.all(np.isfinite(x))


def _independent_terms(m, meas, des, theta_t, p):
    """theta_t's rates and the rigid quantities of section 4.2, from model.numeric() and numpy."""
    num = m.numeric()
    zero = np.zeros(m.ne)
    J_t = num.jacobians(np.concatenate([theta_t, zero]))[0]
    thetadot_t = np.linalg.solve(J_t, meas.rhodot)
    Jdot_t = num.jdot_theta(np.concatenate([theta_t, zero]), np.concatenate([thetadot_t, zero]))
    rigid = np.concatenate([meas.theta, zero])
    J = num.jacobians(rigid)[0]
    e = p.mu * meas.rho + (1 - p.mu) * num.tip_pose(rigid) - des.rho
    edot = p.mu * meas.rhodot + (1 - p.mu) * J @ meas.thetadot - des.rhodot
    return J_t, thetadot_t, Jdot_t, J, e, edot


def test_fixed_gain_law_is_eqs_20_and_27(root):
    m, ks, c, py = built("canterbury_arm", root)
    num = m.numeric()
    checked = []

    def check(t, x, meas, des, tau, s, before, p):
        theta_t = s.theta_warm
        J_t, thetadot_t, Jdot_t, J, e, edot = _independent_terms(m, meas, des, theta_t, p)
        thd = np.linalg.solve(J_t, des.rhodot)                          # eq. 25
        thdd = np.linalg.solve(J_t, des.rhoddot - Jdot_t @ thd)         # eq. 26
        u = num.rigid_mass_matrix(theta_t) @ thdd + num.rigid_coriolis(theta_t, thetadot_t) @ thd
        tau_d = J.T @ np.linalg.solve(J_t.T, u)                         # eq. 27
        tau_fb = -J.T @ (p.Kp @ e + p.Kd @ edot)                        # eqs. 20, 50
        assert relative_error(tau, tau_d + tau_fb) < 1e-10
        assert relative_error(s.tau_ff, tau_d) < 1e-10
        assert relative_error(num.tip_pose(np.concatenate([theta_t, np.zeros(m.ne)])), meas.rho) < 1e-12
        checked.append(t)

    closed_loop(m, c, py, 0, paper_fixed_trajectory(py), duration=1.0, on_step=check)
    assert len(checked) == 200


@pytest.mark.parametrize("mode", [0, 1], ids=["fixed", "fixed_full"])
def test_known_parameters_set_at_run_time_change_the_fixed_gain_torque(root, mode):
    """alpha0 is read at every step in the fixed modes too: with every known parameter scaled after
    control_init, the
    torque of the C and Python controllers is J^T J_t^-T Y alpha + tau_fb, Y the regressor of
    model.numeric() (a CasADi evaluation independent of the emitted code), alpha the new values."""
    m, ks, c, py = built("canterbury_arm", root)
    num = m.numeric()
    scale = np.linspace(0.7, 1.6, ks.np)
    alpha = np.asarray(m.parameter_values) * scale
    p_c, p_py = paper_params(c, py, m, mode)
    x = np.concatenate([[-0.3, 0.9, 0.2], 0.003 * np.ones(m.ne), [0.2, -0.1, 0.3], 0.01 * np.ones(m.ne)])
    meas = py.measure_ideal(x)
    des = py.Desired(meas.rho + np.array([0.01, -0.02, 0.03]), [0.1, 0.05, -0.2], [0.3, -0.4, 0.5])
    s_py = py.ControlState()
    assert py.control_init(p_py, s_py, meas.theta) == 0
    _, s_c = c.init(p_c, meas.theta)
    for k, value in enumerate(alpha):        # changed after init, as a target would mid-run
        p_c.alpha0[k] = value
    p_py.alpha0 = alpha.copy()
    status, tau_py = py.control_step(p_py, s_py, 0.0, meas, des)
    assert status == 0
    status, tau_c = c.step(p_c, s_c, 0.0, c_measurement(c, meas), c_desired(c, des))
    assert status == 0
    theta_t = s_py.theta_warm
    zero = np.zeros(m.ne)
    J_t = num.jacobians(np.concatenate([theta_t, zero]))[0]
    thetadot_t = np.linalg.solve(J_t, meas.rhodot)
    Jdot_t = num.jdot_theta(np.concatenate([theta_t, zero]), np.concatenate([thetadot_t, zero]))
    v = np.linalg.solve(J_t, des.rhodot)                                 # eq. 25
    a = np.linalg.solve(J_t, des.rhoddot - Jdot_t @ v)                   # eq. 26
    Y = num.rigid_regressor(theta_t, thetadot_t, v, a)
    J = (num.jacobians(np.concatenate([meas.theta, meas.q_e[:m.ne]]))[0] if mode == 1
         else num.jacobians(np.concatenate([meas.theta, zero]))[0])
    tau_ff = J.T @ np.linalg.solve(J_t.T, Y @ alpha)                     # eq. 27 with Y alpha
    for tau, state in ((tau_py, s_py), (tau_c, s_c)):
        assert relative_error(get(state.tau_ff), tau_ff) < 1e-9
        assert relative_error(tau, get(state.tau_ff) + get(state.tau_fb)) < 1e-14
    # and the spec's own values give another torque: the run-time values are the ones used
    p_default = paper_params(c, py, m, mode)[1]
    s_default = py.ControlState()
    py.control_init(p_default, s_default, meas.theta)
    _, tau_default = py.control_step(p_default, s_default, 0.0, meas, des)
    assert relative_error(tau_default, tau_py) > 1e-3


def test_adaptive_law_is_eq_48_and_its_update_eq_49(root):
    """The finite difference of the estimates, (alpha_{k+1} - alpha_k) / dt, equals eq. 49's
    -Gamma Y^T J_t^-1 s_mu for the adapted parameters, and the known ones never move."""
    m, ks, c, py = built("canterbury_arm", root)
    num = m.numeric()
    moved = []

    def check(t, x, meas, des, tau, s, before, p):
        alpha_before, _ = before
        theta_t = s.theta_warm
        J_t, thetadot_t, Jdot_t, J, e, edot = _independent_terms(m, meas, des, theta_t, p)
        smu = edot + p.Lambda @ e                                        # eq. 29
        thr = np.linalg.solve(J_t, des.rhodot - p.Lambda @ e)            # eq. 44
        thrr = np.linalg.solve(J_t, des.rhoddot - p.Lambda @ edot - Jdot_t @ thr)   # eq. 45
        Y = num.rigid_regressor(theta_t, thetadot_t, thr, thrr)
        expected_tau = J.T @ np.linalg.solve(J_t.T, Y @ alpha_before) - J.T @ p.Kd @ smu  # eq. 48
        assert relative_error(tau, expected_tau) < 1e-10
        rate = (s.alpha_hat - alpha_before) / p.dt
        expected = -np.asarray(p.Gamma) * (Y.T @ np.linalg.solve(J_t, smu))              # eq. 49
        adapted = np.asarray(p.adapt) == 1
        assert relative_error(rate[adapted], expected[adapted]) < 1e-9
        assert np.all(rate[~adapted] == 0.0)
        moved.append(np.abs(rate[adapted]).max())

    traj = py.Trajectory(py.TRAJ_JOINT_QUINTIC, [PI / 4, PI / 4, 0.0], [7 * PI / 16, 7 * PI / 16, PI / 3],
                         3.0, 3.0, 8)
    closed_loop(m, c, py, 2, traj, duration=1.0, on_step=check)
    assert max(moved) > 0.0


@pytest.mark.parametrize("name", SPEC_IDS)
def test_inverse_kinematics_inverts_the_rigid_kinematics(root, name):
    m, ks, c, py = built(name, root)
    num = m.numeric()
    rows = list(m.task.rows)
    rng = np.random.default_rng(51)
    p_c = c.default_params()
    p_py = py.ControlParams()
    for _ in range(30):
        theta = rng.uniform(-2.5, 2.5, m.nj)
        if m.nj >= 2:
            theta[1] = rng.choice([-1, 1]) * rng.uniform(0.3, 2.5)      # away from the straight arm
        rho = num.tip_pose(np.concatenate([theta, np.zeros(m.ne)]))
        warm = theta + rng.uniform(-0.05, 0.05, m.nj)
        for status, solution in (c.inverse_kinematics(p_c, rho, warm),
                                 py.inverse_kinematics(p_py, rho, warm)):
            assert status == 0
            back = num.tip_pose(np.concatenate([solution, np.zeros(m.ne)]))
            assert np.abs(back[rows] - rho[rows]).max() < 1e-9
            if m.nj <= 3:   # a unique nearest branch: the pose itself
                assert np.abs(solution - theta).max() < 1e-8


def test_inverse_kinematics_reports_unreachable_and_nonfinite(root):
    m, ks, c, py = built("canterbury_arm", root)
    p_c, p_py = c.default_params(), py.ControlParams()
    far = np.array([5.0, 0.0, 0.0])
    assert c.inverse_kinematics(p_c, far, np.zeros(3))[0] == py.ERR_IK_UNREACHABLE
    assert py.inverse_kinematics(p_py, far, np.zeros(3))[0] == py.ERR_IK_UNREACHABLE
    bad = np.array([np.nan, 0.0, 0.0])
    assert c.inverse_kinematics(p_c, bad, np.zeros(3))[0] == py.ERR_NONFINITE_INPUT


def test_newton_inverse_kinematics_reports_non_convergence(root):
    m, ks, c, py = built("five_joint_arm", root)
    p_c = set_fields(c.default_params(), ik_max_iterations=1)
    rho = m.numeric().tip_pose(np.concatenate([[0.3, 1.0, -0.5, 0.8, 0.2], np.zeros(m.ne)]))
    assert c.inverse_kinematics(p_c, rho, np.zeros(5))[0] == py.ERR_IK_NOT_CONVERGED
    far = np.array([50.0, 0.0, 0.0])
    assert c.inverse_kinematics(c.default_params(), far, np.zeros(5))[0] == py.ERR_IK_NOT_CONVERGED


def test_singular_pose_is_reported_not_nan(root):
    """The straight arm (theta_2 = 0) is a kinematic singularity of the 3R: the step refuses it."""
    m, ks, c, py = built("canterbury_arm", root)
    p_c, p_py = paper_params(c, py, m, 0)
    x = np.concatenate([[0.2, 0.0, 0.1], np.zeros(m.ne), np.zeros(m.n)])
    meas = py.measure_ideal(x)
    des = py.Desired(meas.rho)
    s_py = py.ControlState()
    py.control_init(p_py, s_py, meas.theta)
    status, tau = py.control_step(p_py, s_py, 0.0, meas, des)
    assert status == py.ERR_SINGULAR_JACOBIAN and np.all(tau == 0)
    _, s_c = c.init(p_c, meas.theta)
    status, tau = c.step(p_c, s_c, 0.0, c_measurement(c, meas), c_desired(c, des))
    assert status == py.ERR_SINGULAR_JACOBIAN and np.all(tau == 0) and s_c.steps == 0


def test_bad_parameters_are_refused(root):
    m, ks, c, py = built("canterbury_arm", root)
    for bad in (dict(dt=0.0), dict(mu=np.nan), dict(mode=7), dict(ik_max_iterations=0)):
        p = set_fields(c.default_params(), **bad)
        assert c.init(p, np.zeros(3))[0] == py.ERR_BAD_PARAMETERS
    p = c.default_params()
    p.Gamma[0] = -1.0
    assert c.init(p, np.zeros(3))[0] == py.ERR_BAD_PARAMETERS


@pytest.mark.parametrize("kind", [0, 1], ids=["task_quintic", "joint_quintic"])
def test_trajectories_are_smooth_and_consistent(root, kind):
    """rhodot_d and rhoddot_d are the time derivatives of rho_d (central differences), the ends are
    at rest, back-and-forth returns, and C equals Python."""
    m, ks, c, py = built("canterbury_arm", root)
    num = m.numeric()
    a, b = np.array([PI / 4, PI / 4, 0.0]), np.array([7 * PI / 16, 7 * PI / 16, PI / 3])
    if kind == 0:
        a = num.tip_pose(np.concatenate([a, np.zeros(m.ne)]))
        b = num.tip_pose(np.concatenate([b, np.zeros(m.ne)]))
    traj = py.Trajectory(kind, a, b, 3.0, 3.0, 3)
    ctraj = set_fields(c.Trajectory(), kind=kind, start=traj.start, end=traj.end, move_time=3.0,
                       rest_time=3.0, moves=3)
    h = 1e-5
    for t in np.linspace(0.1, 17.9, 40):
        _, d = py.trajectory_point(traj, t)
        _, dp = py.trajectory_point(traj, t + h)
        _, dm = py.trajectory_point(traj, t - h)
        # central differences: truncation h^2/6 |f'''| ~ 2e-10 here, rounding eps |f| / h ~ 1e-11
        assert np.allclose(d.rhodot, (dp.rho - dm.rho) / (2 * h), rtol=0, atol=1e-8)
        assert np.allclose(d.rhoddot, (dp.rhodot - dm.rhodot) / (2 * h), rtol=0, atol=1e-8)
        status, dc = c.trajectory_point(ctraj, t)
        assert status == 0
        assert relative_error(get(dc.rho), d.rho) < AGREE
        assert relative_error(get(dc.rhoddot), d.rhoddot) < AGREE or np.abs(d.rhoddot).max() < 1e-300
    ends = {0.0: a, 3.0: b, 4.5: b, 9.0: a, 15.0: b, 30.0: b}
    for t, where in ends.items():
        _, d = py.trajectory_point(traj, t)
        expected = where if kind == 0 else num.tip_pose(np.concatenate([where, np.zeros(m.ne)]))
        assert np.allclose(d.rho, expected, rtol=0, atol=1e-14) and np.allclose(d.rhodot, 0, rtol=0, atol=1e-14)


@pytest.mark.parametrize("name", ["canterbury_arm", "two_link_flexible", "five_joint_arm"])
def test_strain_gauges_reconstruct_a_cubic_exactly(root, name):
    """A deflection inside the fitted family (c2 x^2 + c3 x^3) is recovered exactly from its
    curvatures; C equals Python."""
    m, ks, c, py = built(name, root)
    for beam in m.spec.beams:
        L = beam.length
        x = gauge_positions(L)
        c2, c3 = 0.013, -0.021
        curvature = 2 * c2 + 6 * c3 * x
        expected = [c2 * L**2 + c3 * L**3, 2 * c2 * L + 3 * c3 * L**2]
        got_c = c.gauges(beam.name, curvature)
        got_py = getattr(py, f"gauges_{beam.name}")(curvature)
        assert relative_error(got_c, expected) < 1e-12
        assert relative_error(got_py, got_c) < AGREE


def test_ideal_measurement_is_the_plant(root):
    m, ks, c, py = built("canterbury_arm", root)
    num = m.numeric()
    rng = np.random.default_rng(52)
    q, qd = rng.standard_normal(m.n) * 0.3, rng.standard_normal(m.n)
    meas = py.measure_ideal(np.concatenate([q, qd]))
    Jt, Je = num.jacobians(q)
    assert relative_error(meas.rho, num.tip_pose(q)) < AGREE
    assert relative_error(meas.rhodot, Jt @ qd[:3] + Je @ qd[3:]) < AGREE


def test_self_motion_damping_is_passive_and_moves_no_task_row(root):
    """A redundant arm's self-motion damping tau_n = -N^T Kn N thetadot (N = I - Jbar J, Jbar the
    M_tt-weighted pseudo-inverse): at random poses its gain D (recovered from the emitted
    controllers by varying the measured thetadot alone, which nothing else of the fixed law
    reads) equals N^T Kn N computed here from model.numeric(), its symmetric part has no
    negative eigenvalue (it only takes energy out; the damping of before did not), it
    accelerates no task row (J M_tt^-1 D = 0), and C equals Python. D is the torque's slope in
    the measured thetadot with Kn less the one with Kn = 0 (eq. 50's rigid rate J thetadot is in
    the PD's rate error), by central differences of +-1e-4 rad/s."""
    m, ks, c, py = built("five_joint_arm", root)
    num, nj = m.numeric(), m.nj
    rows = list(m.task.rows)
    rng = np.random.default_rng(29)
    Kn = rng.uniform(0.5, 3.0, nj)
    p_c, p_py = paper_params(c, py, m, 0)
    for _ in range(6):
        theta = rng.uniform(-1.2, 1.2, nj)
        q = np.concatenate([theta, np.zeros(m.ne)])
        meas = py.measure_ideal(np.concatenate([q, np.zeros(m.n)]))
        des = py.Desired(meas.rho)

        def tau_of(thetadot, backend):
            meas.thetadot = np.asarray(thetadot, dtype=float)
            if backend == "python":
                s = py.ControlState()
                py.control_init(p_py, s, meas.theta)
                status, tau = py.control_step(p_py, s, 0.0, meas, des)
            else:
                _, s = c.init(p_c, meas.theta)
                status, tau = c.step(p_c, s, 0.0, c_measurement(c, meas), c_desired(c, des))
            assert status == 0
            return np.array(tau, dtype=float)

        def slope(backend, gains):
            p_py.Kn = gains.copy()
            for i in range(nj):
                p_c.Kn[i] = gains[i]
            return -np.column_stack([tau_of(h * e, backend) - tau_of(-h * e, backend)
                                     for e in np.eye(nj)]) / (2 * h)

        D, h = {}, 1e-4
        for backend in ("python", "c"):
            D[backend] = slope(backend, Kn) - slope(backend, np.zeros(nj))
        assert relative_error(D["c"], D["python"]) < 1e-8   # differences of nearly equal torques
        Mtt = num.mass_matrix(q)[:nj, :nj]
        J = num.jacobians(q)[0][rows]
        Jbar = np.linalg.solve(Mtt, J.T) @ np.linalg.inv(J @ np.linalg.solve(Mtt, J.T))
        N = np.eye(nj) - Jbar @ J
        expected = N.T @ np.diag(Kn) @ N
        assert np.allclose(D["python"], expected, rtol=0, atol=1e-7 * np.abs(expected).max())
        assert np.linalg.eigvalsh((D["python"] + D["python"].T) / 2).min() > -1e-7 * Kn.max()
        assert np.abs(J @ np.linalg.solve(Mtt, D["python"])).max() < 1e-7 * np.abs(D["python"]).max()
