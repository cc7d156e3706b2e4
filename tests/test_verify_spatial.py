"""`flexarm verify` on a spatial arm (spatial_3dof: 3 joints, 3 task rows (x, y, z), so J_theta is
square). Each check on the emitted C, with its expected value from outside the emitted code:

* energy balance: power in tau^T thetadot - qd^T D qd equals dE/dt of the independent spatial
  reference's E = T + 1/2 q^T K q + V_g (gravity's potential included), pointwise and integrated;
* Theorem 1's storage identity dS_mu/dt = rhodot_mu^T tauhat - (1 - mu) q_ed^T D q_ed (eq. 18) on
  the emitted payload-dominated kernels: exactly 0 by the paper's algebra, so the residual is
  differencing or integration error;
* the passivity deficit of tauhat -> rhodot_mu at mu < 1 shrinks as the payload grows;
* the CLI exits 0 with its report.
The pose is the default motion's start, (-pi/8, -pi/4, pi/2): the tip 0.73 m from the base's
axis. Near that axis (e.g. (0, pi/4, pi/2), 0.05 m) j1 barely moves the tip, its rotor inertia
outweighs the payload and the deficit does not shrink: the payload does not dominate there."""
from __future__ import annotations

import contextlib
import io
import json
from functools import lru_cache

import casadi as ca
import numpy as np
import pytest

from helpers import ROOT
import flexarm
from flexarm.cli import main
from flexarm.cli.verify import format_verify
from flexarm.spec.variants import plant_variant
from flexarm.verify import checks
from flexarm.verify.reference_spatial import SpatialReferenceModel

SPEC = str(ROOT / "robot_specs" / "spatial_3dof.yaml")
POSE = "-pi/8,-pi/4,pi/2"
THETA = np.array([-np.pi / 8, -np.pi / 4, np.pi / 2])


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    model = flexarm.derive(flexarm.load_spec(SPEC))
    return checks.build(model, tmp_path_factory.mktemp("verify_spatial"))


@lru_cache(maxsize=None)
def report():
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["verify", SPEC, f"--pose={POSE}", "--json"])
    return code, json.loads(out.getvalue())


def _regular_states(model, count, seed):
    """Random (theta, q_e, thetadot, q_edot) away from singular poses (tauhat = J^-T tau)."""
    rng, num = np.random.default_rng(seed), model.numeric()
    rows = list(model.task.rows)
    while count:
        theta = rng.uniform(-np.pi, np.pi, model.nj)
        J = num.jacobians(np.concatenate([theta, np.zeros(model.ne)]))[0][rows]
        if np.linalg.cond(J) < 50:
            count -= 1
            yield np.concatenate([theta, 0.005 * rng.standard_normal(model.ne),
                                  rng.standard_normal(model.n)]), rng.standard_normal(model.nj)


def test_power_in_equals_the_rate_of_the_reference_energy(built):
    """dE/dt = qd^T (M qdd + h + K q + g) for the reference's E (d/dt T = qd^T (M qdd + h) exactly,
    g = grad V_g), qdd from the emitted C's forward dynamics: equal to tau^T thetadot - qd^T D qd
    to rounding."""
    m, c = built.model, built.c
    ref = SpatialReferenceModel(m.spec)
    K, D = ref.stiffness(), ref.damping()
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = np.concatenate([rng.uniform(-np.pi, np.pi, m.nj), 0.01 * rng.standard_normal(m.ne)])
        qd, tau = rng.standard_normal(m.n), rng.standard_normal(m.nj)
        status, qdd = c.forward_dynamics(q, qd, tau)
        assert status == 0
        terms = [qd @ ref.mass_matrix(q) @ qdd, qd @ ref.bias(q, qd), qd @ K @ q, qd @ ref.gravity(q)]
        power = tau @ qd[:m.nj] - qd @ D @ qd
        scale = max(np.abs(terms).max(), abs(power))
        assert abs(sum(terms) - power) < 1e-10 * scale


def test_energy_balance_along_runs_includes_gravity(built):
    """The check of `flexarm verify`: integral of tau^T thetadot = change of T + V + dissipated
    energy along random input runs (DOP853, rtol = atol = 1e-11); this arm lifts its payload
    against gravity, so V_g must be in V (leaving it out gives a residual of 0.77)."""
    ref = SpatialReferenceModel(built.model.spec)
    assert built.model.spec.has_gravity
    e = checks.energy_balance(built, ref)
    assert e["passed"] and e["worst_relative_error"] < 1e-9


