"""Realistic sensing of a spatial arm (paper section 7.1 per deformation family): per beam,
bending gauges in both planes fitted by eq. 51's cubic and shear gauges fitted by the twist
b1 x + b2 x^2, the end-effector transform from the joint angles and the beam tips, the emitted C
and Python gauge functions, and the realistic closed loop in both backends."""
from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np
import pytest

from helpers import (ROOT, CModel, compile_shared, generate, import_module, model_of, random_states,
                     relative_error)
import flexarm
from flexarm import controller as library
from flexarm.model.arm_data import gauge_positions
from flexarm.sim.backends import _RateFilter
from flexarm.sim.run import metrics, simulate
from flexarm.spec.scenario import load_scenario, load_scenario_text
from flexarm.tuning.certificate import gauge_jacobian

SPATIAL_FIXED = ROOT / "robot_specs" / "scenarios" / "spatial_fixed.yaml"
BACKENDS_AGREE = 1e-9
EXACT = 1e-12

# Polynomial shapes inside the fitted families (bending x^2, x^3; twist x, x^2), so the gauges
# see every deflection exactly: upper bends along y and twists, fore bends along y and z and
# foreshortens (the tip kernel's cubic foreshortening is then exact too).
GAUGE_ARM = """\
name: gauge_arm
chain:
  - joint: {name: j1, rotor_inertia: 0.05}
  - body:
      name: hub
      length: 0.1
      mass: 1.0
      first_moment: [0.05, 0.0, 0.0]
      inertia: {xx: 0.001, yy: 0.01, zz: 0.01}
  - joint: {name: j2, axis: [0, 1, 0], rotor_inertia: 0.05}
  - body:
      name: upper
      length: 0.5
      mass: 0.4
      flexible: {EI: 60.0, modes: 2, shape: polynomial, damping_ratio: 0.02}
      torsion: {GJ: 10.0, polar_inertia: 0.001, modes: 2, shape: polynomial}
  - joint: {name: j3, axis: [0, 1, 0], rotor_inertia: 0.02}
  - body:
      name: fore
      length: 0.4
      mass: 0.3
      flexible: {EI: 40.0, modes: 1, shape: polynomial, damping_ratio: 0.02}
      bending_z: {EI: 50.0, modes: 2, shape: polynomial}
      foreshortening: true
payload:
  mass: 0.5
  first_moment: [0.0, 0.0, 0.0]
  inertia: {xx: 0.0005, yy: 0.0005, zz: 0.0005}
gravity: [0.0, 0.0, -9.81]
"""

GAUGE_ARM_RUN = """\
name: gauge_run
duration: 1.0
sample_rate: 200.0
substeps: 10
trajectory: {kind: joint_quintic, start: [0.0, 0.6, 0.6], end: [0.3, 0.8, 0.4], move_time: 1.0}
controller: {mode: fixed, mu: 0.5, Kp: [40.0, 40.0, 40.0], Kd: [4.0, 4.0, 4.0]}
sensing: {model: realistic, encoder_counts: 1099511627776, curvature_noise: 0.0}
"""


@lru_cache(maxsize=None)
def gauge_arm():
    return flexarm.derive(flexarm.load_spec_text(GAUGE_ARM, "gauge_arm.yaml"))


@pytest.fixture(scope="module")
def emitted(tmp_path_factory):
    """The gauge arm's emitted C (model and controllers in one library) and Python controllers."""
    m = gauge_arm()
    made = generate(m, tmp_path_factory.mktemp("spatial_sensing") / "gauge_arm")
    out = made.outdir
    lib = compile_shared(out, ["gauge_arm_model.c", "gauge_arm_control.c"], "gauge_arm_all")
    return m, CModel(lib, made.kernels), import_module(out / "gauge_arm_control.py", "gauge_arm_control")


