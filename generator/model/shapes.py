"""Assumed-mode shape functions of a clamped beam and the modal integrals built from them.

Families (docs/physics.md):
* polynomial:   psi_k(x) = (x/L)^(k+1), k = 1..n.
* clamped_free: eigenfunctions of the clamped-free beam.
* clamped_mass: eigenfunctions of the beam clamped at x = 0 and loaded at x = L by a rigid mass
  m_t and rotary inertia J_t (about the tip).

The hyperbolic families are evaluated in the basis e^{-bx}, e^{b(x-L)}, cos bx, sin bx, which
stays bounded on [0, L]: the textbook form cosh - cos - s (sinh - sin) cancels catastrophically
for bL above about 20, i.e. beyond the sixth mode. Every mode is normalised so that the integral
of psi_k^2 over [0, L] is L, with positive root curvature psi_k''(0) > 0 (so clamped_free has
psi_k(L) = 2 (-1)^(k+1), as in docs/physics.md).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.linalg import eigh
from scipy.optimize import brentq

QUADRATURE_POINTS = 200   # Gauss-Legendre: exact for polynomials, ~1e-15 for 20 hyperbolic modes
ROOT_GRID_STEP = 2e-3     # sign-change scan of the frequency equation before bisection


def frequency_function(lam, mu_t=0.0, j_t=0.0):
    """The clamped beam with tip mass and inertia (docs/physics.md),
    1 + c ch + mu lam (c sh - s ch) - j lam^3 (s ch + c sh) + mu j lam^4 (1 - c ch),
    divided by ch = cosh(lam) so it stays finite for every lam (same roots)."""
    lam = np.asarray(lam, dtype=float)
    c, s, th, sech = np.cos(lam), np.sin(lam), np.tanh(lam), 1.0 / np.cosh(lam)
    return (sech + c + mu_t * lam * (c * th - s) - j_t * lam**3 * (s + c * th)
            + mu_t * j_t * lam**4 * (sech - c))


@lru_cache(maxsize=256)
def frequency_roots(n: int, mu_t: float = 0.0, j_t: float = 0.0) -> tuple:
    """The first n positive roots lambda_k = b_k L of the frequency equation.

    The scaled function is 2 at lam = 0 and bounded, so a fine sign-change scan followed by
    Brent's method finds every root in order; the scan extends until n roots are found."""
    roots, start = [], 1e-9
    while len(roots) < n:
        grid = np.arange(start, start + 4 * np.pi, ROOT_GRID_STEP)
        values = frequency_function(grid, mu_t, j_t)
        for i in np.nonzero(np.signbit(values[:-1]) != np.signbit(values[1:]))[0]:
            roots.append(brentq(frequency_function, grid[i], grid[i + 1], args=(mu_t, j_t),
                                xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200))
            if len(roots) == n:
                break
        start = grid[-1]
    return tuple(roots)


def _boundary_matrix(lam, mu_t, j_t):
    """Rows: psi(0) = 0, psi'(0) = 0, the tip moment and shear conditions
    psi''(L) = j lam^3 psi'(L) and psi'''(L) = -mu lam psi(L) (in y = bx, derived from
    EI u''(L) = -J_t u''_t'(L) and EI u'''(L) = m_t u_tt(L)), acting on (a, b, c, d)."""
    e = np.exp(-lam)
    c, s = np.cos(lam), np.sin(lam)
    f0 = np.array([e, 1.0, c, s])
    f1 = np.array([-e, 1.0, -s, c])
    f2 = np.array([e, 1.0, -c, -s])
    f3 = np.array([-e, 1.0, s, -c])
    rows = np.array([[1.0, e, 1.0, 0.0], [-1.0, e, 0.0, 1.0],
                     f2 - j_t * lam**3 * f1, f3 + mu_t * lam * f0])
    return rows / np.linalg.norm(rows, axis=1, keepdims=True)


