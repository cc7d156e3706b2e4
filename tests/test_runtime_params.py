"""Runtime parameters (the spec's `runtime:`): one build for every payload.

The reference for every emitted function with runtime parameters is the same function generated
with those values written into the spec and folded into its constants (`runtime: []`): the
folded path is the one the model tests check against Pinocchio, the independent planar and
spatial reference models and the analytic beam frequencies. Both builds keep the mode shapes of
the spec's values (derive(..., shapes_from=spec)), as a runtime build does by design."""
from __future__ import annotations

import json

import numpy as np
import pytest

import flexarm
from flexarm.spec import load_spec_text
from flexarm.spec.runtime import available, runtime_values, split_vector, with_values
from helpers import (SPEC_DIR, CModel, compile_shared, import_module, random_states,
                     relative_error)

AGREEMENT = 1e-12   # the bound: the two builds differ in the order of their rounding


def _all_runtime(name):
    """The bundled spec with every value it can keep runtime made runtime."""
    spec = flexarm.load_spec(SPEC_DIR / f"{name}.yaml")
    return with_values(spec, {}, runtime=tuple(available(spec)))


def _random_values(model, rng):
    """Runtime values within a factor of 0.5 to 1.5 of the spec's (a damping ratio below 1)."""
    values = model.runtime_defaults * rng.uniform(0.5, 1.5, model.runtime_defaults.size)
    zero = model.runtime_defaults == 0.0
    values[zero] = 1e-4 * rng.standard_normal(zero.sum())   # products of inertia, sy, ...
    k = 0
    for r in model.runtime:
        if r.quantity == "damping_ratio":
            values[k] = rng.uniform(0.0, 0.2)
        if r.quantity == "inertia" and not model.planar:    # a physical tensor: scaled only
            values[k:k + r.size] = np.array(r.values) * rng.uniform(0.5, 1.5)
        k += r.size
    return values


def _build(model, directory, name):
    made = flexarm.generate(model, directory)
    c = CModel(compile_shared(directory, [f"{made.kernels.name}_model.c"], name), made.kernels)
    py = import_module(directory / f"{made.kernels.name}_model.py", f"{name}_model")
    return made, c, py


def _params(py, values):
    from flexarm.sim.backends import params_of
    return params_of(py, values)


@pytest.mark.parametrize("name", ["canterbury_arm", "two_link_flexible", "spatial_3dof"])
def test_runtime_parameters_equal_the_folded_build(name, tmp_path):
    """Every public kernel and forward_dynamics, C and Python, with random runtime values equals
    the build with those values folded in, to 1e-12 (every value runtime: the payload, every
    body's mass properties, each beam's mass, EI, GJ and damping ratio)."""
    spec = _all_runtime(name)
    model = flexarm.derive(spec)
    rng = np.random.default_rng(14)
    values = _random_values(model, rng)
    folded = flexarm.derive(with_values(spec, split_vector(model.runtime, values), runtime=()),
                            shapes_from=spec)
    assert not folded.runtime
    made, c, py = _build(model, tmp_path / "runtime", f"rt_{name}")
    made_f, c_f, py_f = _build(folded, tmp_path / "folded", f"folded_{name}")
    p, p_folded = _params(py, values), _params(py_f, [])
    compared = 0
    for kernel in made.kernels.kernels:
        if not kernel.public or kernel.group != "model":
            continue
        for q, qd in random_states(model, 3, seed=15):
            args = [q if a.name in ("q",) else qd if a.name == "qd" else
                    rng.standard_normal(a.size) for a in kernel.inputs[1:]]
            want_c = c_f(kernel.name, *args)
            got_c = c(kernel.name, values, *args)
            got_py = getattr(py, kernel.name)(p, *args)
            want_py = getattr(py_f, kernel.name)(p_folded, *args)
            for got, want in ((got_c, want_c), (got_py, want_py), (got_c, want_py)):
                for a, b in zip(*(x if isinstance(x, tuple) else (x,) for x in (got, want))):
                    assert relative_error(a, b) < AGREEMENT, (name, kernel.name)
            compared += 1
    for q, qd in random_states(model, 3, seed=16):
        tau = rng.standard_normal(model.nj)
        status, qdd = c.forward_dynamics(q, qd, tau, params=values)
        status_f, qdd_f = c_f.forward_dynamics(q, qd, tau)
        assert status == status_f == 0
        assert relative_error(qdd, qdd_f) < AGREEMENT
        assert relative_error(py.forward_dynamics(p, q, qd, tau),
                              py_f.forward_dynamics(p_folded, q, qd, tau)) < AGREEMENT
    assert compared > 30


