"""Spatial arms (docs/physics.md, spatial arms): the model against references it did not write.

* Every bundled spatial spec and random flexible chains: the CasADi path (model.numeric())
  against the independent quadrature model flexarm.verify.reference_spatial (M, h, g, K, D, the
  end-effector transform, both Jacobians) at random states; the sympy path against it (the
  emitted C against it: tests/test_generated_model.py).
* Rigid spatial chains with axes off z, rotated offsets, full inertia tensors and gravity against
  Pinocchio: M, h, g, the end-effector pose and Jacobian, and the regressor (Y alpha against
  rnea, Y's columns against computeJointTorqueRegressor).
* A clamped beam bending in two planes with different EI and twisting: the analytic clamped-free
  and clamped-shaft frequencies, and the exact roots of each family's tip-loaded equation.
* The rotating cantilever (robot_specs/spinning_beam.yaml): flapwise and chordwise frequencies
  about a steady spin against Hamza-Cherif & Houmat's table, and the chordwise divergence of the
  model without foreshortening.
"""
from __future__ import annotations

import json
from functools import lru_cache

import numpy as np
import pinocchio as pin
import pytest
import sympy as sp

import flexarm
from flexarm.cli import main
from flexarm.model.analysis import beam_frequencies, spin_frequencies
from flexarm.spec import load_spec_text
from flexarm.verify.reference_spatial import SpatialReferenceModel

from helpers import ROOT, SPATIAL_SPEC_IDS, model_of, random_states, relative_error
from spatial_chains import random_chain

VS_REFERENCE = 1e-10
VS_PINOCCHIO = 1e-12


@pytest.fixture(scope="module", params=SPATIAL_SPEC_IDS)
def spatial(request):
    m = model_of(request.param)
    return m, SpatialReferenceModel(m.spec)


def test_the_bundled_spatial_specs_are_spatial():
    assert {"spatial_3dof", "ur5_flexible", "spinning_beam"} <= set(SPATIAL_SPEC_IDS)


def _bias_scale(M, qd):
    """h is quadratic in the rates: compare it against ||M|| |qd|^2 (it may vanish at a state)."""
    return np.linalg.norm(M) * (qd @ qd)


def test_casadi_path_equals_the_independent_reference(spatial):
    m, ref = spatial
    num = m.numeric()
    assert relative_error(num.stiffness(), ref.stiffness()) < VS_REFERENCE
    assert relative_error(num.damping(), ref.damping()) < VS_REFERENCE
    for q, qd in random_states(m, 8, seed=61):
        M = ref.mass_matrix(q)
        assert relative_error(num.mass_matrix(q), M) < VS_REFERENCE
        h_err = np.linalg.norm(num.bias(q, qd) - ref.bias(q, qd))
        assert h_err < VS_REFERENCE * _bias_scale(M, qd)
        g = ref.gravity(q)
        assert np.abs(num.gravity(q) - g).max() <= VS_REFERENCE * max(1.0, np.abs(g).max())
        assert relative_error(num.tip_transform(q), ref.tip_transform(q)) < VS_REFERENCE
        for got, want in zip(num.jacobians(q), ref.jacobians(q)):
            assert got.shape == want.shape and got.shape[0] == 6
            assert relative_error(got, want) < VS_REFERENCE


@pytest.mark.parametrize("seed", range(6))
def test_random_flexible_spatial_chains_equal_the_reference(seed):
    """Random chains (axes off z, rotated offsets, full tensors, gravity) whose beams bend in one
    or two planes, twist and foreshorten, with every shape family, at deflected states."""
    text, _, _ = random_chain(seed, flexible=True)
    spec = load_spec_text(text)
    m, ref = flexarm.derive(spec), SpatialReferenceModel(spec)
    num = m.numeric()
    assert relative_error(num.stiffness(), ref.stiffness()) < VS_REFERENCE
    for q, qd in random_states(m, 3, seed=seed):
        M = ref.mass_matrix(q)
        assert relative_error(num.mass_matrix(q), M) < VS_REFERENCE
        assert np.linalg.norm(num.bias(q, qd) - ref.bias(q, qd)) < VS_REFERENCE * _bias_scale(M, qd)
        assert relative_error(num.gravity(q), ref.gravity(q)) < VS_REFERENCE
        assert relative_error(num.tip_transform(q), ref.tip_transform(q)) < VS_REFERENCE
        for got, want in zip(num.jacobians(q), ref.jacobians(q)):
            assert got.shape == want.shape
            if want.size:
                assert relative_error(got, want) < VS_REFERENCE