@dataclass(frozen=True)
class ModeShapes:
    """The n shape functions of one beam.

    polynomial: psi_k = (x/L)^(k+1). Otherwise psi_k(x) = a e^{-bx} + b e^{b(x-L)} + c cos bx
    + d sin bx with b = lambdas[k] / L and (a, b, c, d) = coefficients[k]."""
    family: str
    length: float
    n: int
    lambdas: tuple = ()
    coefficients: tuple = ()

    def evaluate(self, x, derivative: int = 0) -> np.ndarray:
        """psi_k^(derivative)(x) for every mode: an (n, len(x)) array."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        L = self.length
        if self.family == "polynomial":
            out = np.empty((self.n, x.size))
            for k in range(self.n):
                power = k + 2
                coef = np.prod(np.arange(power, power - derivative, -1)) if derivative else 1.0
                out[k] = (0.0 if power < derivative else
                          coef * x ** (power - derivative) / L ** power)
            return out
        out = np.empty((self.n, x.size))
        for k, (lam, (a, b, c, d)) in enumerate(zip(self.lambdas, self.coefficients)):
            beta = lam / L
            y = beta * x
            em, ep = np.exp(-y), np.exp(y - lam)
            cy, sy = np.cos(y), np.sin(y)
            sign = (-1) ** derivative
            # derivatives cycle: e^{-y} -> -e^{-y}, cos -> -sin -> -cos -> sin
            trig = [(cy, sy), (-sy, cy), (-cy, -sy), (sy, -cy)][derivative % 4]
            out[k] = beta**derivative * (sign * a * em + b * ep + c * trig[0] + d * trig[1])
        return out


def mode_shapes(family: str, length: float, n: int, tip_mass: float = 0.0,
                tip_inertia: float = 0.0, beam_mass: float = 1.0) -> ModeShapes:
    """The shape functions of a beam; tip_mass and tip_inertia (kg, kg m^2 about the tip) and
    the beam's own mass enter only the clamped_mass family."""
    if family == "polynomial":
        return ModeShapes("polynomial", length, n)
    if family == "clamped_free":
        mu_t = j_t = 0.0
    elif family == "clamped_mass":
        mu_t = tip_mass / beam_mass
        j_t = tip_inertia / (beam_mass * length**2)
    else:
        raise ValueError(f"unknown shape family {family!r}")
    lambdas = frequency_roots(n, float(mu_t), float(j_t))
    coefficients = []
    x, w = _quadrature(length)
    for lam in lambdas:
        _, _, vt = np.linalg.svd(_boundary_matrix(lam, mu_t, j_t))
        coef = vt[-1]
        shape = ModeShapes(family, length, 1, (lam,), (tuple(coef),))
        norm = np.sqrt(np.dot(w, shape.evaluate(x)[0] ** 2) / length)
        curvature0 = coef[0] + coef[1] * np.exp(-lam) - coef[2]   # psi''(0) / beta^2
        coefficients.append(tuple(np.sign(curvature0) * coef / norm))
    return ModeShapes(family, length, n, tuple(lambdas), tuple(coefficients))


@lru_cache(maxsize=64)
def _quadrature_unit(points: int):
    return leggauss(points)


def _quadrature(length: float, points: int = QUADRATURE_POINTS):
    """Gauss-Legendre nodes and weights on [0, length]."""
    t, w = _quadrature_unit(points)
    return 0.5 * length * (t + 1.0), 0.5 * length * w


@dataclass(frozen=True)
class BeamIntegrals:
    """The constants a uniform beam's kinetic, elastic and gravity energy need (per unit basis):
    mass m, S1 = int rhoA x, J0 = int rhoA x^2, s = int rhoA psi, sx = int rhoA x psi,
    Mpp = int rhoA psi psi^T, Kb = int EI psi'' psi''^T, psi(L) and psi'(L)."""
    length: float
    mass: float
    S1: float
    J0: float
    s: np.ndarray
    sx: np.ndarray
    Mpp: np.ndarray
    Kb: np.ndarray
    psi_tip: np.ndarray
    slope_tip: np.ndarray


# An off-diagonal entry of a modal Gram matrix below this fraction of sqrt(A_ii A_jj) is zero in
# exact arithmetic (orthogonal modes) and quadrature noise in ours (seen: 1e-14): written as 0.
ORTHOGONAL = 1e-11


