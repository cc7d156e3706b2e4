"""flexarm against an independent flexible multibody model: the same arms built with Exudyn
(tests/exudyn_arm.py) from the spec alone, ANCF cable elements clamped to rigid bodies for planar
arms and geometrically exact 3-D beams for spatial ones. The helper is first checked against
closed-form beam frequencies; then flexarm's natural frequencies (joints locked and free) and an
open-loop transient are compared with it. Exudyn is a test dependency: without it these tests
fail, they do not skip."""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
import pytest
from scipy.optimize import brentq

import flexarm
from flexarm.model.analysis import arm_frequencies
from flexarm.spec import load_spec_text

import exudyn_arm as ea
from helpers import ROOT, model_of
from test_random_arms import random_spec

LAMBDA = (1.87510407, 4.69409113, 7.85475744)     # 1 + cos(l) cosh(l) = 0
BUNDLED_POSES = [(0.0, 0.0, 0.0), (math.pi / 8, 7 * math.pi / 16, math.pi / 3)]
CONVERGED = ("clamped_mass", 8)                     # flexarm's converged planar basis
BELOW_HZ = 100.0


def test_exudyn_is_installed():
    """The reference needs Exudyn (a test dependency): its absence is a failure, not a skip."""
    import exudyn
    version = tuple(int(x) for x in exudyn.__version__.split(".")[:3])
    assert version >= (1, 12, 258), f"exudyn {exudyn.__version__}: the helper needs 1.12.258 or later"


@lru_cache(maxsize=None)
def _converged(name):
    """The bundled spec `name` with every beam on the converged clamped_mass basis, derived."""
    spec = flexarm.load_spec(ROOT / "robot_specs" / f"{name}.yaml")
    return flexarm.derive(ea.with_basis(spec, *CONVERGED))


def _relative(a, b):
    return np.abs(np.asarray(a, float) / np.asarray(b, float) - 1.0)


def _below(freqs, exudyn, limit=BELOW_HZ):
    """flexarm's frequencies below `limit` Hz and Exudyn's paired with them in ascending order."""
    freqs = np.asarray(freqs, float)
    keep = freqs[freqs < limit]
    assert exudyn.size >= keep.size
    return keep, exudyn[:keep.size]


# ---- a. the helper's own analytic checks --------------------------------------------------

CANTILEVER = """\
name: cantilever
chain:
  - joint: {name: j1, rotor_inertia: 0.1}
  - body: {name: base, length: 0.1, mass: 1.0, first_moment: 0.05, inertia: 0.01}
  - body:
      name: beam
      length: 0.5
      mass: 0.2
      flexible: {EI: 40.0, modes: 2}
"""


def test_cantilever_matches_the_clamped_free_beam():
    """Expected: the clamped-free Euler-Bernoulli beam's omega_k = lambda_k^2 sqrt(EI / (rhoA
    L^4)), lambda_k the first three roots of 1 + cos cosh = 0 (textbook values), here for the
    beam of CANTILEVER clamped to its base body with the joint locked."""
    spec = load_spec_text(CANTILEVER, "cantilever.yaml")
    L, m, EI = 0.5, 0.2, 40.0
    exact = np.array(LAMBDA) ** 2 * math.sqrt(EI / (m / L * L**4)) / (2 * math.pi)
    got = ea.frequencies(spec, [0.3], "locked")[:3]
    assert np.all(_relative(got, exact) < 1e-3), (got, exact)


def _tip_loaded_roots(mu, j, count=3):
    """The first roots lambda of the clamped beam with a tip mass mu = m_t / (rhoA L) and a tip
    inertia j = J_t / (rhoA L^3) about the tip:
    1 + c ch + mu lam (c sh - s ch) - j lam^3 (s ch + c sh) + mu j lam^4 (1 - c ch) = 0,
    divided by cosh(lam) to keep it of order one, bracketed on a fine grid, refined by brentq."""
    def f(lam):
        c, s = math.cos(lam), math.sin(lam)
        ch, sh = math.cosh(lam), math.sinh(lam)
        value = (1 + c * ch + mu * lam * (c * sh - s * ch) - j * lam**3 * (s * ch + c * sh)
                 + mu * j * lam**4 * (1 - c * ch))
        return value / ch
    grid = np.arange(0.01, 15.0, 0.002)
    values = [f(x) for x in grid]
    roots = []
    for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:]):
        if fa == 0.0 or fa * fb < 0.0:
            roots.append(brentq(f, a, b, xtol=1e-14))
            if len(roots) == count:
                break
    return np.array(roots)


