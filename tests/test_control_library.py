"""The controller library (runtime_c/flexarm_control.c) and the simulation driver
(runtime_c/flexarm_simulate.c) as ordinary C: each compiles on its own with the strict flags, and
bound to every bundled arm (1 to 5 joints, rigid and flexible, square and redundant task, every
kind of inverse kinematics) through that arm's NAME_control.c. What they compute is tested
through those bindings in test_control.py (C = Python, eqs. 20, 27, 48, 49 recomputed). Also:
the templates place data only, and every C file flexarm ships or emits is in its one style. And
the library on its own, bound to a hand-written arm (tests/c/mock2r.c): the laws recomputed from
that arm's analytic dynamics, C = Python (flexarm.controller on the same arm in numpy)."""
from __future__ import annotations

import re
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from helpers import ROOT, SPEC_IDS, STRICT, CControl, compile_shared, generate, get, model_of, set_fields
from flexarm import controller as flexarm_controller
from flexarm.emit.emit import C_SUFFIXES, clang_format_executable

RUNTIME = ROOT / "runtime_c"
TEMPLATES = ROOT / "templates"
STYLE = TEMPLATES / "flexarm.clang-format"


@pytest.mark.parametrize("source", ["flexarm_control.c", "flexarm_simulate.c"])
def test_library_compiles_on_its_own(source, tmp_path):
    """Without a binding the file is an empty translation unit, so `cc -c *.c` of an emitted
    folder builds; with -Werror nothing in it may warn."""
    subprocess.run(["cc", *STRICT, "-c", str(RUNTIME / source), "-o", str(tmp_path / "x.o")],
                   check=True, capture_output=True, text=True)


@pytest.mark.parametrize("name", SPEC_IDS)
@pytest.mark.parametrize("real", ["double", "float"])
def test_library_compiles_bound_to_every_arm(name, real, tmp_path):
    out = generate(model_of(name), tmp_path / name, real=real).outdir
    flags = ["-Wdouble-promotion", "-Wconversion", "-Wno-sign-conversion"] if real == "float" else []
    result = subprocess.run(["cc", *STRICT, *flags, "-c", "-I", str(out),
                             *[str(p) for p in sorted(out.glob("*.c"))]],
                            capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]


def test_templates_place_data_only():
    """No algorithm in a template: no C loop or solver, no Python loop or function body beyond a
    delegation (the kernels' statements come from the printer, the algorithms from the library)."""
    for template in sorted(TEMPLATES.glob("*.jinja")):
        if template.name == "example_main.c.jinja":
            continue    # a user's control loop to read and copy, written out with the arm's names
        text = template.read_text()
        assert not re.search(r"\bfor\s*\(|\bwhile\s*\(", text), template.name
        assert "flexarm_lu" not in text and "_solve(" not in text, template.name
        if template.name.endswith(".py.jinja"):
            code = re.sub(r"\{%.*?%\}", "", text)
            assert not re.search(r"^\s+for .* in .*:$", code, re.M), template.name


def _formatted(path_or_text, name):
    data = path_or_text.read_bytes() if hasattr(path_or_text, "read_bytes") else path_or_text
    result = subprocess.run([clang_format_executable(), f"--style=file:{STYLE}",
                             f"--assume-filename={name}"], input=data, capture_output=True, check=True)
    return result.stdout == data


def test_runtime_sources_are_in_the_one_style():
    for path in sorted(RUNTIME.iterdir()):
        if path.name.endswith(C_SUFFIXES):
            assert _formatted(path, path.name), f"clang-format the file {path.name}"


def test_emitted_c_is_in_the_one_style(tmp_path):
    made = generate(model_of("canterbury_arm"), tmp_path / "out")
    for name, data in made.files.items():
        if name.endswith(C_SUFFIXES):
            assert _formatted(data, name), name


# -- the library on a hand-written arm (tests/c/mock2r.c), independent of the generator ----------

L1, L2 = 0.5, 0.4
MOCK_ALPHA = np.array([1.2, 0.3, 0.01, 0.12, 0.05, 0.8, 0.2, -0.02, 0.06, 0.03])