def test_clamped_mass_shapes_stay_those_of_the_spec(tmp_path):
    """A clamped_mass beam's shapes come from the spec's payload: the runtime build at another
    payload equals the folded build whose shapes are the spec's (derive(shapes_from=spec)), and
    differs from one derived with the new payload's own shapes (which the docs say it is not)."""
    spec = flexarm.load_spec(SPEC_DIR / "two_link_flexible.yaml")
    model = flexarm.derive(spec)
    values = model.runtime_defaults.copy()
    values[0] *= 3.0                              # payload.mass
    heavier = with_values(spec, split_vector(model.runtime, values), runtime=())
    q = np.array([0.3, -0.4] + [0.01] * model.ne)
    f = model.sx_runtime
    import casadi as ca
    M = ca.Function("M", [f.q, f.P], [f.M])(q, values).full()
    same_shapes = flexarm.derive(heavier, shapes_from=spec).numeric().mass_matrix(q)
    own_shapes = flexarm.derive(heavier).numeric().mass_matrix(q)
    assert relative_error(M, same_shapes) < AGREEMENT
    assert relative_error(M, own_shapes) > 1e-6


def test_default_runtime_is_the_payload_and_an_empty_list_folds_everything(tmp_path):
    spec = flexarm.load_spec(SPEC_DIR / "canterbury_arm.yaml")
    assert [r.key for r in runtime_values(spec)] == ["payload.mass", "payload.first_moment",
                                                     "payload.inertia"]
    text = (SPEC_DIR / "canterbury_arm.yaml").read_text() + "runtime: []\n"
    folded = flexarm.derive(load_spec_text(text, "folded.yaml"))
    assert folded.runtime == ()
    made = flexarm.generate(folded, tmp_path / "out")
    header = (made.outdir / "canterbury_arm_model.h").read_text()
    assert "#define CANTERBURY_ARM_NR 0" in header and "char unused;" in header
    compile_shared(made.outdir, ["canterbury_arm_model.c", "canterbury_arm_control.c"], "folded")


def test_header_python_and_manifest_name_the_runtime_values(tmp_path):
    made = flexarm.generate(SPEC_DIR / "spatial_3dof.yaml", tmp_path / "out")
    header = (made.outdir / "spatial_3dof_model.h").read_text()
    assert "double payload_inertia[SPATIAL_3DOF_PAYLOAD_INERTIA_SIZE];" in header
    assert "#define SPATIAL_3DOF_PAYLOAD_INERTIA_SIZE 6" in header
    assert "void spatial_3dof_mass_matrix(const spatial_3dof_params *p," in header
    manifest = json.loads((made.outdir / "manifest.json").read_text())
    assert manifest["runtime"][0] == {"key": "payload.mass", "field": "payload_mass",
                                      "components": [], "default": [3.0], "unit": "kg"}
    assert manifest["runtime"][2]["components"] == ["xx", "yy", "zz", "xy", "xz", "yz"]
    py = import_module(made.outdir / "spatial_3dof_model.py", "rt_manifest_model")
    p = py.Params()
    assert p.payload_mass == 3.0 and len(p.payload_inertia) == 6
    with pytest.raises(TypeError, match="Params"):
        py.mass_matrix(object(), np.zeros(py.NQ))


def test_non_finite_runtime_parameters_are_a_status_not_nan(tmp_path):
    made = flexarm.generate(SPEC_DIR / "canterbury_arm.yaml", tmp_path / "out")
    c = CModel(compile_shared(made.outdir, ["canterbury_arm_model.c"], "nan_params"), made.kernels)
    values = c.params.copy()
    values[0] = np.nan
    status, qdd = c.forward_dynamics(np.zeros(7), np.zeros(7), np.zeros(3), params=values)
    assert status == 1 and np.all(qdd == 0)     # CANTERBURY_ARM_ERR_NONFINITE_INPUT