def test_tip_loaded_beam_matches_the_frequency_equation():
    """Expected: the roots of the frequency equation of a clamped beam carrying a rigid tip body
    (tip mass m_t, inertia J_t about the tip; solved here with brentq, independently of flexarm's
    shapes.py), omega_k = lambda_k^2 sqrt(EI / (rhoA L^4)). The payload's first moment is zero so
    that its inertia about its frame origin, the spec's, is the inertia about the tip."""
    m_t, J_t = 1.5, 0.02
    text = CANTILEVER + f"payload: {{mass: {m_t}, first_moment: 0.0, inertia: {J_t}}}\n"
    spec = load_spec_text(text, "tip_loaded.yaml")
    L, m, EI = 0.5, 0.2, 40.0
    rhoA = m / L
    lam = _tip_loaded_roots(m_t / (rhoA * L), J_t / (rhoA * L**3))
    exact = lam**2 * math.sqrt(EI / (rhoA * L**4)) / (2 * math.pi)
    got = ea.frequencies(spec, [-0.7], "locked")[:3]
    assert np.all(_relative(got, exact) < 1e-3), (got, exact)


# ---- b. the bundled arm ---------------------------------------------------------------------

@pytest.mark.parametrize("joints", ["locked", "free"])
@pytest.mark.parametrize("theta", BUNDLED_POSES, ids=["zero", "pose"])
def test_bundled_arm_frequencies(theta, joints):
    """Expected: Exudyn's frequencies of the bundled arm (16 cable elements a beam, converged to
    better than 1e-5 relative on these modes). flexarm's bundled basis puts the first three within
    1 %, and the converged clamped_mass basis (8 modes a link) every frequency below 100 Hz within
    0.5 %."""
    spec = flexarm.load_spec(ROOT / "robot_specs" / "canterbury_arm.yaml")
    exu = ea.frequencies(spec, theta, joints)
    bundled = arm_frequencies(model_of("canterbury_arm"), np.array(theta))[f"joints_{joints}"]
    assert np.all(_relative(bundled[:3], exu[:3]) < 0.01), (bundled[:3], exu[:3])
    converged = arm_frequencies(_converged("canterbury_arm"), np.array(theta))[f"joints_{joints}"]
    conv, ref = _below(converged, exu)
    assert conv.size >= 3
    assert np.all(_relative(conv, ref) < 0.005), (conv, ref)


# ---- c. random planar arms ------------------------------------------------------------------

@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_random_arm_frequencies(seed):
    """Expected: Exudyn's frequencies of test_random_arms.random_spec(seed) (2-5 joints, beams of
    every family, off-axis offsets, first moments across the body) at theta = 0 and at a random
    pose, joints locked and free; flexarm on the converged clamped_mass basis within 0.5 % on
    every frequency below 100 Hz. (Gravity, which some of these arms have, is outside both
    linearisations.)"""
    spec = load_spec_text(random_spec(seed), f"random_{seed}.yaml")
    assert spec.beams
    model = flexarm.derive(ea.with_basis(spec, *CONVERGED))
    rng = np.random.default_rng(seed)
    for theta in (np.zeros(model.nj), rng.uniform(-math.pi, math.pi, model.nj)):
        got = arm_frequencies(model, theta)
        for joints in ("locked", "free"):
            conv, ref = _below(got[f"joints_{joints}"], ea.frequencies(spec, theta, joints))
            assert conv.size >= 1
            assert np.all(_relative(conv, ref) < 0.005), (joints, theta, conv, ref)


# ---- d. the default basis -------------------------------------------------------------------