def c_gauges(c, beam, readings):
    """NAME_gauges_<beam>(readings, tip[5]) of the emitted C."""
    readings = np.ascontiguousarray(readings, dtype=float)
    tip = np.zeros(5)
    getattr(c.lib, f"gauge_arm_gauges_{beam}")(c._ptr(readings), c._ptr(tip))
    return tip


def exact_tips(m, q):
    """(v_L, v'_L, w_L, w'_L, phi_L) per beam of q, zeros for a family a beam lacks."""
    out = []
    for beam in m.spec.beams:
        bi = m.integrals[beam.name]
        qb = q[list(m.beam_coords[beam.name])]
        qy, qz, qt = qb[:bi.ny], qb[bi.ny:bi.ny + bi.nz], qb[bi.ny + bi.nz:]
        out += [bi.psi_y_tip @ qy, bi.slope_y_tip @ qy,
                bi.psi_z_tip @ qz if bi.nz else 0.0, bi.slope_z_tip @ qz if bi.nz else 0.0,
                bi.chi_tip @ qt if bi.nt else 0.0]
    return np.array(out, dtype=float)


def tips_kernel(m):
    sx = m.sx
    return ca.Function("tips", [sx.theta, sx.tips], [sx.rho_from_tips])


# -- the fits -----------------------------------------------------------------------------------


def test_the_gauge_layout_follows_the_families_of_each_beam():
    gauges = {g.name: g for g in gauge_arm().arm_data.gauges}
    assert gauges["upper"].families == ("y", "t") and gauges["upper"].readings == 6
    assert gauges["fore"].families == ("y", "z") and gauges["fore"].readings == 6
    assert np.array(gauges["upper"].curvature_from_modes).shape == (6, 4)
    for g in model_of("spatial_3dof").arm_data.gauges:
        assert g.families == ("y", "z", "t") and g.readings == 9
        assert np.allclose(g.positions, gauge_positions(g.length))


@pytest.mark.parametrize("backend", ["c", "python"])
def test_the_fits_reconstruct_a_cubic_deflection_and_a_quadratic_twist_exactly(emitted, backend):
    """Bending c2 x^2 + c3 x^3 in each plane and twist b1 x + b2 x^2 from their readings
    (v'' = 2 c2 + 6 c3 x, phi' = b1 + 2 b2 x at the stations); a family the beam lacks is zero."""
    m, c, py = emitted
    c2, c3, d2, d3, b1, b2 = 0.013, -0.021, -0.008, 0.017, 0.011, -0.019
    for beam in m.spec.beams:
        L, x = beam.length, gauge_positions(beam.length)
        g = next(g for g in m.arm_data.gauges if g.name == beam.name)
        family = {"y": 2 * c2 + 6 * c3 * x, "z": 2 * d2 + 6 * d3 * x, "t": b1 + 2 * b2 * x}
        readings = np.concatenate([family[f] for f in g.families])
        expected = np.array([c2 * L**2 + c3 * L**3, 2 * c2 * L + 3 * c3 * L**2,
                             d2 * L**2 + d3 * L**3, 2 * d2 * L + 3 * d3 * L**2,
                             b1 * L + b2 * L**2])
        expected[[i for f, rows in (("y", [0, 1]), ("z", [2, 3]), ("t", [4])) if f not in g.families
                  for i in rows]] = 0.0
        got = (c_gauges(c, beam.name, readings) if backend == "c"
               else getattr(py, f"gauges_{beam.name}")(readings))
        assert relative_error(got, expected) < EXACT, beam.name
        assert relative_error(g.tips_from_readings() @ readings, expected) < EXACT