def test_rigid_parameters_follow_the_payload():
    """NAME_rigid_parameters(p) is the lumping of the arm with p's payload: against the folded
    spec's parameter values (lumping.py's parallel-axis sums)."""
    spec = flexarm.load_spec(SPEC_DIR / "canterbury_arm.yaml")
    model = flexarm.derive(spec)
    values = np.array([2.0, 0.2, 0.05, 0.1])
    alpha = model.rigid_parameters(values)
    folded = flexarm.derive(with_values(spec, split_vector(model.runtime, values), runtime=()))
    assert relative_error(alpha, folded.parameter_values) < AGREEMENT


def test_the_full_form_controller_reads_a_runtime_stiffness(tmp_path):
    """With every value of the paper's arm runtime (its beams' EI, mass and damping ratio too),
    the full-form controller's eq. 12 estimator takes K_ee and D_ee from NAME_stiffness and
    NAME_damping of its `model` (RUNTIME_ELASTIC) instead of the tables: it gives the folded
    build's torques and estimator state to 1e-12 over a few steps at the spec's values, and the
    estimator's state follows the runtime EI when that is changed."""
    from flexarm.sim.cstructs import set_model_params
    from helpers import CControl, set_fields
    spec = _all_runtime("canterbury_arm")
    built = {}
    for name, s in (("runtime", spec), ("folded", with_values(spec, {}, runtime=()))):
        made = flexarm.generate(flexarm.derive(s), tmp_path / name)
        files = ["canterbury_arm_model.c", "canterbury_arm_control.c"]
        lib = compile_shared(made.outdir, files, f"full_{name}")
        built[name] = CControl(lib, made.kernels)
    assert "#define CANTERBURY_ARM_RUNTIME_ELASTIC 1" in \
        (tmp_path / "runtime" / "canterbury_arm_control.c").read_text()
    model = flexarm.derive(spec)
    num = model.numeric()
    q = np.array([0.2, 0.9, 0.3, 0.004, -0.001, 0.003, 0.0005])
    qd = np.array([0.1, -0.2, 0.3, 0.05, 0.01, -0.04, 0.02])
    Jt, Je = num.jacobians(q)
    rho, rhodot = num.tip_pose(q), Jt @ qd[:3] + Je @ qd[3:]
    taus, states = {}, {}
    for name, c in built.items():
        p = set_fields(c.default_params(), mode=1, mu=0.92, Kp=np.diag([420.0, 560.0, 16.8]),
                       Kd=np.diag([12.0, 16.0, 0.48]))
        status, state = c.init(p, q[:3])
        assert status == 0
        meas = set_fields(c.Measurement(), theta=q[:3], thetadot=qd[:3], rho=rho,
                          rhodot=rhodot, q_e=q[3:], q_edot=qd[3:])
        des = set_fields(c.Desired(), rho=rho + 0.001, rhodot=[0.01, 0.0, 0.0],
                         rhoddot=[0.1, 0.0, 0.0])
        out = [c.step(p, state, 0.005 * k, meas, des) for k in range(3)]
        assert all(s == 0 for s, _ in out)
        taus[name] = np.array([tau for _, tau in out])
        states[name] = np.array(list(state.q_ed))
        if name == "runtime":       # a stiffer beam: the estimator's deflection follows it
            stiff = model.runtime_defaults.copy()
            stiff[[r.key for r in model.runtime].index("b2.EI")] *= 4.0
            set_model_params(p.model, model.runtime, stiff)
            status, state = c.init(p, q[:3])
            for k in range(3):
                c.step(p, state, 0.005 * k, meas, des)
            stiffer = np.array(list(state.q_ed))
    assert relative_error(taus["runtime"], taus["folded"]) < AGREEMENT
    assert relative_error(states["runtime"], states["folded"]) < AGREEMENT
    assert relative_error(stiffer, states["runtime"]) > 1e-3