# a small spatial chain with every feature (axes off z, a rotated offset, products of inertia,
# bending in two planes with two shape families, torsion, foreshortening, gravity off the axes)
SMALL_SPATIAL = """\
name: small_spatial
chain:
  - joint: {name: j1, rotor_inertia: 0.1}
  - body: {name: hub, length: 0.1, mass: 0.5, first_moment: [0.02, 0.01, 0.005],
           inertia: {xx: 0.002, yy: 0.003, zz: 0.003, xy: 0.0001}, offset: [0.1, 0.0, 0.05],
           rotation: [0.2, -0.3, 0.4]}
  - joint: {name: j2, axis: [0, 1, 1], rotor_inertia: 0.05}
  - body:
      name: beam
      length: 0.6
      mass: 0.4
      flexible: {EI: 30.0, modes: 2, shape: clamped_mass, damping_ratio: 0.02}
      bending_z: {EI: 45.0, modes: 1, shape: polynomial}
      torsion: {GJ: 20.0, polar_inertia: 0.0002, modes: 1, shape: clamped_mass}
      foreshortening: true
payload: {mass: 1.5, first_moment: [0.05, 0.0, 0.02], inertia: {xx: 0.003, yy: 0.004, zz: 0.004}}
end_effector: {offset: [0.05, 0.01, 0.0]}
gravity: [0.0, -2.0, -9.81]
"""


def _sympy_against_reference(m, with_bias):
    """The sympy model's M, g, T, J (and h) at random states against the reference."""
    ref = SpatialReferenceModel(m.spec)
    q_sym, qd_sym = m.symbols
    terms = [m.M, m.g, m.tip_transform, m.J_theta.row_join(m.J_e)] + ([m.h] if with_bias else [])
    f = sp.lambdify([list(q_sym), list(qd_sym)], terms, cse=True)
    for q, qd in random_states(m, 3, seed=62):
        M, g, T, J, *h = (np.array(v, dtype=float) for v in f(q, qd))
        want_M = ref.mass_matrix(q)
        assert relative_error(M, want_M) < VS_REFERENCE
        assert np.abs(g.ravel() - ref.gravity(q)).max() <= VS_REFERENCE * max(1.0, np.abs(g).max())
        assert relative_error(T, ref.tip_transform(q)) < VS_REFERENCE
        assert relative_error(J, np.hstack(ref.jacobians(q))) < VS_REFERENCE
        if with_bias:
            assert np.linalg.norm(h[0].ravel() - ref.bias(q, qd)) < VS_REFERENCE * _bias_scale(want_M, qd)


@lru_cache(maxsize=1)
def small_spatial():
    """The small chain, derived once: its sympy model (M, C: half a minute) serves two tests."""
    return flexarm.derive(load_spec_text(SMALL_SPATIAL))


def test_sympy_path_equals_the_independent_reference():
    """Every term of the sympy path, and its regressor against the CasADi path's."""
    m = small_spatial()
    _sympy_against_reference(m, with_bias=True)
    theta, thetadot, v, a, _ = m.rigid_symbols
    Y = sp.lambdify([list(theta), list(thetadot), list(v), list(a)], m.Y, cse=True)
    rng = np.random.default_rng(65)
    for _ in range(3):
        state = [rng.standard_normal(m.nj) for _ in range(4)]
        assert relative_error(Y(*state), m.numeric().rigid_regressor(*state)) < 1e-12