DEFAULT_BASIS_ARM = """\
name: default_basis
chain:
  - joint: {name: j1}
  - body: {name: hub, length: 0.1, mass: 2.0, first_moment: 0.1, inertia: 0.01}
  - body:
      name: link1
      length: 1.0
      mass: 0.6
      flexible: {EI: 30.0, modes: 2}
  - body: {name: elbow, length: 0.05, mass: 1.0, first_moment: 0.025, inertia: 0.001}
  - joint: {name: j2}
  - body:
      name: link2
      length: 0.8
      mass: 0.4
      flexible: {EI: 20.0, modes: 2}
  - joint: {name: j3}
  - body: {name: wrist, length: 0.05, mass: 0.2, first_moment: 0.005, inertia: 0.0002}
payload: {mass: 6.0, first_moment: 0.3, inertia: 0.05}
"""


def _without_shapes(text):
    return "\n".join(line.replace(", shape: polynomial", "") for line in text.splitlines()) + "\n"


@pytest.mark.parametrize("theta", BUNDLED_POSES)
@pytest.mark.parametrize("joints", ["locked", "free"])
def test_default_basis_frequencies(theta, joints):
    """The bundled arm written without `shape:` gets the default family, clamped_mass, with its
    two modes a link. Expected: Exudyn's first three frequencies of the arm at the pose; flexarm
    with the default basis within 1 %."""
    spec = load_spec_text(_without_shapes((ROOT / "robot_specs" / "canterbury_arm.yaml").read_text()),
                          "no_shapes.yaml")
    assert {b.flexible.shape for b in spec.beams} == {"clamped_mass"}
    got = arm_frequencies(flexarm.derive(spec), np.array(theta))[f"joints_{joints}"][:3]
    exu = ea.frequencies(spec, np.array(theta), joints)[:3]
    assert np.all(_relative(got, exu) < 0.01), (got, exu, _relative(got, exu))


def test_default_basis_where_two_modes_are_not_enough():
    """Two long beams and a 6 kg payload on joints without rotors: with the joints free, the
    default basis's two clamped_mass modes a link put the third frequency 14 % above Exudyn's
    (the free joints let the outboard links turn, so the beams bend unlike the clamped, loaded
    shapes). Expected: the locked frequencies within 1 % of Exudyn's; the basis check (against
    flexarm's own converged basis) says the band is not met, and the fix it proposes holds what
    the check claims for it against Exudyn: every frequency below 100 Hz within the worst error
    the check reports for the fix (to the 0.1 % by which a converged basis and Exudyn may
    differ), and so within the check's 2 %."""
    from flexarm.model import basis_check as bc

    spec = load_spec_text(DEFAULT_BASIS_ARM, "default_basis.yaml")
    assert {b.flexible.shape for b in spec.beams} == {"clamped_mass"}
    theta = np.zeros(3)
    model = flexarm.derive(spec)
    got = arm_frequencies(model, theta)
    locked = ea.frequencies(spec, theta, "locked")
    assert np.all(_relative(got["joints_locked"][:3], locked[:3]) < 0.01)
    free = ea.frequencies(spec, theta, "free")
    assert _relative(got["joints_free"][:3], free[:3]).max() > 0.02   # what the check must catch
    basis = bc.basis_check(model, [("zero pose", list(theta))])
    assert not basis["ok"] and basis["fix"] is not None
    changes = {(c["key"].split(".")[0], "y"): (c["shape"], c["modes"]) for c in basis["fix"]["changes"]}
    fixed = arm_frequencies(flexarm.derive(bc.with_families(spec, changes)), theta)
    claimed = basis["fix"]["worst_relative_error"]
    assert claimed <= bc.TOLERANCE
    for joints, reference in (("locked", locked), ("free", free)):
        mine, exu = _below(fixed[f"joints_{joints}"], reference)
        assert np.all(_relative(mine, exu) <= claimed + 1e-3), (joints, mine, exu, claimed)


# ---- e. a large-motion transient ------------------------------------------------------------

@pytest.fixture(scope="module")
def transient_runs():
    return ea.transient_comparison()


