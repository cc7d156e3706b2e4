"""Structural identities of the equations of motion, on every bundled spec:
Mdot - 2C skew-symmetric (Mdot by differentiation of M, never from C), M symmetric positive
definite, forward then inverse dynamics, and the energy balance along simulations."""
from __future__ import annotations

import casadi as ca
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from helpers import ALL_SPEC_IDS, model_of, random_states, reference_of
from helpers import evaluator
from flexarm.model.analysis import arm_frequencies

# relative to ||Mdot|| + 2 ||C||, the size of what N is made of. The sympy trees are evaluated
# as written (no CSE): thousands of operations with coefficients up to ~1e2 round to ~1e-12.
SKEW_TOLERANCE = 1e-11
IDENTITY_TOLERANCE = 1e-13
# Energy drift allowed along a DOP853 run at rtol = atol = 1e-12: the integrator's own error,
# accumulated over a few thousand steps, stays far below this.
ENERGY_TOLERANCE = 1e-9
# Simulated time: 0.5 s for a planar arm; a spatial arm's stiff beams (the UR5's fastest mode is
# above 3 kHz) make DOP853 take thousands of steps per 0.1 s, so it runs 50 periods of its fastest
# mode (0.016 s for the UR5, 0.16 s for spatial_3dof), every mode exchanging energy many times over
ENERGY_T_END, SPATIAL_PERIODS = 0.5, 50


def _t_end(m):
    if m.planar or m.ne == 0:
        return ENERGY_T_END
    fastest = arm_frequencies(m, np.zeros(m.nj))["joints_free"][-1]
    return min(ENERGY_T_END, SPATIAL_PERIODS / fastest)


def _mdot_sx(model):
    """Mdot = sum_k dM/dq_k qd_k by forward-mode AD of the CasADi M."""
    sx = model.sx
    return ca.Function("Mdot", [sx.q, sx.qd], [ca.jtimes(sx.M, sx.q, sx.qd)])


def _assert_skew(Mdot, C):
    N = Mdot - 2.0 * C
    scale = np.linalg.norm(Mdot) + 2.0 * np.linalg.norm(C)
    assert np.linalg.norm(N + N.T) <= SKEW_TOLERANCE * max(scale, 1e-300)
    assert np.linalg.norm(N) > 0.0 or scale == 0.0   # the check is not vacuous


@pytest.mark.parametrize("name", ALL_SPEC_IDS)
def test_mdot_minus_2c_is_skew_numeric(name):
    m = model_of(name)
    num, mdot = m.numeric(), _mdot_sx(m)
    for q, qd in random_states(m, 50, seed=11):
        Md, C = np.array(mdot(q, qd)), num.coriolis(q, qd)
        _assert_skew(Md, C)


@pytest.mark.parametrize("name", ["pendulum", "planar_2r", "clamped_beam", "two_link_flexible",
                                  "canterbury_arm"])
def test_mdot_minus_2c_is_skew_symbolic(name):
    """On the sympy model: Mdot from sympy's diff of model.M, C from model.C."""
    m = model_of(name)
    q, qd = m.symbols
    Mdot = m.M.diff(q[0]) * qd[0]
    for k in range(1, m.n):
        Mdot += m.M.diff(q[k]) * qd[k]
    f = evaluator([Mdot, m.C], [list(q), list(qd)])
    for qv, qdv in random_states(m, 20, seed=12):
        _assert_skew(*f(qv, qdv))


@pytest.mark.parametrize("name", ALL_SPEC_IDS)
def test_mass_matrix_symmetric_positive_definite(name):
    m = model_of(name)
    num = m.numeric()
    for q, _ in random_states(m, 50, seed=13):
        M = num.mass_matrix(q)
        assert np.linalg.norm(M - M.T) <= 1e-14 * np.linalg.norm(M)
        assert np.linalg.eigvalsh(M).min() > 0.0


@pytest.mark.parametrize("name", ALL_SPEC_IDS)
def test_forward_then_inverse_dynamics_returns_tau(name):
    m = model_of(name)
    num = m.numeric()
    rng = np.random.default_rng(14)
    K, D = num.stiffness(), num.damping()
    for q, qd in random_states(m, 50, seed=14):
        tau = rng.standard_normal(m.nj)
        qdd = num.forward_dynamics(q, qd, tau)
        M = num.mass_matrix(q)
        terms = [M @ qdd, num.bias(q, qd), D @ qd, K @ q, num.gravity(q)]
        residual = sum(terms) - m.numeric().model.B @ tau
        # Cholesky is backward-stable: the residual is rounding relative to the terms' size
        scale = np.linalg.norm(M) * np.linalg.norm(qdd) + sum(np.linalg.norm(t) for t in terms[1:]) \
            + np.linalg.norm(tau)
        assert np.linalg.norm(residual) < IDENTITY_TOLERANCE * scale
        assert np.linalg.norm(qdd) > 0.0


