"""The spatial reference (flexarm.verify.reference_spatial) checked against things it did not write:
(1) the planar reference (flexarm.verify.reference) on every bundled planar spec; (2) Pinocchio on
random rigid spatial chains (axes off z, rotated offsets, full inertia tensors, gravity), and on
random chains with beams held straight (q_e = 0, qd_e = 0: each beam a rigid rod); (3) the
analytic frequencies of a clamped beam bending in two planes and twisting (clamped-free shapes, and
clamped-mass shapes with a tip payload); plus a few self-consistency checks (the Jacobian against
finite differences of the pose, the power identity qd^T h = 1/2 qd^T Mdot qd, the shape
normalisations)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from scipy.linalg import eigh, logm
from scipy.optimize import brentq

from flexarm.spec import load_spec, load_spec_text
from flexarm.verify.reference import ReferenceModel
from flexarm.spec.types import Joint
from flexarm.verify.reference_spatial import (BendingShapes, SpatialReferenceModel,
                                              TorsionShapes, tip_load)
from spatial_chains import random_chain

SPEC_DIR = Path(__file__).resolve().parents[1] / "robot_specs"
PLANAR = ["canterbury_arm", "two_link_flexible", "five_joint_arm", "planar_2r", "pendulum",
          "clamped_beam"]


def rel(a, b, scale=None):
    a, b = np.asarray(a, float), np.asarray(b, float)
    s = np.linalg.norm(b) if scale is None else scale
    return np.linalg.norm(a - b) / (s if s > 0 else 1.0)


def states(nj, ne, count, seed, elastic=0.02):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = np.concatenate([rng.uniform(-np.pi, np.pi, nj), elastic * rng.standard_normal(ne)])
        yield q, rng.standard_normal(nj + ne)


# ----------------------------------------------------------------------------- (1) planar
@pytest.mark.parametrize("name", PLANAR)
def test_planar_specs_match_planar_reference(name):
    spec = load_spec(SPEC_DIR / f"{name}.yaml")
    assert spec.is_planar
    ref, sp = ReferenceModel(spec), SpatialReferenceModel(spec)
    assert (sp.n, sp.nj, sp.ne) == (ref.n, ref.nj, ref.ne)
    assert rel(sp.stiffness(), ref.K) < 1e-10
    assert rel(sp.damping(), ref.D) < 1e-10
    for q, qd in states(sp.nj, sp.ne, 8, seed=1):
        ev = ref.evaluate(q, qd)
        assert rel(sp.mass_matrix(q), ev["M"]) < 1e-10
        # h = C qd cancels far below its terms: measured against them (the planar reference's
        # own h_scale = ||C|| ||qd|| + ||M|| ||qd||^2)
        assert rel(sp.bias(q, qd), ev["h"], ev["h_scale"]) < 1e-10
        assert rel(sp.gravity(q), ev["g"]) < 1e-10
        Jt, Je = sp.jacobians(q)
        assert rel(Jt[[0, 1, 5]], ev["J_theta"]) < 1e-10
        assert rel(Je[[0, 1, 5]], ev["J_e"]) < 1e-10
        # the motion stays in the plane: no z velocity, no angular velocity about x or y
        assert np.abs(np.hstack([Jt, Je])[[2, 3, 4]]).max() < 1e-12
        pose = sp.tip_transform(q)
        assert rel(pose[:2, 3], ev["rho"][:2]) < 1e-10
        phi = ev["rho"][2]
        assert rel(pose[:3, :3], [[np.cos(phi), -np.sin(phi), 0], [np.sin(phi), np.cos(phi), 0],
                                  [0, 0, 1]]) < 1e-10


@pytest.mark.parametrize("name", ["two_link_flexible", "five_joint_arm"])
def test_planar_arm_in_a_rotated_base_matches_planar_reference(name):
    """The planar spec behind a fixed, massless base body with an offset and a general rotation
    R_b (a spatial chain: its joints no longer turn about the base's z) is the planar arm seen
    from another frame: M, h, K, D equal the planar reference's, g too with gravity R_b (gx, gy, 0),
    and the twist rows are R_b (vx, vy, 0) and R_b (0, 0, phidot)."""
    doc = yaml.safe_load((SPEC_DIR / f"{name}.yaml").read_text())
    doc.pop("gravity", None)
    rot = [0.7, -0.4, 1.9]
    R_b = pin.rpy.rpyToMatrix(*rot)
    g2 = [1.3, -9.81]
    planar = load_spec_text(yaml.safe_dump(dict(doc, gravity=g2)))
    # a spatial chain must write tensors: I_o = e 1 + m (|c|^2 1 - c c^T) with e the planar
    # body's I_zz about its centre of mass (isotropic there, so physical), whose zz is I_zz
    for entry in doc["chain"] + [doc["payload"]]:
        body = entry.get("body", entry)
        if isinstance(body.get("inertia"), (int, float)):
            m = body.get("mass", 0.0)
            fm = body.get("first_moment", 0.0)
            c = np.array([fm, body.pop("first_moment_y", 0.0), 0.0]) / m if m else np.zeros(3)
            body["first_moment"] = [float(v) for v in m * c]
            e = body["inertia"] - m * (c @ c)
            I = e * np.eye(3) + m * (c @ c * np.eye(3) - np.outer(c, c))
            body["inertia"] = {k: float(I[i, j]) for k, (i, j) in
                               dict(xx=(0, 0), yy=(1, 1), zz=(2, 2), xy=(0, 1), xz=(0, 2),
                                    yz=(1, 2)).items()}
    doc["chain"].insert(0, {"body": {"name": "base0", "length": 0.0, "mass": 0.0,
                                     "offset": [0.1, -0.2, 0.3], "rotation": rot}})
    doc["gravity"] = [float(v) for v in R_b @ np.array([g2[0], g2[1], 0.0])]
    rotated = load_spec_text(yaml.safe_dump(doc))
    assert planar.is_planar and not rotated.is_planar
    ref, sp = ReferenceModel(planar), SpatialReferenceModel(rotated)
    assert rel(sp.stiffness(), ref.K) < 1e-10 and rel(sp.damping(), ref.D) < 1e-10
    for q, qd in states(sp.nj, sp.ne, 3, seed=2):
        ev = ref.evaluate(q, qd)
        assert rel(sp.mass_matrix(q), ev["M"]) < 1e-10
        assert rel(sp.bias(q, qd), ev["h"], ev["h_scale"]) < 1e-10
        assert rel(sp.gravity(q), ev["g"]) < 1e-10
        J = np.hstack(sp.jacobians(q))
        Jp = np.hstack([ev["J_theta"], ev["J_e"]])
        zero = np.zeros(Jp.shape[1])
        assert rel(J[:3], R_b @ np.vstack([Jp[0], Jp[1], zero])) < 1e-10
        assert rel(J[3:], R_b @ np.vstack([zero, zero, Jp[2]])) < 1e-10


# ----------------------------------------------------------------------------- (2) Pinocchio
def _compare_with_pinocchio(seed, flexible):
    text, model, frame = random_chain(seed, flexible)
    spec = load_spec_text(text)
    assert not spec.is_planar
    ref = SpatialReferenceModel(spec)
    nj, ne = ref.nj, ref.ne
    assert nj == model.nv
    data = model.createData()
    rng = np.random.default_rng(100 + seed)
    tol = 1e-12
    for _ in range(4):
        theta, thetad = rng.uniform(-np.pi, np.pi, nj), rng.standard_normal(nj)
        q = np.concatenate([theta, np.zeros(ne)])        # beams straight and at rest
        qd = np.concatenate([thetad, np.zeros(ne)])
        M_pin = pin.crba(model, data, theta)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T     # crba fills the upper triangle
        g_pin = pin.computeGeneralizedGravity(model, data, theta).copy()
        h_pin = pin.nonLinearEffects(model, data, theta, thetad) - g_pin
        pin.forwardKinematics(model, data, theta)
        pin.updateFramePlacements(model, data)
        pose = data.oMf[frame]
        J_pin = pin.computeFrameJacobian(model, data, theta, frame,
                                         pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        M = ref.mass_matrix(q)
        assert rel(M[:nj, :nj], M_pin) < tol
        assert rel(ref.gravity(q)[:nj], g_pin) < tol
        C_scale = np.linalg.norm(M_pin) * (thetad @ thetad)
        assert rel(ref.bias(q, qd)[:nj], h_pin, C_scale) < tol
        T = ref.tip_transform(q)
        assert rel(T[:3, 3], pose.translation) < tol
        assert rel(T[:3, :3], pose.rotation) < tol
        Jt, Je = ref.jacobians(q)
        assert rel(Jt, J_pin) < tol
        assert Je.shape == (6, ne)


@pytest.mark.parametrize("seed", range(6))
def test_rigid_spatial_chain_matches_pinocchio(seed):
    _compare_with_pinocchio(seed, flexible=False)


@pytest.mark.parametrize("seed", range(4))
def test_straight_beams_match_pinocchio_rods(seed):
    _compare_with_pinocchio(seed, flexible=True)


@pytest.mark.parametrize("seed", range(4))
def test_tip_load_matches_pinocchio_lumping(seed):
    """The clamped_mass tip load (everything after the first joint, straight, joints at 0) equals
    Pinocchio's sum of the bodies' spatial inertias carried into joint 1's frame at q = 0 (rotor
    inertias are Pinocchio's armature, not in its inertias)."""
    text, model, _ = random_chain(seed, flexible=True)
    spec = load_spec_text(text)
    chain = list(spec.chain)
    first = next(i for i, e in enumerate(chain) if isinstance(e, Joint))
    m, I = tip_load(chain[first + 1:], spec.payload)
    data = model.createData()
    pin.forwardKinematics(model, data, np.zeros(model.nq))
    total = pin.Inertia.Zero()
    for j in range(1, model.njoints):
        total += (data.oMi[1].inverse() * data.oMi[j]).act(model.inertias[j])
    assert abs(m - total.mass) < 1e-12 * total.mass
    assert rel(I, total.matrix()[3:, 3:]) < 1e-12   # the angular block: about the origin


# ----------------------------------------------------------------------------- (3) frequencies
CF_ROOTS = [1.87510406871196, 4.69409113297418, 7.85475743823761, 10.9955407348755]


def _beam_spec(shape, payload="{}"):
    return load_spec_text(f"""\
name: beam3d
chain:
  - joint: {{name: j1, axis: [0.3, -0.2, 0.9], rotor_inertia: 1.0}}
  - body:
      name: beam
      length: 0.7
      mass: 0.5
      flexible: {{EI: 30.0, modes: 4, shape: {shape}, damping_ratio: 0.01}}
      bending_z: {{EI: 55.0, modes: 3, shape: {shape}}}
      torsion: {{GJ: 12.0, polar_inertia: 0.0002, modes: 3, shape: {shape}}}
payload: {payload}
""")


def _family_frequencies(ref):
    """The locked-joint frequencies of each family's block (at q = 0 the families decouple)."""
    q = np.zeros(ref.n)
    M, K = ref.mass_matrix(q)[1:, 1:], ref.stiffness()[1:, 1:]
    blocks = [slice(0, 4), slice(4, 7), slice(7, 10)]
    for a in blocks:
        for b in blocks:
            if a != b:
                assert np.abs(M[a, b]).max() < 1e-13 * np.abs(M).max()
                assert np.abs(K[a, b]).max() == 0.0
    return [np.sqrt(eigh(K[s, s], M[s, s], eigvals_only=True)) for s in blocks]


def test_clamped_free_beam_frequencies_are_analytic():
    ref = SpatialReferenceModel(_beam_spec("clamped_free"))
    L, rho_a, rho_j = 0.7, 0.5 / 0.7, 0.0002
    wy, wz, wt = _family_frequencies(ref)
    lam = np.array(CF_ROOTS)
    assert rel(wy, lam[:4] ** 2 * np.sqrt(30.0 / (rho_a * L**4))) < 1e-8
    assert rel(wz, lam[:3] ** 2 * np.sqrt(55.0 / (rho_a * L**4))) < 1e-8
    k = np.arange(1, 4)
    assert rel(wt, (2 * k - 1) * np.pi / (2 * L) * np.sqrt(12.0 / rho_j)) < 1e-8
    # the isolated modes are the exact ones, so D is diagonal in them: D = 2 zeta w M
    D = ref.damping()[1:5, 1:5]
    M = ref.mass_matrix(np.zeros(ref.n))[1:5, 1:5]
    assert rel(D, 2 * 0.01 * np.diag(wy) * M[0, 0]) < 1e-8


def _tip_roots(n, mu, j):
    """Roots of CONVENTIONS 2's tip-loaded equation, written out here (unscaled, small lambda)."""
    def f(lam):
        c, s, ch, sh = np.cos(lam), np.sin(lam), np.cosh(lam), np.sinh(lam)
        return (1 + c * ch + mu * lam * (c * sh - s * ch) - j * lam**3 * (s * ch + c * sh)
                + mu * j * lam**4 * (1 - c * ch))
    grid = np.linspace(1e-3, (n + 1) * np.pi, 20001)
    v = f(grid)
    idx = np.nonzero(np.sign(v[:-1]) != np.sign(v[1:]))[0][:n]
    return np.array([brentq(f, grid[i], grid[i + 1], xtol=1e-14) for i in idx])


def test_clamped_mass_beam_with_tip_payload_frequencies_are_analytic():
    """A payload with no first moment, tensor diag(Jx, Jy, Jz): the clamped-mass shapes are the
    exact modes of the tip-loaded beam, so each family's frequencies are the analytic ones
    (y-bending with the tip's Jz, z-bending with Jy, torsion with Jx)."""
    mt, Jx, Jy, Jz = 0.8, 0.003, 0.004, 0.006
    ref = SpatialReferenceModel(_beam_spec(
        "clamped_mass", f"{{mass: {mt}, inertia: {{xx: {Jx}, yy: {Jy}, zz: {Jz}}}}}"))
    L, m, rho_j = 0.7, 0.5, 0.0002
    rho_a = m / L
    wy, wz, wt = _family_frequencies(ref)
    ly = _tip_roots(4, mt / m, Jz / (m * L * L))
    lz = _tip_roots(3, mt / m, Jy / (m * L * L))
    assert rel(wy, ly**2 * np.sqrt(30.0 / (rho_a * L**4))) < 1e-8
    assert rel(wz, lz**2 * np.sqrt(55.0 / (rho_a * L**4))) < 1e-8
    alpha = rho_j * L / Jx
    lt = np.array([brentq(lambda x: x * np.tan(x) - alpha, (k - 1) * np.pi + 1e-12,
                          (k - 0.5) * np.pi - 1e-12, xtol=1e-15) for k in range(1, 4)])
    assert rel(wt, lt / L * np.sqrt(12.0 / rho_j)) < 1e-8


# ----------------------------------------------------------------------------- self-consistency
def test_shape_normalisation_and_signs():
    L = 0.6
    x = np.linspace(0, L, 20001)
    w = np.full(x.size, x[1] - x[0])
    w[[0, -1]] /= 2                       # trapezoid, independent of the Gauss rules: its
    # error, about h^2 times the curvature of psi^2, is 1e-7 for the eighth mode, hence rtol 1e-6
    for family in ("clamped_free", "clamped_mass"):
        b = BendingShapes(family, L, 8, rho_a=1.0, tip_mass=0.7, tip_inertia=0.01)
        psi, _, d2 = b.values(x)
        assert np.allclose(psi**2 @ w, L, rtol=1e-6)
        assert np.all(d2[:, 0] > 0)
        t = TorsionShapes(family, L, 5, rho_j=1e-3, tip_inertia=2e-4)
        chi, _ = t.values(x)
        assert np.allclose(chi**2 @ w, L, rtol=1e-6)
        assert np.all(np.array([c for _, c in t.terms]) > 0)
    # clamped-free values of CONVENTIONS 2: psi_k(L) = 2 (-1)^(k+1), for high modes too
    b = BendingShapes("clamped_free", L, 20)
    k = np.arange(1, 21)
    assert np.allclose(b.values(L)[0][:, 0], 2 * (-1.0) ** (k + 1), atol=1e-9)


def _spatial_3dof(foreshortening):
    """The bundled arm (its beams foreshorten), or the same arm without foreshortening."""
    text = (SPEC_DIR / "spatial_3dof.yaml").read_text()
    assert "foreshortening: true" in text
    if not foreshortening:
        text = text.replace("foreshortening: true", "foreshortening: false")
    return load_spec_text(text)


@pytest.mark.parametrize("foreshortening", [False, True])
def test_jacobian_and_bias_consistency(foreshortening):
    spec = _spatial_3dof(foreshortening)
    assert any(b.foreshortening for b in spec.beams) == foreshortening
    ref = SpatialReferenceModel(spec)
    for q, qd in states(ref.nj, ref.ne, 3, seed=5, elastic=0.05):
        M = ref.mass_matrix(q)
        assert rel(M, M.T) < 1e-14 and np.linalg.eigvalsh(M).min() > 0
        # the Jacobian against central differences of the pose along qd
        eps = 1e-6
        Tp, Tm = ref.tip_transform(q + eps * qd), ref.tip_transform(q - eps * qd)
        v = (Tp[:3, 3] - Tm[:3, 3]) / (2 * eps)
        W = np.real(logm(Tp[:3, :3] @ Tm[:3, :3].T)) / (2 * eps)
        omega = np.array([W[2, 1], W[0, 2], W[1, 0]])
        Jt, Je = ref.jacobians(q)
        twist = np.hstack([Jt, Je]) @ qd
        assert rel(twist[:3], v) < 1e-7
        assert rel(twist[3:], omega) < 1e-7
        # power identity of a Lagrangian system: qd^T h = 1/2 qd^T Mdot qd
        Mdot = (ref.mass_matrix(q + eps * qd) - ref.mass_matrix(q - eps * qd)) / (2 * eps)
        assert abs(qd @ ref.bias(q, qd) - 0.5 * qd @ Mdot @ qd) < 1e-7 * np.linalg.norm(M) * (qd @ qd)
        # gravity against a difference of the potential
        Vg = lambda z: ref.energies(z, qd)[2]  # noqa: E731
        assert abs(ref.gravity(q) @ qd - (Vg(q + eps * qd) - Vg(q - eps * qd)) / (2 * eps)) \
            < 1e-7 * np.linalg.norm(ref.gravity(q)) * np.linalg.norm(qd)
    K = ref.stiffness()
    assert np.all(K[:ref.nj] == 0) and np.linalg.eigvalsh(K[ref.nj:, ref.nj:]).min() > 0
    D = ref.damping()
    assert np.all(D[:ref.nj] == 0) and rel(D, D.T) < 1e-14