def test_transient_matches_exudyn(transient_runs):
    """The bundled arm with foreshortening on both beams, undamped (the cable's curvature-rate
    damping cannot reproduce flexarm's modal damping), on the converged clamped_mass basis (4
    modes a link), from rest at theta = 0 under the open-loop torques (3, 2, 0.5) sin(pi t / 0.5)
    N m for 0.5 s and none after, 2 s in all. Expected: Exudyn's run of the same spec (16 cable
    elements a beam, generalized-alpha at a 0.5 ms step). flexarm (DOP853, rtol 1e-10) keeps the
    joint angles within 1e-4 rad of Exudyn's over the run and each beam's tip deflection v(L)
    within 2 % of its peak; the test prints the differences it measures (pytest -s shows them,
    bench/exudyn_transient.py plots them)."""
    fa, exu, spec = transient_runs
    assert spec.is_planar and all(b.foreshortening for b in spec.beams)
    assert np.allclose(fa["t"], exu["t"], atol=1e-9)
    assert exu["t"][-1] > ea.TRANSIENT_END - 1e-6
    swing = np.abs(exu["theta"]).max(axis=0)
    assert swing.max() > 0.25           # a large motion, not a small vibration about rest
    _assert_transients_agree(fa, exu, "converged basis")


def test_transient_of_the_bundled_basis_matches_exudyn(transient_runs):
    """The same run in the basis the bundled arm ships (the paper's polynomials, two a link):
    Exudyn's run does not depend on flexarm's basis. Expected: the same bounds, joint angles
    within 1e-4 rad and tip deflections within 2 % of their peak."""
    _, exu, _ = transient_runs
    _assert_transients_agree(ea.flexarm_transient_of(2, "polynomial", exu["t"]), exu, "bundled basis")


def _assert_transients_agree(fa, exu, label):
    """Joint angles within 1e-4 rad of Exudyn's over the run, each beam's tip deflection within
    2 % of its peak; the differences printed (pytest -s shows them)."""
    dtheta = np.abs(fa["theta"] - exu["theta"]).max(axis=0)
    print(f"\ntransient, {label}: largest joint angle differences {dtheta} rad")
    assert np.all(dtheta < 1e-4), f"joint angle differences {dtheta} rad"
    for name in exu["tip"]:
        peak = np.abs(exu["tip"][name]).max()
        dtip = np.abs(fa["tip"][name] - exu["tip"][name]).max()
        print(f"transient, {label}: {name} largest tip difference {dtip:.3g} m, "
              f"{100 * dtip / peak:.3g} % of its peak {peak:.3g} m")
        assert peak > 1e-4
        assert dtip < 0.02 * peak, f"{name}: tip difference {dtip:.3g} m against a peak of {peak:.3g} m"


# ---- f. a spatial arm: bending in both planes and torsion -----------------------------------

SPATIAL_CANTILEVER = """\
name: spatial_cantilever
chain:
  - joint: {name: j1, rotor_inertia: 0.1}
  - body:
      name: base
      length: 0.1
      mass: 1.0
      first_moment: [0.05, 0, 0]
      inertia: {xx: 0.001, yy: 0.01, zz: 0.01}
  - body:
      name: beam
      length: 0.5
      mass: 0.2
      flexible: {EI: 25.0, modes: 2}
      bending_z: {EI: 40.0, modes: 2}
      torsion: {GJ: 15.0, polar_inertia: 0.0002, modes: 2}
"""


def test_spatial_cantilever_matches_bending_and_torsion():
    """Expected: the clamped-free beam's bending frequencies in each plane, lambda_k^2 sqrt(EI /
    (rhoA L^4)) with EI = 25 (along y) and 40 (along z), and the clamped-free shaft's torsion
    frequencies (2k - 1) pi / 2 sqrt(GJ / rhoJ_p) / L (textbook); the five lowest, against the
    helper's 3-D geometrically exact beams (8 and 16 elements, Richardson-extrapolated)."""
    spec = load_spec_text(SPATIAL_CANTILEVER, "spatial_cantilever.yaml")
    assert not spec.is_planar
    L, rhoA = 0.5, 0.2 / 0.5
    lam = np.array(LAMBDA) ** 2
    exact = np.sort(np.concatenate([
        lam * math.sqrt(25.0 / (rhoA * L**4)), lam * math.sqrt(40.0 / (rhoA * L**4)),
        np.array([1, 3, 5]) * math.pi / 2 * math.sqrt(15.0 / 0.0002) / L])) / (2 * math.pi)
    got = ea.spatial_frequencies(spec, [0.4], "locked", elements=8)[:5]
    assert np.all(_relative(got, exact[:5]) < 1e-3), (got, exact[:5])


