"""Shape functions and the beam frequency equation (CONVENTIONS section 2).

Expected values: the clamped-free roots b_k L = 1.87510407, 4.69409113, 7.85475744, 10.99554073
are CONVENTIONS' (the classical table, e.g. Blevins, Formulas for Natural Frequency and Mode
Shape, table 8-1); the tip-loaded roots are checked against the frequency equation as written in
CONVENTIONS, evaluated here independently."""
from __future__ import annotations

import numpy as np
import pytest

from helpers import model_of
from flexarm.model.shapes import (beam_integrals, exact_tip_loaded_frequencies, frequency_roots,
                                  mode_shapes, tip_loaded_frequencies)

TABLE_ROOTS = [1.87510407, 4.69409113, 7.85475744, 10.99554073]


def conventions_equation(lam, mu, j):
    c, s, ch, sh = np.cos(lam), np.sin(lam), np.cosh(lam), np.sinh(lam)
    return (1 + c * ch + mu * lam * (c * sh - s * ch) - j * lam**3 * (s * ch + c * sh)
            + mu * j * lam**4 * (1 - c * ch))


def test_clamped_free_roots_match_the_table():
    assert np.allclose(frequency_roots(4), TABLE_ROOTS, rtol=0, atol=5e-9)


@pytest.mark.parametrize("mu,j", [(0.0, 0.0), (0.5, 0.0), (6.17, 0.066), (79.2, 12.0), (1000.0, 50.0)])
def test_roots_solve_the_conventions_equation(mu, j):
    roots = frequency_roots(6, mu, j)
    assert np.all(np.diff(roots) > 0) and roots[0] > 0
    for lam in roots:
        # the equation grows like cosh(lam) * lam^4; a root makes it vanish against that size
        size = np.cosh(lam) * (1 + mu * lam + j * lam**3 + mu * j * lam**4)
        assert abs(conventions_equation(lam, mu, j)) < 1e-13 * size
    # and no root was skipped: the equation has exactly 6 sign changes below the 6th root + margin
    grid = np.linspace(1e-6, roots[-1] + 1e-9, 200001)
    assert np.count_nonzero(np.diff(np.sign(conventions_equation(grid, mu, j)))) == 6


def test_clamped_free_normalisation():
    L = 0.392
    shapes = mode_shapes("clamped_free", L, 8)
    tip = shapes.evaluate([L])[:, 0]
    assert np.allclose(tip, [2 * (-1) ** k for k in range(8)], rtol=0, atol=1e-12)  # 2 (-1)^(k+1)
    bi = beam_integrals(shapes, mass=L, EI=1.0)   # rhoA = 1: Mpp = int psi psi^T
    assert np.allclose(bi.Mpp, L * np.eye(8), rtol=0, atol=1e-12)


def test_clamped_free_equals_the_textbook_form():
    L, n = 0.5, 5
    shapes = mode_shapes("clamped_free", L, n)
    x = np.linspace(0, L, 41)
    for k, lam in enumerate(frequency_roots(n)):
        b = lam / L
        s = (np.cosh(lam) + np.cos(lam)) / (np.sinh(lam) + np.sin(lam))
        textbook = np.cosh(b * x) - np.cos(b * x) - s * (np.sinh(b * x) - np.sin(b * x))
        # the textbook form cancels terms of size cosh(lam): its own rounding is eps cosh(lam)
        own_rounding = np.finfo(float).eps * np.cosh(lam)
        assert np.abs(shapes.evaluate(x)[k] - textbook).max() < 10 * own_rounding


def test_high_modes_stay_accurate():
    """20 modes with a heavy tip: the textbook form would have lost all digits (cosh 60 ~ 1e26);
    the exact eigenfunctions stay orthogonal under the tip-loaded mass operator and diagonalise K."""
    L, m, EI, mt, Jt = 0.4, 0.2, 30.0, 5.0, 0.2
    shapes = mode_shapes("clamped_mass", L, 20, tip_mass=mt, tip_inertia=Jt, beam_mass=m)
    bi = beam_integrals(shapes, m, EI)
    M = bi.Mpp + mt * np.outer(bi.psi_tip, bi.psi_tip) + Jt * np.outer(bi.slope_tip, bi.slope_tip)
    d = np.sqrt(np.diag(M))
    assert np.abs(M / np.outer(d, d) - np.eye(20)).max() < 1e-9
    w2 = np.diag(bi.Kb) / np.diag(M)
    exact = exact_tip_loaded_frequencies(20, L, m, EI, mt, Jt)
    assert np.allclose(np.sqrt(w2), exact, rtol=1e-9)


def _bundled_beam():
    model = model_of("clamped_beam")
    beam = model.spec.beams[0]
    load = model.tip_loads[beam.name]
    return beam, load.m, load.Izz


def test_tip_load_of_the_bundled_beam_is_its_payload():
    beam, mt, jt = _bundled_beam()
    spec = model_of("clamped_beam").spec
    assert mt == spec.payload.mass and jt == spec.payload.inertia


@pytest.mark.parametrize("family", ["polynomial", "clamped_free", "clamped_mass"])
def test_assumed_modes_converge_from_above(family):
    """Rayleigh-Ritz: each frequency is an upper bound of the exact one and decreases as modes are
    added; clamped_mass is exact with its own modes."""
    beam, mt, jt = _bundled_beam()
    L, m, EI = beam.length, beam.mass, beam.flexible.EI
    exact = exact_tip_loaded_frequencies(8, L, m, EI, mt, jt)
    previous = None
    errors = []  # relative error of the first three frequencies, n = 3..8
    first = []   # relative error of the fundamental, n = 1..8
    for n in range(1, 9):
        shapes = mode_shapes(family, L, n, tip_mass=mt, tip_inertia=jt, beam_mass=m)
        w = tip_loaded_frequencies(beam_integrals(shapes, m, EI), mt, jt)
        assert np.all(w >= exact[:n] * (1 - 1e-10))
        if previous is not None:
            assert np.all(w[:-1] <= previous * (1 + 1e-10))
        if family == "clamped_mass":
            assert np.allclose(w, exact[:n], rtol=1e-8, atol=0)
        if n >= 3:
            errors.append(w[:3] / exact[:3] - 1)
        first.append(w[0] / exact[0] - 1)
        previous = w
    if family != "clamped_mass":
        # Never worse with an added mode; the fundamental a hundredfold better from 1 to 8 modes.
        # (clamped_free converges only algebraically under a heavy tip: with 8 modes its third
        # frequency is still ~13% high, which is why the clamped_mass family exists.)
        assert np.all(np.diff(np.array(errors), axis=0) <= 1e-12)
        assert first[-1] < first[0] / 100
