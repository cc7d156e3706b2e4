"""The derived model equals the independent CasADi reference (flexarm/verify/reference.py: textbook
shape functions, quadrature of the kinetic energy, Hessians by AD) at 50 seeded random states,
for every bundled spec: both the sympy expressions and the fast numeric evaluators."""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest
import sympy as sp

from helpers import SPEC_IDS, model_of, random_states, reference_of, relative_error
from helpers import evaluator

TOLERANCE = 1e-10  # the bound; observed agreement is ~1e-13


@lru_cache(maxsize=None)
def sympy_functions(name):
    m = model_of(name)
    q, qd = m.symbols
    return evaluator([m.M, m.h, m.rho, m.J_theta, m.J_e, m.g], [list(q), list(qd)])


def _h_error(h, ref):
    """h = C qd can cancel far below the size of its terms (a matrix-vector product is only
    backward-stable), so its error is measured against the size of those terms
    (||C|| ||qd|| + ||M|| ||qd||^2, from the reference)."""
    return np.linalg.norm(np.asarray(h).ravel() - ref["h"]) / max(ref["h_scale"], 1e-300)


def _compare(name, evaluate):
    m, ref = model_of(name), reference_of(name)
    worst = {}
    for q, qd in random_states(m, 50):
        got, want = evaluate(q, qd), ref.evaluate(q, qd)
        errors = {k: relative_error(got[k], want[k]) for k in ("M", "rho", "J_theta", "J_e", "g")}
        errors["h"] = _h_error(got["h"], want)
        for k, e in errors.items():
            worst[k] = max(worst.get(k, 0.0), e)
    assert all(e < TOLERANCE for e in worst.values()), worst


@pytest.mark.parametrize("name", SPEC_IDS)
def test_sympy_model_matches_reference(name):
    f = sympy_functions(name)

    def evaluate(q, qd):
        M, h, rho, Jt, Je, g = f(q, qd)
        return {"M": M, "h": h, "rho": rho.ravel(), "J_theta": Jt, "J_e": Je, "g": g.ravel()}
    _compare(name, evaluate)


@pytest.mark.parametrize("name", SPEC_IDS)
def test_numeric_model_matches_reference(name):
    num = model_of(name).numeric()

    def evaluate(q, qd):
        Jt, Je = num.jacobians(q)
        return {"M": num.mass_matrix(q), "h": num.bias(q, qd), "rho": num.tip_pose(q),
                "J_theta": Jt, "J_e": Je, "g": num.gravity(q)}
    _compare(name, evaluate)


@pytest.mark.parametrize("name", SPEC_IDS)
def test_stiffness_and_damping_match_reference(name):
    m, ref = model_of(name), reference_of(name)
    num = m.numeric()
    assert relative_error(num.stiffness(), ref.K) < TOLERANCE
    assert relative_error(num.stiffness(), ref.K_from_energy) < TOLERANCE  # Hessian of 1/2 EI u''^2
    assert relative_error(num.damping(), ref.D) < TOLERANCE


@pytest.mark.parametrize("name", SPEC_IDS)
def test_coriolis_sympy_matches_numeric(name):
    """model.C (sympy, body by body) against the CasADi C (AD of the assembled M)."""
    m = model_of(name)
    q, qd = m.symbols
    f = evaluator([m.C], [list(q), list(qd)])
    num = m.numeric()
    for qv, qdv in random_states(m, 20, seed=3):
        C = num.coriolis(qv, qdv)
        assert relative_error(f(qv, qdv)[0], C) < TOLERANCE
        # and C qd is the bias (the scale: the terms of h, as above)
        scale = np.linalg.norm(C) * np.linalg.norm(qdv) + np.linalg.norm(
            num.mass_matrix(qv)) * qdv @ qdv
        assert np.linalg.norm(C @ qdv - num.bias(qv, qdv)) <= TOLERANCE * scale


@pytest.mark.parametrize("name", SPEC_IDS)
def test_sympy_energies_jdot_and_rigid_kinematics_match_reference(name):
    """T, V and Jdot_theta of the sympy model against the reference; F_r(theta) = rho(theta, 0)
    and the numeric Jdot_theta too. V_g has an arbitrary constant: compared up to V(0)."""
    m, ref = model_of(name), reference_of(name)
    q, qd = m.symbols
    theta = list(q[:m.nj])
    f = evaluator([sp.Matrix([m.T, m.V]), m.Jdot_theta], [list(q), list(qd)])
    fr = evaluator([m.F_r], [theta])
    num = m.numeric()
    zero = np.zeros(m.n)
    V0_model, V0_ref = f(zero, zero)[0][1, 0], ref.evaluate(zero, zero)["V"]
    for qv, qdv in random_states(m, 50, seed=5):
        (energies, Jdot), want = f(qv, qdv), ref.evaluate(qv, qdv)
        assert abs(energies[0, 0] - want["T"]) < TOLERANCE * max(abs(want["T"]), 1e-300)
        scale = max(abs(want["V"]), abs(V0_ref), 1.0)
        assert abs((energies[1, 0] - V0_model) - (want["V"] - V0_ref)) < TOLERANCE * scale
        assert relative_error(Jdot, want["Jdot_theta"]) < TOLERANCE
        assert relative_error(num.jdot_theta(qv, qdv), want["Jdot_theta"]) < TOLERANCE
        rigid = np.concatenate([qv[:m.nj], np.zeros(m.ne)])
        assert relative_error(fr(qv[:m.nj])[0].ravel(), ref.evaluate(rigid, zero)["rho"]) < TOLERANCE