@pytest.mark.parametrize("joints", ["locked", "free"])
def test_spatial_arm_frequencies(joints):
    """The bundled spatial_3dof arm (joints about z, y, y with rotors, two beams bending along y
    and z and twisting) at a pose off every axis. Expected: the helper's 3-D geometrically exact
    beams (8 and 16 elements a beam, Richardson-extrapolated; gravity is outside both
    linearisations). flexarm's bundled basis puts the first three within 1 %, and a converged
    clamped_mass basis (4 modes a bending family, 2 in torsion) every frequency below 100 Hz
    within 0.5 %."""
    theta = np.array([0.4, -0.6, 1.1])
    spec = flexarm.load_spec(ROOT / "robot_specs" / "spatial_3dof.yaml")
    exu = ea.spatial_frequencies(spec, theta, joints, elements=8)
    bundled = arm_frequencies(model_of("spatial_3dof"), theta)[f"joints_{joints}"]
    assert np.all(_relative(bundled[:3], exu[:3]) < 0.01), (bundled[:3], exu[:3])
    model = flexarm.derive(ea.with_basis(spec, "clamped_mass", 4))
    conv, ref = _below(arm_frequencies(model, theta)[f"joints_{joints}"], exu)
    assert conv.size >= 5
    assert np.all(_relative(conv, ref) < 0.005), (conv, ref)


# ---- g. the convergence table of docs/basis.md ----------------------------------------------

BASIS_DOC = ROOT / "docs" / "basis.md"
START, END = "<!-- convergence-table:start -->", "<!-- convergence-table:end -->"


def _numbers_agree(a: str, b: str) -> bool:
    """Two numbers printed alike that agree to their printed digits (one unit of the last digit of
    slack, for a value on a rounding boundary on another machine); other words exactly."""
    if a == b:
        return True
    try:
        x, y = float(a), float(b)
    except ValueError:
        return False
    decimals = len(a.split(".")[1]) if "." in a else 0
    if decimals != (len(b.split(".")[1]) if "." in b else 0):
        return False
    return abs(x - y) <= 1.01 * 10.0 ** -decimals


def _words(cell):
    return cell.replace("(", " ( ").replace(")", " ) ").split()


def _tables_agree(written: str, computed: str) -> bool:
    rows_w, rows_c = written.strip().splitlines(), computed.strip().splitlines()
    if len(rows_w) != len(rows_c):
        return False
    for rw, rc in zip(rows_w, rows_c):
        cw, cc = rw.split("|"), rc.split("|")
        if len(cw) != len(cc):
            return False
        for a, b in zip(cw, cc):
            wa, wb = _words(a), _words(b)
            if len(wa) != len(wb) or not all(_numbers_agree(x, y) for x, y in zip(wa, wb)):
                return False
    return True


def test_convergence_table_in_docs(request):
    """Expected: the table between the convergence-table markers of docs/basis.md is the one
    exudyn_arm.convergence_table() computes (the bundled arm at theta = 0: the first three
    frequencies, joints locked and free, from Exudyn and from flexarm for each family and number
    of modes a link with its error relative to Exudyn's), to its printed digits.
    `pytest --update-generated` rewrites it instead."""
    table = ea.convergence_table()
    text = BASIS_DOC.read_text()
    assert text.count(START) == 1 and text.count(END) == 1, "docs/basis.md: the table's markers"
    head, rest = text.split(START)
    written, tail = rest.split(END)
    if request.config.getoption("--update-generated"):
        BASIS_DOC.write_text(f"{head}{START}\n{table}{END}{tail}")
        return
    assert _tables_agree(written, table), (
        "docs/basis.md's convergence table is out of date (pytest --update-generated rewrites "
        f"it); computed:\n{table}")