def test_payload_dominated_kernels_are_the_papers_model(built):
    """The emitted kernels against the emitted plant's own M, h, J, K and D (eqs. 6, 8, 9 at
    q_e = 0 evaluated here by hand), and against the model's CasADi expressions."""
    m, c = built.model, built.c
    nj, ne, n = m.nj, m.ne, m.n
    rows = list(m.task.rows)
    pd = m.payload_dominated
    expr = ca.Function("pd", [pd.x, pd.tau, pd.mu], [pd.xdot, pd.terms])
    K, D = c("stiffness")[nj:, nj:], c("damping")[nj:, nj:]
    for x, tau in _regular_states(m, 5, seed=4):
        xdot = c("payload_dominated_dynamics", x, tau)
        terms = c("payload_dominated_storage", x, tau, [0.3])
        want_xdot, want_terms = (np.array(v).ravel() for v in expr(x, tau, 0.3))
        # another graph of the same solves: rounding times cond(Mhat) ~ 1e4
        assert np.linalg.norm(xdot - want_xdot) < 1e-10 * np.linalg.norm(want_xdot)
        assert np.linalg.norm(terms - want_terms) < 1e-10 * np.linalg.norm(want_terms)
        theta, qe, thd, qed = x[:nj], x[nj:n], x[n:n + nj], x[n + nj:]
        straight = np.concatenate([theta, np.zeros(ne)])
        M = c("mass_matrix", straight)
        Jt, Je = (J[rows] for J in c("jacobians", straight))
        # eq. 6: the rigid arm at q_e = 0
        thdd = np.linalg.solve(M[:nj, :nj], tau - c("bias", straight, np.concatenate([thd, np.zeros(ne)]))[:nj])
        assert np.linalg.norm(xdot[n:n + nj] - thdd) < 1e-10 * np.linalg.norm(thdd)
        # eq. 8 with thetadot = 0 (C_e = 1/2 dMhat/dt vanishes)
        x0 = np.concatenate([theta, qe, np.zeros(nj), qed])
        Mhat = M[nj:, nj:] - M[:nj, nj:].T @ np.linalg.solve(M[:nj, :nj], M[:nj, nj:])
        tauhat = np.linalg.solve(Jt.T, tau)
        qedd = np.linalg.solve(Mhat, -Je.T @ tauhat - D @ qed - K @ qe)
        got = c("payload_dominated_dynamics", x0, tau)[n + nj:]
        assert np.linalg.norm(got - qedd) < 1e-9 * np.linalg.norm(qedd)


@pytest.mark.parametrize("mu", [0.0, 0.5, 0.92, 1.2])
def test_storage_rate_equals_supply_minus_dissipation_at_random_states(built, mu):
    """dS_mu/dt along the emitted xdot, by a five-point central difference of the emitted storage
    against the emitted supply - dissipation; eq. 18 makes them equal. The step: |xdot| reaches
    ~5e4 (elastic accelerations), so h = 1e-5 s keeps the stencil's h^4 error and its rounding
    eps S / h both near 1e-11 (measured worst 9e-11; 1e-3 s gives 1e-6)."""
    c, h = built.c, 1e-5
    for x, tau in _regular_states(built.model, 8, seed=5):
        xdot = c("payload_dominated_dynamics", x, tau)
        S = [c("payload_dominated_storage", x + k * h * xdot, tau, [mu])[0] for k in (-2, -1, 1, 2)]
        rate = (S[0] - 8 * S[1] + 8 * S[2] - S[3]) / (12 * h)
        _, supply, dissipation = c("payload_dominated_storage", x, tau, [mu])
        scale = max(abs(rate), abs(supply), abs(dissipation), 1.0)
        assert abs(rate - (supply - dissipation)) < 1e-9 * scale


def test_storage_identity_along_runs(built):
    """The check of `flexarm verify`: S_mu(T) - S_mu(0) = integrated supply - dissipation along
    random input runs of the emitted model (DOP853, rtol = atol = 1e-11) for each mu, from the
    pose as `flexarm verify` runs it."""
    s = checks.storage_identity(built, theta=THETA)
    assert s["available"] and s["passed"] and s["worst_relative_error"] < 1e-9
    assert s["durations"] == [1.0] * len(s["mu"])      # no run neared a singular pose
    assert s["gravity"]           # the arm has gravity, which the paper's model leaves out


def test_passivity_deficit_shrinks_as_the_payload_grows():
    """At mu < 1 the arm of 10 times the payload is closer to passive (payload dominance,
    section 3); mu = 0 (collocated) is passive at both."""
    spec = flexarm.load_spec(SPEC)
    deficit = {scale: [checks.passivity_deficit_at(flexarm.derive(plant_variant(spec, scale, name=spec.name)),
                                                   THETA, mu) for mu in (0.0, 0.5, 0.92)]
               for scale in (1.0, 10.0)}
    assert deficit[1.0][0] == deficit[10.0][0] == 0.0
    for j in (1, 2):
        assert deficit[1.0][j] < 0 and abs(deficit[10.0][j]) < abs(deficit[1.0][j]) / 5


def test_cli_verifies_the_spatial_arm():
    code, r = report()
    assert code == 0 and r["passed"]
    assert r["codegen"]["worst"]["c_vs_python"] < 1e-12 and r["codegen"]["worst"]["c_vs_reference"] < 1e-10
    assert r["mass_matrix"]["passed"] and r["energy_balance"]["worst_relative_error"] < 1e-8
    assert r["storage_identity"]["available"] and r["storage_identity"]["worst_relative_error"] < 1e-8
    d = np.array(r["passivity_deficit"]["deficit"])
    assert np.all(d[:, 0] == 0.0) and abs(d[2, 1]) < abs(d[1, 1]) < abs(d[0, 1])
    assert r["controller"]["available"] and r["controller"]["passed"]
    assert r["mode_convergence"]["available"]
    text = format_verify(r)
    assert "Theorem 1 storage identity" in text and "gravity left out" in text
    assert text.rstrip().endswith("verified")


SPATIAL_4 = open(SPEC).read().replace("payload:\n", "  - joint: {name: j4, axis: [1, 0, 0], rotor_inertia: 0.01}\n"
                                      "payload:\n", 1)


def test_a_non_square_spatial_task_is_refused_in_words(tmp_path, capsys):
    path = tmp_path / "spatial_4dof.yaml"
    path.write_text(SPATIAL_4.replace("name: spatial_3dof", "name: spatial_4dof"))
    assert main(["verify", str(path), "--pose=0,-pi/4,pi/2,0"]) == 1
    err = capsys.readouterr().err
    assert "square task Jacobian" in err and "4 joints but 3 task rows" in err and "Traceback" not in err


def test_a_singular_spatial_pose_is_refused(capsys):
    assert main(["verify", SPEC, "--pose", "0.2,0.3,0"]) == 1     # the elbow straight
    err = capsys.readouterr().err
    assert "kinematically singular" in err and "Traceback" not in err
