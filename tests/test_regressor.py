"""The rigid robot's regressor: Y(theta, thetadot, v, a) alpha = M_tt(theta) a + C_t(theta, thetadot) v
+ g_t(theta) (eq. 47, gravity where the spec has it), the rigid robot equals the flexible model with
its beams frozen, and the base parameters reproduce the same torques."""
from __future__ import annotations

import numpy as np
import pytest

from helpers import ALL_SPEC_IDS, model_of, relative_error
from helpers import evaluator

TOLERANCE = 1e-12


def _rigid_states(nj, count, seed):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (rng.uniform(-np.pi, np.pi, nj), rng.standard_normal(nj), rng.standard_normal(nj),
               rng.standard_normal(nj))


@pytest.mark.parametrize("name", ALL_SPEC_IDS)
def test_regressor_times_parameters_is_rigid_inverse_dynamics(name):
    m = model_of(name)
    num = m.numeric()
    alpha_random = np.random.default_rng(31).uniform(0.1, 2.0, len(m.parameter_names))
    for theta, thetadot, v, a in _rigid_states(m.nj, 50, 32):
        Y = num.rigid_regressor(theta, thetadot, v, a)
        assert Y.shape == (m.nj, len(m.parameter_names))
        for alpha in (m.parameter_values, alpha_random):
            torque = num.rigid_mass_matrix(theta, alpha) @ a + num.rigid_coriolis(theta, thetadot, alpha) @ v \
                + num.rigid_gravity(theta, alpha)
            assert relative_error(Y @ alpha, torque) < TOLERANCE


@pytest.mark.parametrize("name", ALL_SPEC_IDS)
def test_rigid_robot_is_the_frozen_flexible_arm(name):
    """M_tt(theta), C_t(theta, thetadot) thetadot and g_t(theta) of the rigid robot (lumped links)
    equal the flexible model's joint block at q_e = 0, qd_e = 0 (which never lumps anything)."""
    m = model_of(name)
    num = m.numeric()
    for theta, thetadot, _, _ in _rigid_states(m.nj, 30, 33):
        q = np.concatenate([theta, np.zeros(m.ne)])
        qd = np.concatenate([thetadot, np.zeros(m.ne)])
        assert relative_error(num.rigid_mass_matrix(theta), num.mass_matrix(q)[:m.nj, :m.nj]) < TOLERANCE
        h_rigid = num.rigid_coriolis(theta, thetadot) @ thetadot
        scale = np.linalg.norm(num.mass_matrix(q)) * thetadot @ thetadot
        assert np.linalg.norm(h_rigid - num.bias(q, qd)[:m.nj]) < TOLERANCE * scale
        g = num.gravity(q)[:m.nj]
        assert np.abs(num.rigid_gravity(theta) - g).max() <= TOLERANCE * max(1.0, np.abs(g).max())


# sympy's Christoffel symbols of the six-joint UR5 take minutes; its regressor is checked on the
# CasADi path against Pinocchio's (tests/test_urdf.py)
@pytest.mark.parametrize("name", [n for n in ALL_SPEC_IDS if n != "ur5_flexible"])
def test_sympy_regressor_matches_numeric(name):
    m = model_of(name)
    theta, thetadot, v, a, _ = m.rigid_symbols
    f = evaluator([m.Y], [list(theta), list(thetadot), list(v), list(a)])
    num = m.numeric()
    for state in _rigid_states(m.nj, 20, 34):
        assert relative_error(f(*state)[0], num.rigid_regressor(*state)) < TOLERANCE


@pytest.mark.parametrize("name", ALL_SPEC_IDS)
def test_base_parameters_reproduce_the_torques(name):
    """Y alpha = Y_b beta with beta = base_map alpha, at states the identification never saw, for
    the true and for random parameters; the base columns are independent."""
    m = model_of(name)
    num = m.numeric()
    base = m.base
    alpha_random = np.random.default_rng(35).uniform(-1.0, 1.0, len(m.parameter_names))
    stacked = []
    for theta, thetadot, v, a in _rigid_states(m.nj, 40, 36):
        Y = num.rigid_regressor(theta, thetadot, v, a)
        Yb = Y[:, list(base.columns)]
        stacked.append(Yb)
        for alpha in (m.parameter_values, alpha_random):
            assert relative_error(Yb @ (base.base_map @ alpha), Y @ alpha) < TOLERANCE
    assert np.linalg.matrix_rank(np.vstack(stacked)) == len(base.columns)


def test_paper_arm_base_parameters_are_the_textbook_regrouping():
    """Planar 3R without gravity: 9 base parameters, link 1's mass and first moments and the
    masses of links 2-3 fold into the inertias (Khalil & Dombre, ch. 12 regrouping)."""
    m = model_of("canterbury_arm")
    assert m.base_parameter_names == ["link1.Izz", "link2.mx", "link2.my", "link2.Izz", "rotor2.I",
                                      "link3.mx", "link3.my", "link3.Izz", "rotor3.I"]
    expr = dict(zip(m.base.names, m.base.expressions))
    assert expr["link1.Izz"].startswith("link1.Izz + rotor1.I")
    # link 3's mass enters link 2's first moment with the link-2 length d2 = 0.1120+0.327+0.0667
    d2 = 0.112 + 0.327 + 0.0667
    row = m.base.names.index("link2.mx")
    k = m.parameter_names.index("link3.m")
    assert abs(m.base.base_map[row, k] - d2) < 1e-12
