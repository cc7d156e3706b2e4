"""Foreshortening on planar chains: a planar spec may write `foreshortening: true` (the term lives
in the plane), and its planar model is the spatial model of the same arm restricted to the
plane. The reference is flexarm's spatial formulation (checked against Pinocchio and Exudyn
elsewhere) of the same arm written in the spatial form: inertia tensors, and an end-effector
offset of 1e-300 m out of the plane that makes the chain spatial without changing a number."""
from __future__ import annotations

import re

import casadi as ca
import numpy as np
import pytest
import sympy as sp

import flexarm
from flexarm.model.analysis import spin_frequencies
from flexarm.model.composite_inertia import composite_inertia_mass_matrix

ARM = """\
name: fs_arm
chain:
  - joint: {name: j1, rotor_inertia: 0.1}
  - body: {name: hub, length: 0.1, mass: 2.0, first_moment: 0.08, inertia: 0.01}
  - body:
      name: b1
      length: 0.6
      mass: 0.3
      flexible: {EI: 20.0, modes: 3, shape: clamped_mass, damping_ratio: 0.01}
      foreshortening: true
  - body: {name: elbow, length: 0.05, mass: 1.0, first_moment: 0.02, first_moment_y: 0.01, inertia: 0.004}
  - joint: {name: j2, rotor_inertia: 0.05}
  - body:
      name: b2
      length: 0.4
      mass: 0.2
      flexible: {EI: 10.0, modes: 2, shape: polynomial}
      foreshortening: true
payload: {mass: 1.5, first_moment: 0.1, inertia: 0.03}
gravity: [0.0, -9.81]
"""


def spatial_form(text: str) -> str:
    """The same arm as a spatial chain: each I_zz as the tensor of a body in the plane
    (I_xx = I_yy = I_zz, so that the tensor about the centre of mass is physical), gravity and the
    end-effector offset with their z."""
    text = re.sub(r"(?<!rotor_)inertia: ([0-9.]+)", r"inertia: {xx: \1, yy: \1, zz: \1}", text)
    return text.replace("gravity: [0.0, -9.81]",
                        "gravity: [0.0, -9.81, 0.0]\nend_effector: {offset: [0, 0, 1e-300]}")


@pytest.fixture(scope="module")
def models():
    planar = flexarm.spec.load_spec_text(ARM, "fs_arm.yaml")
    spatial = flexarm.spec.load_spec_text(spatial_form(ARM), "fs_arm_spatial.yaml")
    assert planar.is_planar and not spatial.is_planar
    return flexarm.derive(planar), flexarm.derive(spatial)


def _states(model, count=4):
    rng = np.random.default_rng(7)
    scale = np.r_[np.ones(model.nj), 0.05 * np.ones(model.ne)]   # large deflections: u_f matters
    return [(rng.uniform(-1, 1, model.n) * scale * 2, rng.uniform(-2, 2, model.n))
            for _ in range(count)]


def test_planar_model_is_the_spatial_one_in_its_plane(models):
    planar, spatial = models
    P, S = planar.numeric(), spatial.numeric()
    for q, qd in _states(planar):
        M = P.mass_matrix(q)
        assert np.allclose(M, S.mass_matrix(q), rtol=0, atol=1e-12 * np.abs(M).max())
        h = P.bias(q, qd)
        assert np.allclose(h, S.bias(q, qd), rtol=0, atol=1e-12 * max(np.abs(h).max(), 1.0))
        g = P.gravity(q)
        assert np.allclose(g, S.gravity(q), rtol=0, atol=1e-12 * np.abs(g).max())
        Jt, Je = P.jacobians(q)
        St, Se = S.jacobians(q)
        assert np.allclose(Jt[:2], St[:2], atol=1e-14) and np.allclose(Je[:2], Se[:2], atol=1e-14)
        assert np.allclose(Jt[2], St[5], atol=1e-14) and np.allclose(Je[2], Se[5], atol=1e-14)
        x, y, phi = P.tip_pose(q)
        T = S.tip_transform(q)
        assert np.allclose([x, y], T[:2, 3], atol=1e-14)
        assert np.isclose(phi % (2 * np.pi), np.arctan2(T[1, 0], T[0, 0]) % (2 * np.pi), atol=1e-13)


def test_foreshortening_changes_the_planar_model(models):
    """The term is there: without it the same arm's tip is further out by u_f(L) and its
    mass matrix differs at a deflected state."""
    planar, _ = models
    plain = flexarm.derive(flexarm.spec.load_spec_text(
        ARM.replace("      foreshortening: true\n", ""), "plain.yaml"))
    q, _ = _states(planar, 1)[0]
    assert np.linalg.norm(planar.numeric().tip_pose(q)[:2] - plain.numeric().tip_pose(q)[:2]) > 1e-5
    assert np.abs(planar.numeric().mass_matrix(q) - plain.numeric().mass_matrix(q)).max() > 1e-6