def _mock_model():
    """The same 2R as tests/c/mock2r.c, in numpy: what flexarm.controller runs on."""
    def fk(th):
        return np.array([L1 * np.cos(th[0]) + L2 * np.cos(th[0] + th[1]),
                         L1 * np.sin(th[0]) + L2 * np.sin(th[0] + th[1]), th[0] + th[1]])

    def jac(th):
        s1, s12, c1, c12 = np.sin(th[0]), np.sin(th[0] + th[1]), np.cos(th[0]), np.cos(th[0] + th[1])
        return np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12], [1.0, 1.0]])

    def jac_dot(th, thd):
        w = thd[0] + thd[1]
        s1, s12, c1, c12 = np.sin(th[0]), np.sin(th[0] + th[1]), np.cos(th[0]), np.cos(th[0] + th[1])
        return np.array([[-L1 * c1 * thd[0] - L2 * c12 * w, -L2 * c12 * w],
                         [-L1 * s1 * thd[0] - L2 * s12 * w, -L2 * s12 * w], [0.0, 0.0]])

    def mass_and_coriolis(th, thd, alpha):
        c2, s2 = np.cos(th[1]), np.sin(th[1])
        k, b = L1 * (alpha[6] * c2 - alpha[7] * s2), -L1 * (alpha[6] * s2 + alpha[7] * c2)
        M = np.array([[alpha[3] + alpha[4] + alpha[8] + alpha[5] * L1 ** 2 + 2 * k, alpha[8] + k],
                      [alpha[8] + k, alpha[8] + alpha[9]]])
        C = np.array([[b * thd[1], b * (thd[0] + thd[1])], [-b * thd[0], 0.0]])
        return M, C

    def product(th, thd, v, a, alpha):
        M, C = mass_and_coriolis(th, thd, alpha)
        return M @ np.asarray(a, float) + C @ np.asarray(v, float)

    def regressor(th, thd, v, a):
        return np.column_stack([product(th, thd, v, a, e) for e in np.eye(10)])

    def forward_dynamics(q, qd, tau):
        M, C = mass_and_coriolis(q, qd, MOCK_ALPHA)
        return np.linalg.solve(M, np.asarray(tau, float) - C @ np.asarray(qd, float))

    class ModelError(ArithmeticError):
        pass

    def with_params(f):
        """The emitted API: the runtime parameters first (the mock has none)."""
        return lambda p, *args: f(*args)

    return types.SimpleNamespace(
        NQ=2, NJ=2, NE=0, NP=10, NB=0, Params=types.SimpleNamespace,
        rigid_parameters=lambda p: MOCK_ALPHA.copy(), ModelError=ModelError,
        rigid_tip_pose=with_params(fk), rigid_jacobian=with_params(jac),
        rigid_jacobian_dot=with_params(jac_dot), rigid_regressor=with_params(regressor),
        rigid_regressor_product=with_params(product), tip_pose=with_params(fk),
        jacobians=with_params(lambda q: (jac(q), np.zeros((3, 0)))), mass_matrix=None,
        forward_dynamics=with_params(forward_dynamics), mass_and_coriolis=mass_and_coriolis)


@pytest.fixture(scope="module")
def mock(tmp_path_factory):
    out = tmp_path_factory.mktemp("mock2r")
    lib = out / "libmock2r.so"
    subprocess.run(["cc", *STRICT, "-shared", "-fPIC", "-I", str(RUNTIME), "-I", str(ROOT / "tests" / "c"),
                    str(ROOT / "tests" / "c" / "mock2r.c"), "-o", str(lib), "-lm"],
                   check=True, capture_output=True, text=True)
    ks = types.SimpleNamespace(name="mock2r", nq=2, nj=2, ne=0, np=10,
                               arm=types.SimpleNamespace(task=types.SimpleNamespace(rows=(0, 1)), runtime=(),
                                                         trajectory_size=3, task_dimension=3, pose_size=3,
                                                         nj=2, ne=0, gravity=False, planar=True,
                                                         ik=types.SimpleNamespace(kind="planar2"),
                                                         runtime_elastic=False))
    model = _mock_model()
    geometry = dict(bx=0.0, by=0.0, d1x=L1, d1y=0.0, d2x=L2, d2y=0.0, d3x=0.0, d3y=0.0,
                    l1sq=L1 * L1, l2sq=L2 * L2, two_l1l2=2 * L1 * L2, a1=0.0, a2=0.0,
                    reach_hi=1 + 1e-9, reach_lo=-1 - 1e-9)
    arm = flexarm_controller.Arm(model, (0, 1), np.zeros((0, 0)), np.zeros((0, 0)), "planar2",
                                 geometry, {}, [[0.0, 0.0, 0.0]],
                                 {"Kp": [100, 0, 0, 100], "Kd": [10, 0, 0, 10], "Lambda": [5, 0, 0, 5],
                                  "Kn": [0, 0], "mu": 0.0, "dt": 0.005})
    return CControl(lib, ks), flexarm_controller.Controller(arm), model