def test_gauges_of_modes_inside_the_fitted_families_give_the_exact_tips(emitted):
    """Readings psi''(x_i) q (chi'(x_i) q for the twist) of polynomial modes, through the emitted
    C fits, are the tip values of q; the modes from the readings are q itself."""
    m, c, py = emitted
    for q, _ in random_states(m, 10, seed=61):
        want = exact_tips(m, q)
        for b, g in enumerate(m.arm_data.gauges):
            readings = np.array(g.curvature_from_modes) @ q[list(g.coords)]
            got_c = c_gauges(c, g.name, readings)
            got_py = getattr(py, f"gauges_{g.name}")(readings)
            assert relative_error(got_c, want[5 * b:5 * b + 5]) < EXACT
            assert relative_error(got_py, got_c) < EXACT
            assert relative_error(np.array(g.modes_from_curvature) @ readings, q[list(g.coords)]) < EXACT


# -- the tip transform from the beam tips -------------------------------------------------------


def _without_foreshortening(name):
    text = (ROOT / "robot_specs" / f"{name}.yaml").read_text()
    assert "foreshortening: true" in text
    return flexarm.derive(flexarm.load_spec_text(text.replace("foreshortening: true",
                                                              "foreshortening: false"), f"{name}.yaml"))


def test_tip_transform_from_beam_tips_is_the_tip_transform_without_foreshortening():
    m = _without_foreshortening("spatial_3dof")
    f, T = tips_kernel(m), m.sx.functions["tip_transform"]
    for q, _ in random_states(m, 20, seed=62):
        assert relative_error(f(q[:m.nj], exact_tips(m, q)).full(), T(q).full()) < EXACT


def test_the_emitted_tip_kernel_is_exact_for_a_cubic_foreshortened_beam(emitted):
    """fore foreshortens; its polynomial modes are a cubic, whose foreshortening the kernel
    computes from the tips alone: the emitted kernel equals tip_transform(q) with it on."""
    m, c, _ = emitted
    assert m.integrals["fore"].foreshortening
    T = m.sx.functions["tip_transform"]
    for q, _ in random_states(m, 20, seed=63):
        got = c("tip_transform_from_beam_tips", q[:m.nj], exact_tips(m, q))
        assert relative_error(got, T(q).full()) < EXACT


def test_the_cubic_foreshortening_is_close_for_the_first_modes():
    """spatial_3dof's clamped_mass modes are not cubics: the kernel's foreshortening from the tips
    is an estimate, within 1% of what foreshortening moves the tip where each family deflects in
    its first mode, as a loaded arm mostly does (modes of higher order, whose slopes no cubic
    through the tip follows, are worse: ~2% typical, up to 20%, with random ones)."""
    m, off = model_of("spatial_3dof"), _without_foreshortening("spatial_3dof")
    f, T, T_off = tips_kernel(m), m.sx.functions["tip_transform"], off.sx.functions["tip_transform"]
    first = np.array([i < m.nj or name.endswith("1") for i, name in enumerate(m.coordinate_names)])
    for q, _ in random_states(m, 20, seed=64):
        q = np.where(first, q, 0.0)
        p, p_off = T(q).full()[:3, 3], T_off(q).full()[:3, 3]
        got = f(q[:m.nj], exact_tips(m, q)).full()[:3, 3]
        assert np.linalg.norm(got - p) < 0.01 * np.linalg.norm(p - p_off)


def test_the_gauge_jacobian_is_the_elastic_jacobian_for_modes_the_gauges_see_exactly():
    """tune's d rho_m / d q_e of the realistic tip, six twist rows on a spatial arm: J_e at
    (theta, 0) where every mode lies in the fitted families."""
    m = gauge_arm()
    J = m.sx.functions["jacobians"]
    for theta in ([0.0, 0.6, 0.6], [0.4, -0.3, 1.1]):
        Je = J(np.concatenate([theta, np.zeros(m.ne)]))[1].full()
        assert relative_error(gauge_jacobian(m, np.array(theta)), Je) < EXACT


# -- the realistic closed loop ------------------------------------------------------------------