def test_sympy_and_composite_routes_agree(models):
    """The readable sympy M and the composite-inertia M (the routes the emitter chooses among)
    against the CasADi path's AD of the kinetic energy."""
    planar, _ = models
    q, _ = _states(planar, 1)[0]
    reference = planar.numeric().mass_matrix(q)
    symbols, _ = planar.symbols
    sympy_M = np.array(sp.lambdify(list(symbols), planar.M, "numpy")(*q), dtype=float)
    assert np.allclose(sympy_M, reference, rtol=0, atol=1e-12 * np.abs(reference).max())
    composite = composite_inertia_mass_matrix(planar.sx, planar.nj, planar.ne, True)
    value = np.array(ca.Function("M", [planar.sx.q], [composite])(q))
    assert np.allclose(value, reference, rtol=0, atol=1e-12 * np.abs(reference).max())


def test_spinning_planar_beam_stiffens():
    """A beam spinning in its plane gains stiffness with foreshortening (Kane, Ryan and Banerjee
    1987: the first bending frequency rises with the spin) and softens without it."""
    text = ARM.replace("gravity: [0.0, -9.81]\n", "")
    with_fs = flexarm.derive(flexarm.spec.load_spec_text(text, "spin.yaml"))
    without = flexarm.derive(flexarm.spec.load_spec_text(
        text.replace("      foreshortening: true\n", ""), "spin_plain.yaml"))
    theta = np.array([0.0, 0.3])
    rest = spin_frequencies(with_fs, 0, 0.0, theta)["modes"][0]["frequency_hz"]
    spun = spin_frequencies(with_fs, 0, 6.0, theta)
    soft = spin_frequencies(without, 0, 6.0, theta)
    assert spun["stable"]
    assert spun["modes"][0]["frequency_hz"] > rest > soft["modes"][0]["frequency_hz"]


def test_planar_reference_model_has_foreshortening(models):
    """flexarm's independent planar reference (verify/reference.py: its own shapes, world
    positions with u_f by nested quadrature, AD) against the model: M, h, g, the pose and the
    Jacobians."""
    from flexarm.verify.checks import reference_model
    planar, _ = models
    ref = reference_model(planar.spec)
    num = planar.numeric()
    for q, qd in _states(planar, 3):
        r = ref.evaluate(q, qd)
        M = num.mass_matrix(q)
        assert np.allclose(r["M"], M, rtol=0, atol=1e-10 * np.abs(M).max())
        h = num.bias(q, qd)
        assert np.allclose(r["h"], h, rtol=0, atol=1e-10 * r["h_scale"])
        g = num.gravity(q)
        assert np.allclose(r["g"], g, rtol=0, atol=1e-10 * np.abs(g).max())
        assert np.allclose(r["rho"], num.tip_pose(q), atol=1e-12)
        Jt, Je = num.jacobians(q)
        assert np.allclose(r["J_theta"], Jt, atol=1e-12) and np.allclose(r["J_e"], Je, atol=1e-12)


def test_emitted_code_has_foreshortening(models, tmp_path):
    """The emitted C (strict flags, ctypes) and Python of the planar arm against model.numeric():
    M, h, g, the pose, both Jacobians and forward dynamics; and the pose from the gauges' tip
    values (its foreshortening the cubic's through them), C as Python."""
    from helpers import CModel, compile_shared, generate, import_module, relative_error
    planar, _ = models
    made = generate(planar, tmp_path / "out")
    c = CModel(compile_shared(made.outdir, ["fs_arm_model.c"], "fs_arm_model"), made.kernels)
    py = import_module(made.outdir / "fs_arm_model.py", "fs_arm_model")
    num = planar.numeric()
    rng = np.random.default_rng(3)
    for q, qd in _states(planar, 3):
        Jt, Je = c("jacobians", q)
        assert relative_error(c("mass_matrix", q), num.mass_matrix(q)) < 1e-12
        assert relative_error(c("bias", q, qd), num.bias(q, qd)) < 1e-10
        assert relative_error(c("gravity", q), num.gravity(q)) < 1e-12
        assert relative_error(c("tip_pose", q), num.tip_pose(q)) < 1e-12
        assert relative_error(Jt, num.jacobians(q)[0]) < 1e-12
        assert relative_error(Je, num.jacobians(q)[1]) < 1e-12
        tau = rng.standard_normal(planar.nj)
        status, qdd = c.forward_dynamics(q, qd, tau)
        f = np.r_[tau, np.zeros(planar.ne)] - num.bias(q, qd) - planar.K @ q - planar.D @ qd \
            - num.gravity(q)
        assert status == 0 and relative_error(qdd, np.linalg.solve(num.mass_matrix(q), f)) < 1e-10
        assert relative_error(py.mass_matrix(py.Params(), q), num.mass_matrix(q)) < 1e-12
    theta = rng.uniform(-1, 1, planar.nj)
    tips = 0.02 * rng.standard_normal(2 * len(planar.spec.beams))
    pose = c("tip_pose_from_beam_tips", theta, tips)
    assert np.all(np.isfinite(pose)) and relative_error(
        pose, py.tip_pose_from_beam_tips(py.Params(), theta, tips)) < 1e-12