def _gains(c, py, mode):
    values = dict(mode=mode, mu=1.0, dt=0.005, Kp=np.diag([300.0, 250.0]), Kd=np.diag([15.0, 12.0]))
    if mode == 2:
        values.update(Kp=np.zeros((2, 2)), Lambda=4 * np.eye(2), Gamma=np.full(10, 0.5),
                      adapt=np.ones(10, dtype=int), alpha0=0.5 * MOCK_ALPHA)
    p_c = set_fields(c.default_params(), **values)
    p_py = py.ControlParams()
    for k, v in values.items():
        setattr(p_py, k, np.array(v) if isinstance(v, np.ndarray) else v)
    return p_c, p_py


@pytest.mark.parametrize("mode", [0, 2], ids=["fixed", "adaptive"])
def test_library_on_a_hand_written_arm_is_the_law_and_equals_python(mock, mode):
    """Along a closed loop on the hand-written 2R (a joint quintic, RK4 on its analytic plant):
    C = Python to 1e-12, and in fixed mode tau = J^T J^-T (M(alpha) a + C v) - J^T (Kp e + Kd edot)
    (eqs. 20 and 27) from the analytic M and C."""
    c, py, model = mock
    p_c, p_py = _gains(c, py, mode)

    def c_struct(struct, meas):
        return set_fields(struct, theta=meas.theta, thetadot=meas.thetadot, rho=meas.rho,
                          rhodot=meas.rhodot, q_e=meas.q_e, q_edot=meas.q_edot)
    start, end = np.array([0.3, 1.2]), np.array([0.9, 0.6])
    traj = py.Trajectory(py.TRAJ_JOINT_QUINTIC, start, end, 1.0)
    traj_c = set_fields(c.Trajectory(), kind=1, start=list(start) + [0.0], end=list(end) + [0.0],
                        move_time=1.0, rest_time=0.0, moves=1)
    s_py = py.ControlState()
    assert py.control_init(p_py, s_py, start) == 0
    status, s_c = c.init(p_c, start)
    assert status == 0
    x = np.concatenate([start + 0.01, [0.0, 0.0]])
    worst = 0.0
    for k in range(300):
        t = k * 0.005
        meas = py.measure_ideal(x)
        status, des = py.trajectory_point(traj, t)
        status_c, des_c = c.trajectory_point(traj_c, t)
        assert status == 0 and status_c == 0
        assert np.allclose(get(des_c.rho), des.rho, rtol=0, atol=1e-15)
        status, tau = py.control_step(p_py, s_py, t, meas, des)
        status_c, tau_c = c.step(p_c, s_c, t, c_struct(c.Measurement(), meas), des_c)
        assert status == 0 and status_c == 0
        worst = max(worst, float(np.abs(tau_c - tau).max() / max(np.abs(tau).max(), 1e-12)))
        if mode == 0:
            th, thd = meas.theta, meas.thetadot
            J = model.rigid_jacobian(None, th)[:2]
            v = np.linalg.solve(J, des.rhodot[:2])                                   # eq. 25
            a = np.linalg.solve(J, des.rhoddot[:2] - model.rigid_jacobian_dot(None, th, thd)[:2] @ v)  # eq. 26
            M, C = model.mass_and_coriolis(th, thd, MOCK_ALPHA)
            e, edot = meas.rho[:2] - des.rho[:2], meas.rhodot[:2] - des.rhodot[:2]
            want = J.T @ np.linalg.solve(J.T, M @ a + C @ v) - J.T @ (p_py.Kp @ e + p_py.Kd @ edot)
            assert np.allclose(tau, want, rtol=1e-9, atol=1e-12)
        f = lambda x, u: np.concatenate([x[2:], model.forward_dynamics(None, x[:2], x[2:], u)])  # noqa: E731
        h = 0.005 / 5
        for _ in range(5):
            k1 = f(x, tau)
            k2 = f(x + h / 2 * k1, tau)
            k3 = f(x + h / 2 * k2, tau)
            k4 = f(x + h * k3, tau)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert worst < 1e-12
    assert np.abs(model.rigid_tip_pose(None, x[:2]) - model.rigid_tip_pose(None, end))[:2].max() < 2e-3