def _realistic(counts, noise):
    text = SPATIAL_FIXED.read_text().replace(
        "sensing: {model: ideal}", f"sensing: {{model: realistic, encoder_counts: {counts}, "
                                   f"curvature_noise: {noise}, seed: 3}}")
    return load_scenario_text(text, "spatial_realistic.yaml")


@lru_cache(maxsize=None)
def run(sensing, backend="c", duration=None):
    scenario = load_scenario(SPATIAL_FIXED) if sensing is None else _realistic(*sensing)
    return simulate(model_of("spatial_3dof"), scenario, backend, duration=duration)


def test_c_and_python_agree_along_a_realistic_spatial_run():
    """Encoders of 2^40 counts (quantisation never flips between the backends), gauge noise, the
    fits, the tip kernel and the filtered differencing of the pose: the same operations."""
    c, py = run((2**40, 0.0005), "c", 1.5), run((2**40, 0.0005), "python", 1.5)
    assert c.status == 0 and py.status == 0 and len(c.t) == len(py.t) == 300
    for key in ("tau", "x", "rho", "rho_measured"):
        assert relative_error(c[key], py[key]) < BACKENDS_AGREE, key


def test_the_realistic_run_tracks_within_a_few_millimetres_of_the_ideal_one():
    """The rig's sensing (65536-count encoders, gauge noise, the fits, 3 Hz rate filters) on the
    scenario's 6 s: the run completes, the measured tip stays within a few millimetres of the true
    one and the tracking error within 4 mm of the ideal run's."""
    ideal, real = run(None), run((65536, 0.0005))
    assert ideal.status == 0 and real.status == 0 and len(real.t) == len(ideal.t) == 1200
    m = metrics(real)
    assert m["completed"]
    gap = np.abs(real["rho_measured"] - real["rho"])[:, :3].max()
    assert 1e-5 < gap < 2e-3
    worst = lambda r: np.abs(r["rho"] - r["rho_d"])[:, :3].max()   # noqa: E731
    assert worst(real) < worst(ideal) + 4e-3


def test_the_measured_twist_is_the_true_one_through_the_rate_filter(monkeypatch):
    """The position's filtered differences and the filtered log(R_k R_{k-1}^T) / dt are the true
    twist (v; omega) through the same filter, half a sample back (a backward difference's
    instant), to the gauges' accuracy."""
    seen = []
    step = library.Controller.control_step

    def recording(self, p, s, t, m, d):
        seen.append(np.array(m.rhodot, dtype=float))
        return step(self, p, s, t, m, d)

    monkeypatch.setattr(library.Controller, "control_step", recording)
    r = simulate(model_of("spatial_3dof"), _realistic(2**40, 0.0), "python", duration=1.0)
    assert r.status == 0
    sensing = _realistic(2**40, 0.0).sensing
    f = _RateFilter(sensing.rate_cutoff_hz, 200.0)
    channels = [f.channel() for _ in range(6)]
    filtered = np.array([[f.filter(channels[i], v[i]) for i in range(6)] for v in r["rhodot"]])
    half_back = (filtered[1:] + filtered[:-1]) / 2
    measured = np.array(seen)[1:]
    assert relative_error(measured[:, :3], half_back[:, :3]) < 1e-3
    assert relative_error(measured[:, 3:], half_back[:, 3:]) < 1e-3


@pytest.mark.parametrize("backend", ["c", "python"])
def test_what_the_gauges_see_exactly_is_measured_exactly_in_closed_loop(backend):
    """On the gauge arm every deflection lies in the fitted families, so the realistic tip (its
    transform from the encoders and the beam tips) is the plant's to rounding at every sample."""
    r = simulate(gauge_arm(), load_scenario_text(GAUGE_ARM_RUN, "gauge_run.yaml"), backend)
    assert r.status == 0 and len(r.t) == 200
    assert np.abs(r["x"][:, 3:r["x"].shape[1] // 2]).max() > 1e-4     # the beams do deflect
    assert np.abs(r["rho_measured"] - r["rho"]).max() < 1e-9