def test_sympy_mdot_minus_2c_is_skew():
    """On the sympy model of the small chain: Mdot from sympy's diff of M, C from model.C."""
    m = small_spatial()
    q, qd = m.symbols
    Mdot = sum((m.M.diff(q[k]) * qd[k] for k in range(1, m.n)), m.M.diff(q[0]) * qd[0])
    f = sp.lambdify([list(q), list(qd)], [Mdot, m.C], cse=True)
    for qv, qdv in random_states(m, 5, seed=66):
        Md, C = (np.array(v, dtype=float) for v in f(qv, qdv))
        N = Md - 2 * C
        assert np.linalg.norm(N + N.T) < 1e-11 * (np.linalg.norm(Md) + 2 * np.linalg.norm(C))
        assert np.linalg.norm(N) > 0


def test_sympy_path_of_the_bundled_spatial_arm():
    """spatial_3dof's sympy M, g, T and Jacobians (its sympy h, by the same code as the small
    chain's, takes a minute: its CasADi h is checked above)."""
    _sympy_against_reference(model_of("spatial_3dof"), with_bias=False)


# ------------------------------------------------------------------------------------ Pinocchio
def _pinocchio_regressor_parameters(model):
    """Pinocchio's dynamic parameters per joint: [m, mc, I about the joint origin (6)]."""
    return [model.inertias[j].toDynamicParameters() for j in range(1, model.njoints)]