def test_library_inverse_kinematics_on_a_hand_written_arm(mock):
    """The planar2 closed form inverts the analytic forward kinematics, the branch nearest the
    warm start; out of reach is a status, not a wrong answer."""
    c, py, model = mock
    p_c = c.default_params()
    rng = np.random.default_rng(3)
    for _ in range(50):
        theta = np.array([rng.uniform(-3, 3), rng.choice([-1, 1]) * rng.uniform(0.2, 2.8)])
        status, got = c.inverse_kinematics(p_c, model.rigid_tip_pose(None, theta), theta + 0.05)
        assert status == 0 and np.abs(got - theta).max() < 1e-9
    assert c.inverse_kinematics(p_c, np.array([1.0, 0.0, 0.0]), np.zeros(2))[0] == \
        flexarm_controller.ERR_IK_UNREACHABLE


def test_the_api_tables_agree_with_the_c_library_and_the_python_one():
    """generator/emit/api.py renders NAME_control.h and the C API reference: its codes are the
    library's FLEXARM_* values and flexarm.controller's constants. The hand-written runtime header
    defines the status codes of flexarm.status's table, no more and no fewer."""
    from flexarm.emit import api
    header = (RUNTIME / "flexarm_control.h").read_text()
    for code in api.CONTROL_STATUS + api.MODES + api.TRAJECTORIES:
        assert re.search(rf"#define FLEXARM_{code.name} {code.value}\b", header), code.name
        python_name = code.name.replace("CONTROL_", "")
        assert getattr(flexarm_controller, python_name) == code.value, code.name
    defined = set(re.findall(r"#define FLEXARM_(CONTROL_\w+) \d+", header))
    assert defined == {code.name for code in api.CONTROL_STATUS}


def test_the_status_codes_are_one_table_read_by_everyone(tmp_path):
    """flexarm.status holds the status codes: importing it loads no numerical library; an emitted
    folder's Python controller reads the copy beside it; a simulated run's words cover every code
    a run can end with, and the statuses the verdict takes for the consequence of a growing motion
    are the table's caused-by-the-motion ones (those of where the arm went, not the caller's
    inputs or parameters)."""
    from helpers import import_module
    from flexarm import status
    from flexarm.sim import run, verdict
    out = generate(model_of("pendulum"), tmp_path / "out").outdir
    assert (out / "flexarm_status.py").read_bytes() == Path(status.__file__).read_bytes()
    library = import_module(out / "pendulum_control.py", "pendulum_status_probe")._library
    assert library.__spec__ is not None and not library.__spec__.parent   # loaded by path
    assert library._CONTROL_STATUS[-1].__module__.endswith("_status")
    assert (library.ERR_PLANT, library.OK) == (status.control_value("CONTROL_ERR_PLANT"), 0)
    probe = ("import sys, flexarm.status; "
             "print(sorted({'numpy', 'sympy', 'scipy', 'casadi', 'jinja2'} & set(sys.modules)))")
    loaded = subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True,
                            text=True).stdout.strip()
    assert loaded == "[]"
    codes = status.RUNTIME_STATUS + status.CONTROL_STATUS
    assert set(run.STATUS_TEXT) == {c.value for c in codes}
    assert run.status_text(0) == "completed"
    by_name = {c.name: c.value for c in status.CONTROL_STATUS}
    assert {by_name["CONTROL_ERR_PLANT"], by_name["CONTROL_ERR_NONFINITE_RESULT"],
            by_name["CONTROL_ERR_SINGULAR_JACOBIAN"]} <= verdict.GROWTH_STATUSES
    assert not {by_name["CONTROL_OK"], by_name["CONTROL_ERR_NONFINITE_INPUT"],
                by_name["CONTROL_ERR_BAD_PARAMETERS"]} & verdict.GROWTH_STATUSES


def test_every_status_code_has_its_words_in_c(tmp_path):
    """NAME_status_string gives the API table's meaning for every model, runtime and controller
    code (they do not overlap), and the runtime's values are flexarm_real.h's."""
    import ctypes
    from flexarm.emit import api
    made = generate(model_of("pendulum"), tmp_path / "out")
    lib = ctypes.CDLL(str(compile_shared(made.outdir, ["pendulum_model.c", "pendulum_control.c"], "p")))
    words = lib.pendulum_status_string
    words.restype = ctypes.c_char_p
    for code in api.MODEL_STATUS + api.RUNTIME_STATUS + api.CONTROL_STATUS:
        assert words(code.value).decode() == code.meaning, code.name
    real_h = (RUNTIME / "flexarm_real.h").read_text()
    for code in api.RUNTIME_STATUS:
        assert re.search(rf"#define FLEXARM_{code.name} {code.value}\b", real_h), code.name
    assert words(999).decode() == "unknown status code"