def _gravity_potential(m):
    """V_g(q) from the independent planar reference model (flexarm itself only gives its gradient
    g); for a spatial arm the model's own V_g, whose gradient g is (the energy balance then checks
    M, h and g against each other)."""
    if m.planar:
        ref = reference_of(m.name)
        return lambda q: ref.evaluate(q, np.zeros(m.n))["Vg"]
    f = ca.Function("Vg", [m.sx.q], [m.sx.Vg])
    return lambda q: float(f(q))


def _accelerations(m, damping):
    """One CasADi function (q, qd, tau) -> (qdd, dE/dt claimed by the energy balance) of the
    model's own M, h, K, D and g: one call per right-hand side instead of four and a numpy solve
    (the suite's slowest tests were the interpreter's, not the model's)."""
    sx, n, nj = m.sx, m.n, m.nj
    D = ca.DM(m.numeric().damping()) if damping else ca.DM.zeros(n, n)
    q, qd, tau = ca.MX.sym("q", n), ca.MX.sym("qd", n), ca.MX.sym("tau", nj)
    terms = ca.Function("terms", [sx.q, sx.qd], [sx.M, sx.h, sx.g])
    M, h, g = terms(q, qd)
    force = -h - ca.mtimes(D, qd) - ca.mtimes(ca.DM(m.numeric().stiffness()), q) - g
    force = force + ca.vertcat(tau, ca.MX(n - nj, 1))
    qdd = ca.solve(M, force)   # LU with partial pivoting at each call: M as evaluated, not simplified
    power = -ca.dot(qd, ca.mtimes(D, qd)) + ca.dot(qd[:nj], tau)
    return ca.Function("rhs", [q, qd, tau], [qdd, power])


def _simulate(m, torque, damping, t_end, seed):
    num = m.numeric()
    K = num.stiffness()
    Vg = _gravity_potential(m)
    rng = np.random.default_rng(seed)
    q0 = np.concatenate([rng.uniform(-1, 1, m.nj), 0.01 * rng.standard_normal(m.ne)])
    qd0 = 0.5 * rng.standard_normal(m.n)
    n = m.n
    accelerations = _accelerations(m, damping)

    def rhs(t, x):
        q, qd = x[:n], x[n:2 * n]
        qdd, power = accelerations(q, qd, torque(t))
        return np.concatenate([qd, np.asarray(qdd).ravel(), [float(power)]])

    x0 = np.concatenate([q0, qd0, [0.0]])
    sol = solve_ivp(rhs, (0.0, t_end), x0, method="DOP853", rtol=1e-12, atol=1e-12,
                    dense_output=False, t_eval=np.linspace(0, t_end, 21))
    assert sol.success

    def energy(x):
        q, qd = x[:n], x[n:2 * n]
        return 0.5 * qd @ num.mass_matrix(q) @ qd + 0.5 * q @ K @ q + Vg(q)
    E = np.array([energy(x) for x in sol.y.T])
    work = sol.y[2 * n]
    scale = max(abs(E).max(), 1e-12)
    return E, work, scale


@pytest.mark.parametrize("name", ALL_SPEC_IDS)
def test_energy_is_conserved_without_torque_or_damping(name):
    m = model_of(name)
    E, work, scale = _simulate(m, lambda t: np.zeros(m.nj), damping=False, t_end=_t_end(m), seed=15)
    assert np.all(work == 0.0)
    assert np.abs(E - E[0]).max() < ENERGY_TOLERANCE * scale


@pytest.mark.parametrize("name", ALL_SPEC_IDS)
def test_energy_rate_is_input_power_minus_dissipation(name):
    """E(t) - E(0) = integral of (-qd^T D qd + thetadot^T tau) dt, integrated alongside."""
    m = model_of(name)
    amplitude = np.linspace(0.5, 1.5, m.nj)

    def torque(t):
        return amplitude * np.sin(3.0 * t + np.arange(m.nj))
    E, work, scale = _simulate(m, torque, damping=True, t_end=_t_end(m), seed=16)
    assert np.abs((E - E[0]) - work).max() < ENERGY_TOLERANCE * max(scale, np.abs(work).max())