@pytest.mark.parametrize("seed", range(6))
def test_rigid_spatial_chain_equals_pinocchio(seed):
    text, pin_model, frame = random_chain(seed)
    m = flexarm.derive(load_spec_text(text))
    num, data = m.numeric(), pin_model.createData()
    assert m.nj == pin_model.nv and m.ne == 0
    rng = np.random.default_rng(200 + seed)
    for _ in range(5):
        theta, thetadot, a = (rng.uniform(-np.pi, np.pi, m.nj), rng.standard_normal(m.nj),
                              rng.standard_normal(m.nj))
        M_pin = pin.crba(pin_model, data, theta)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        g_pin = pin.computeGeneralizedGravity(pin_model, data, theta).copy()
        h_pin = pin.nonLinearEffects(pin_model, data, theta, thetadot) - g_pin
        assert relative_error(num.mass_matrix(theta), M_pin) < VS_PINOCCHIO
        assert relative_error(num.gravity(theta), g_pin) < VS_PINOCCHIO
        assert np.linalg.norm(num.bias(theta, thetadot) - h_pin) < VS_PINOCCHIO * _bias_scale(M_pin, thetadot)
        pin.framesForwardKinematics(pin_model, data, theta)
        T = num.tip_transform(theta)
        assert relative_error(T[:3, 3], data.oMf[frame].translation) < VS_PINOCCHIO
        assert relative_error(T[:3, :3], data.oMf[frame].rotation) < VS_PINOCCHIO
        J_pin = pin.computeFrameJacobian(pin_model, data, theta, frame,
                                         pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        assert relative_error(num.jacobians(theta)[0], J_pin) < VS_PINOCCHIO
        # the regressor: Y alpha is the inverse dynamics (rnea counts the rotors, Pinocchio's
        # armature, as crba does)
        Y = num.rigid_regressor(theta, thetadot, thetadot, a)
        tau = pin.rnea(pin_model, data, theta, thetadot, a).copy()
        assert relative_error(Y @ m.parameter_values, tau) < VS_PINOCCHIO
        # ... and its columns, joint by joint, are Pinocchio's (ten per link; then the rotor's)
        Y_pin = pin.computeJointTorqueRegressor(pin_model, data, theta, thetadot, a)
        for i in range(m.nj):
            ours = Y[:, 11 * i:11 * i + 10]
            assert relative_error(ours, Y_pin[:, 10 * i:10 * i + 10]) < VS_PINOCCHIO
            assert relative_error(Y[:, 11 * i + 10], np.eye(m.nj)[i] * a[i]) < VS_PINOCCHIO
        assert m.parameter_names[:11] == ["link1.m", "link1.mx", "link1.my", "link1.mz", "link1.Ixx",
                                          "link1.Ixy", "link1.Iyy", "link1.Ixz", "link1.Iyz",
                                          "link1.Izz", "rotor1.I"]
    # the lumped links are the bodies Pinocchio holds (each about its joint's frame)
    ours = m.parameter_values.reshape(m.nj, 11)[:, :10]
    assert relative_error(ours, np.array(_pinocchio_regressor_parameters(pin_model))) < VS_PINOCCHIO


# ---------------------------------------------------------------------------- beam frequencies
# roots of 1 + cos(bL) cosh(bL) = 0 (Meirovitch, Elements of Vibration Analysis, table 7.2)
CLAMPED_FREE = np.array([1.87510406871196, 4.69409113297418, 7.85475743823761])
TWO_PLANES = """\
name: clamped
chain:
  - joint: {name: j1, rotor_inertia: 1.0}
  - body:
      name: beam
      length: 0.8
      mass: 0.6
      flexible: {EI: 40.0, modes: 3, shape: SHAPE}
      bending_z: {EI: 90.0, modes: 3, shape: SHAPE}
      torsion: {GJ: 25.0, polar_inertia: 0.0004, modes: 3, shape: SHAPE}
PAYLOAD"""


def _families(m):
    return {b["family"]: b for b in beam_frequencies(m)}


def test_a_beam_bending_in_two_planes_and_twisting_has_the_analytic_frequencies():
    """Clamped-free: w_k = (b_k L)^2 sqrt(EI / (rhoA L^4)) per plane (its own EI), and the shaft's
    w_k = (2k - 1) pi / (2L) sqrt(GJ / rhoJ_p) (Rao, Mechanical Vibrations, torsion of shafts)."""
    m = flexarm.derive(load_spec_text(TWO_PLANES.replace("SHAPE", "clamped_free")
                                      .replace("PAYLOAD", "")))
    L, rho_a = 0.8, 0.6 / 0.8
    got = _families(m)
    for family, EI in (("bending y", 40.0), ("bending z", 90.0)):
        want = CLAMPED_FREE**2 * np.sqrt(EI / (rho_a * L**4)) / (2 * np.pi)
        assert np.allclose(got[family]["frequencies_hz"], want, rtol=1e-9, atol=0)
    want = (2 * np.arange(1, 4) - 1) * np.pi / (2 * L) * np.sqrt(25.0 / 0.0004) / (2 * np.pi)
    assert np.allclose(got["torsion"]["frequencies_hz"], want, rtol=1e-9, atol=0)
    # and the arm's: with the joint locked the families decouple (K_ee, M_ee)
    q = np.zeros(m.n)
    M, K = m.numeric().mass_matrix(q)[1:, 1:], m.K[1:, 1:]
    locked = np.sort(np.sqrt(np.linalg.eigvals(np.linalg.solve(M, K)).real)) / (2 * np.pi)
    every = np.sort(np.concatenate([b["frequencies_hz"] for b in got.values()]))
    assert np.allclose(locked, every, rtol=1e-9)


def test_clamped_mass_shapes_are_the_exact_roots_of_each_family():
    """A payload at the tip: each family's own basis gives the exact frequencies of its tip-loaded
    equation (bending: CONVENTIONS' frequency equation with the outboard inertia about the tip's z
    or y; torsion: b L tan(b L) = rhoJ_p L / J_t with the inertia about x)."""
    payload = "payload: {mass: 0.9, inertia: {xx: 0.002, yy: 0.004, zz: 0.003}}\n"
    m = flexarm.derive(load_spec_text(TWO_PLANES.replace("SHAPE", "clamped_mass")
                                      .replace("PAYLOAD", payload)))
    got = _families(m)
    assert got["bending y"]["tip_inertia"] == pytest.approx(0.003)
    assert got["bending z"]["tip_inertia"] == pytest.approx(0.004)
    assert got["torsion"]["tip_inertia"] == pytest.approx(0.002)
    for b in got.values():
        assert np.allclose(b["frequencies_hz"], b["exact_hz"], rtol=1e-9, atol=0)
    # the torsion root, from its equation written out here
    lam = 2 * np.pi * got["torsion"]["exact_hz"][0] * 0.8 / np.sqrt(25.0 / 0.0004)
    assert lam * np.tan(lam) == pytest.approx(0.0004 * 0.8 / 0.002, rel=1e-9)


# ----------------------------------------------------------------------- the spinning cantilever
# Hamza-Cherif & Houmat, "Natural frequencies of rotating cantilever flexible beams by using the
# p-version of the finite element method", 24th ICAS Congress (2004), table 2 (hub radius 0,
# slenderness 70): dimensionless gamma -> (flapwise 1, chordwise 1) in w sqrt(rhoA L^4 / EI).
# Their chordwise values are of the axially extensible beam. (Read from the table's transcription in
# the test suite of an Octave finite-element package; the flapwise values agree to 1e-4 with the
# classic inextensible ones of Wright, Smith, Thresher & Wang, J. Appl. Mech. 49 (1982), as
# reproduced by Banerjee, J. Sound Vib. 233 (2000).)
HAMZA_CHERIF_HOUMAT = {2: (4.1373, 3.6195), 4: (5.5850, 3.888), 6: (7.3603, 4.2393),
                       8: (9.2568, 4.6105), 10: (11.2023, 4.97)}
RITZ_TOLERANCE = 0.005       # the 0.5 % flapwise (5 modes: 0.03 % seen at gamma 10)


def _spinning(foreshortening=True):
    m = model_of("spinning_beam")
    if not foreshortening:
        text = (ROOT / "robot_specs" / "spinning_beam.yaml").read_text()
        m = flexarm.derive(load_spec_text(text.replace("foreshortening: true",
                                                       "foreshortening: false")))
    beam = m.spec.beams[0]
    unit = np.sqrt(beam.flexible.EI / (beam.mass / beam.length * beam.length**4))
    return m, unit


def _first(modes, family, unit):
    return next(2 * np.pi * x["frequency_hz"] / unit for x in modes if x["family"] == family)


@pytest.mark.parametrize("gamma", sorted(HAMZA_CHERIF_HOUMAT))
def test_rotating_cantilever_matches_the_published_table(gamma):
    m, unit = _spinning()
    beam = m.spec.beams[0]
    assert beam.bending_z.EI == beam.flexible.EI    # the table is for a beam equal in both planes
    result = spin_frequencies(m, 0, gamma * unit)
    assert result["stable"]
    flap = _first(result["modes"], "bar bending z", unit)     # out of the rotation plane
    chord = _first(result["modes"], "bar bending y", unit)    # in it
    flap_pub, chord_pub = HAMZA_CHERIF_HOUMAT[gamma]
    assert abs(flap - flap_pub) <= RITZ_TOLERANCE * flap_pub
    # an inextensible beam's chordwise operator is the flapwise one minus gamma^2 (the in-plane
    # centrifugal softening): w_c^2 = w_f^2 - gamma^2, to the Ritz basis' rounding
    assert chord == pytest.approx(np.sqrt(flap**2 - gamma**2), rel=1e-9)
    # the source's chordwise values are lower by what axial extensibility adds (its Coriolis
    # coupling of stretch and chordwise motion): ours lie between theirs and the inextensible value
    inextensible = np.sqrt(flap_pub**2 - gamma**2)
    assert chord_pub * (1 - RITZ_TOLERANCE) <= chord <= inextensible * (1 + RITZ_TOLERANCE)


def test_without_foreshortening_the_spinning_beam_softens_until_it_diverges():
    """The assumed-mode beam without geometric stiffness (Kane, Ryan & Banerjee 1987): flapwise
    frequencies do not change with the spin, chordwise w_c^2 = w_0^2 - Omega^2, so the first
    chordwise mode diverges past gamma = 1.8751^2 = 3.516."""
    m, unit = _spinning(foreshortening=False)
    w0 = CLAMPED_FREE[0] ** 2
    below = spin_frequencies(m, 0, 3.0 * unit)
    assert below["stable"]
    assert _first(below["modes"], "bar bending z", unit) == pytest.approx(w0, rel=1e-9)
    assert _first(below["modes"], "bar bending y", unit) == pytest.approx(np.sqrt(w0**2 - 9.0), rel=1e-9)
    above = spin_frequencies(m, 0, 4.0 * unit)
    assert not above["stable"]
    growing = [x for x in above["modes"] if x["state"] == "growing"]
    assert [x["family"] for x in growing] == ["bar bending y"]
    assert growing[0]["growth_per_s"] == pytest.approx(np.sqrt(16.0 - w0**2) * unit, rel=1e-9)
    # with foreshortening the same speed is stable
    assert spin_frequencies(_spinning()[0], 0, 4.0 * _spinning()[1])["stable"]


def test_check_prints_the_modes_about_a_spin(capsys):
    spec = str(ROOT / "robot_specs" / "spinning_beam.yaml")
    assert main(["check", spec, "--spin", "j1=145.7"]) == 0
    out = capsys.readouterr().out
    assert "elastic modes about a steady spin of j1 at 145.7 rad/s" in out
    assert "stable about the spin" in out
    assert main(["check", spec, "--spin", "j1=145.7", "--json"]) == 0
    s = json.loads(capsys.readouterr().out)["spin"]
    assert s["joint"] == "j1" and s["rate_rad_s"] == 145.7 and s["stable"]
    assert main(["check", spec, "--spin", "j7=3"]) == 2
    assert "--spin: expected JOINT=RATE" in capsys.readouterr().err


# ----------------------------------------------------------------------------- spec validation
SPATIAL_ARM = """\
name: arm
chain:
  - joint: {name: j1, axis: AXIS}
  - body: {name: b1, length: 0.3, mass: 1.0, first_moment: [0.15, 0, 0], inertia: INERTIA}
  - body:
      name: beam
      length: 0.5
      mass: 0.2
      flexible: {EI: 40.0, modes: 1}
      TORSION
payload: {mass: 1.0, inertia: PAYLOAD}
"""
GOOD = {"AXIS": "[0, 1, 0]", "INERTIA": "{xx: 0.001, yy: 0.03, zz: 0.03}",
        "TORSION": "torsion: {GJ: 10.0, polar_inertia: 0.0001, modes: 1}",
        "PAYLOAD": "{xx: 0.001, yy: 0.001, zz: 0.001}"}


def _spatial_text(**changes):
    text = SPATIAL_ARM
    for key, value in {**GOOD, **changes}.items():
        text = text.replace(key, value)
    return text


def test_a_good_spatial_spec_loads():
    spec = load_spec_text(_spatial_text(), "arm.yaml")
    assert not spec.is_planar and spec.beams[0].modes == 2


def test_an_inertia_left_out_is_the_zero_tensor():
    """A body with a first moment and no inertia has none about its centre of mass either: refused
    (a point mass off the origin has m (|c|^2 1 - c c^T) about it)."""
    text = _spatial_text().replace(", inertia: {xx: 0.001, yy: 0.03, zz: 0.03}}", "}")
    with pytest.raises(flexarm.SpecError) as info:
        load_spec_text(text, "arm.yaml")
    assert "arm.yaml:4: chain[1].body: unphysical rigid body" in str(info.value)
    assert "the entries not written are 0" in str(info.value)


def test_every_problem_of_a_spatial_spec_is_reported_at_once():
    """A zero axis and a number for an inertia tensor, both reported in one pass."""
    with pytest.raises(flexarm.SpecError) as info:
        load_spec_text(_spatial_text(AXIS="[0, 0, 0]", INERTIA="0.03"), "arm.yaml")
    text = str(info.value)
    assert "arm.yaml:3: chain[0].joint.axis" in text and "arm.yaml:4: chain[1].body.inertia" in text


@pytest.mark.parametrize("change, line, key, fragment", [
    ({"AXIS": "[0, 0, 0]"}, 3, "chain[0].joint.axis", "has no direction"),
    ({"AXIS": "[0, 1]"}, 3, "chain[0].joint.axis", "three numbers"),
    ({"AXIS": "[0, .nan, 1]"}, 3, "chain[0].joint.axis[1]", "finite"),
    ({"INERTIA": "{xx: 0.001, yy: 0.001, zz: 0.03}"}, 4, "chain[1].body", "negative principal"),
    ({"INERTIA": "{xx: 0.001, yy: 0.03, zz: 0.3}"}, 4, "chain[1].body", "triangle inequality"),
    ({"INERTIA": "0.03"}, 4, "chain[1].body.inertia", "only a planar chain"),
    ({"INERTIA": "{xx: 0.001, yy: 0.03, zz: 0.03, yzz: 1}"}, 4, "chain[1].body.inertia.yzz",
     "did you mean"),
    ({"TORSION": "torsion: {GJ: 10.0, modes: 1}"}, 10, "chain[2].body.torsion.polar_inertia",
     "missing required key"),
    ({"TORSION": "torsion: {GJ: 10.0, polar_inertia: 0.0001, modes: 9, shape: polynomial}"}, 10,
     "chain[2].body.torsion.modes", "at most 7 modes"),
    ({"AXIS": "[0, 1, 0], lower_limit: 1.0, upper_limit: -1.0"}, 3, "chain[0].joint.lower_limit",
     "above upper_limit"),
    ({"PAYLOAD": "0.001"}, 11, "payload.inertia", "only a planar chain"),
])
def test_each_bad_spatial_input_names_file_line_and_key(change, line, key, fragment):
    with pytest.raises(flexarm.SpecError) as info:
        load_spec_text(_spatial_text(**change), "arm.yaml")
    text = str(info.value)
    assert f"arm.yaml:{line}: {key}: " in text and fragment in text, text


def test_every_planar_spec_keeps_its_planar_model():
    """A planar chain written with the spatial keys (axis [0, 0, 1], 3-D vectors with z = 0, an
    inertia tensor) is the same planar model as the one written the old way."""
    old = flexarm.derive(load_spec_text("""\
name: a
chain:
  - joint: {name: j1, rotor_inertia: 0.1}
  - body: {name: b, length: 0.4, mass: 1.0, first_moment: 0.2, first_moment_y: 0.01, inertia: 0.06}
  - joint: {name: j2}
  - body: {name: c, length: 0.3, mass: 0.5, first_moment: 0.1, inertia: 0.03}
gravity: [0, -9.81]
"""))
    new = flexarm.derive(load_spec_text("""\
name: a
chain:
  - joint: {name: j1, axis: [0, 0, 2], rotor_inertia: 0.1}
  - body: {name: b, length: 0.4, mass: 1.0, first_moment: [0.2, 0.01, 0], offset: [0.4, 0, 0],
           inertia: {xx: 0.01, yy: 0.05, zz: 0.06}}
  - joint: {name: j2}
  - body: {name: c, length: 0.3, mass: 0.5, first_moment: 0.1, inertia: 0.03}
gravity: [0, -9.81, 0]
"""))
    assert old.planar and new.planar and new.parameter_names == old.parameter_names
    rng = np.random.default_rng(64)
    for _ in range(5):
        q, qd = rng.uniform(-3, 3, 2), rng.standard_normal(2)
        a, b = old.numeric(), new.numeric()
        for f in ("mass_matrix", "gravity", "tip_pose", "tip_transform"):
            assert np.array_equal(getattr(a, f)(q), getattr(b, f)(q)), f
        assert np.array_equal(a.bias(q, qd), b.bias(q, qd))


def test_implausible_stiffness_of_every_family_warns():
    """bending_z's EI and torsion's GJ get the check flexible.EI has: a first clamped mode outside
    0.01 Hz to 10 kHz is a unit mistake (torsion's first mode: sqrt(GJ / rhoJ_p) / 4L)."""
    spec = load_spec_text(_spatial_text(TORSION="bending_z: {EI: 1e11, modes: 1}\n      "
                                        "torsion: {GJ: 1e-6, polar_inertia: 1.0, modes: 1}"), "arm.yaml")
    text = "\n".join(spec.warnings)
    assert "chain[2].body.bending_z.EI: EI = 1e+11 N m^2" in text
    assert "chain[2].body.torsion.GJ: GJ = 1e-06 N m^2" in text and "0.0005 Hz" in text   # sqrt(1e-6 / 1) / (4 x 0.5 m)