def without_quadrature_noise(A: np.ndarray) -> np.ndarray:
    """A symmetric positive semidefinite Gram matrix with its orthogonality noise set to 0."""
    A = np.array(A, dtype=float)
    scale = np.sqrt(np.abs(np.outer(np.diag(A), np.diag(A))))
    A[np.abs(A) <= ORTHOGONAL * scale] = 0.0
    return A


def beam_integrals(shapes: ModeShapes, mass: float, EI: float) -> BeamIntegrals:
    L = shapes.length
    rho_a = mass / L
    x, w = _quadrature(L)
    psi = shapes.evaluate(x)
    psi2 = shapes.evaluate(x, 2)
    return BeamIntegrals(
        length=L, mass=mass, S1=mass * L / 2.0, J0=mass * L * L / 3.0,
        s=rho_a * psi @ w, sx=rho_a * psi @ (w * x),
        Mpp=without_quadrature_noise(rho_a * (psi * w) @ psi.T),
        Kb=without_quadrature_noise(EI * (psi2 * w) @ psi2.T),
        psi_tip=shapes.evaluate([L])[:, 0], slope_tip=shapes.evaluate([L], 1)[:, 0])


def isolated_modes(integrals: BeamIntegrals):
    """(w, Phi) of the beam alone (clamped, nothing at the tip): K Phi = M Phi diag(w^2),
    Phi^T Mpp Phi = I."""
    return clamped_modes(integrals.Mpp, integrals.Kb)


def clamped_modes(M, K):
    """(w, Phi) of K Phi = M Phi diag(w^2), Phi^T M Phi = I: a family's modes in its own basis."""
    w2, phi = eigh(K, M)
    return np.sqrt(np.clip(w2, 0.0, None)), phi


def modal_damping(M, K, zeta: float) -> np.ndarray:
    """M Phi diag(2 zeta w_k) Phi^T M of the modes (w, Phi) = clamped_modes(M, K): the damping
    that gives each of them the ratio zeta."""
    w, phi = clamped_modes(M, K)
    m_phi = M @ phi
    return without_quadrature_noise(m_phi @ np.diag(2.0 * zeta * w) @ m_phi.T)


def damping_matrix(integrals: BeamIntegrals, zeta: float) -> np.ndarray:
    """D_b = M_b Phi diag(2 zeta w_k) Phi^T M_b (docs/physics.md): modal damping zeta of
    the isolated beam's modes."""
    return modal_damping(integrals.Mpp, integrals.Kb, zeta)


def loaded_frequencies(M, K, *loads) -> np.ndarray:
    """Rayleigh-Ritz natural frequencies (rad/s) of K Phi = (M + sum c v v^T) Phi w^2: the family
    in its own basis carrying rigid tip loads, each (c, v) an inertia c on the tip value v^T q
    (a mass on the tip deflection, a rotary inertia on the tip slope or twist)."""
    loaded = np.array(M, dtype=float)
    for c, v in loads:
        loaded = loaded + c * np.outer(v, v)
    return np.sqrt(np.clip(eigh(K, loaded, eigvals_only=True), 0.0, None))


def tip_loaded_frequencies(integrals: BeamIntegrals, tip_mass: float, tip_inertia: float):
    """Rayleigh-Ritz natural frequencies (rad/s) of the clamped beam in its own basis, loaded at
    the tip by a rigid mass and rotary inertia."""
    return loaded_frequencies(integrals.Mpp, integrals.Kb, (tip_mass, integrals.psi_tip),
                              (tip_inertia, integrals.slope_tip))


def exact_tip_loaded_frequencies(n, length, mass, EI, tip_mass, tip_inertia):
    """w_k = lambda_k^2 sqrt(EI / (rhoA L^4)) from the exact frequency equation."""
    lambdas = np.array(frequency_roots(n, tip_mass / mass, tip_inertia / (mass * length**2)))
    return lambdas**2 * np.sqrt(EI / (mass / length * length**4))
