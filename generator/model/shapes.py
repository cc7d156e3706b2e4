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

Reproducible on every machine (flexarm.reproducible, docs/commands/generate.md): the roots are
refined in MP from a double-precision scan's brackets, the coefficients are the null vector of
the boundary conditions in MP, and every integral of one or two shape functions is a closed
form: a shape is an exponential polynomial of xi = x / L, sum c xi^p e^(s xi), whose products
and integrals over [0, 1] are evaluated in MP and rounded once (`beam_integrals`). numpy's
`evaluate` stays for plots and checks; `exact` gives the values that are emitted.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..lazy import lazy_module
from ..reproducible import MP, gauss_legendre, mpf, to_float
from ..reproducible import modal_damping as _exact_modal_damping

scipy_linalg = lazy_module("scipy.linalg")   # the analyses' eigenproblems only: not emitted

QUADRATURE_POINTS = 200   # Gauss-Legendre on [0, L]: the foreshortening integrals (spatial_beam)
ROOT_GRID_STEP = 2e-3     # sign-change scan of the frequency equation before the refinement
ROOT_STEPS = 200          # Illinois steps at most per root (about 12 reach PRECISION)


def frequency_function(lam, mu_t=0.0, j_t=0.0):
    """The clamped beam with tip mass and inertia (docs/physics.md),
    1 + c ch + mu lam (c sh - s ch) - j lam^3 (s ch + c sh) + mu j lam^4 (1 - c ch),
    divided by ch = cosh(lam) so it stays finite for every lam (same roots)."""
    lam = np.asarray(lam, dtype=float)
    c, s, th, sech = np.cos(lam), np.sin(lam), np.tanh(lam), 1.0 / np.cosh(lam)
    return (sech + c + mu_t * lam * (c * th - s) - j_t * lam**3 * (s + c * th)
            + mu_t * j_t * lam**4 * (sech - c))


def _frequency_function_mp(lam, mu_t, j_t):
    """frequency_function in MP."""
    c, s, th, sech = MP.cos(lam), MP.sin(lam), MP.tanh(lam), MP.sech(lam)
    return (sech + c + mu_t * lam * (c * th - s) - j_t * lam**3 * (s + c * th)
            + mu_t * j_t * lam**4 * (sech - c))


def refine_root(f, a, b):
    """The root of f (MP -> MP) in the bracket [a, b] (f(a) f(b) <= 0) to PRECISION bits, by the
    Illinois variant of regula falsi: a routine of MP arithmetic alone, so the same root on every
    machine."""
    a, b = mpf(a), mpf(b)
    fa, fb = f(a), f(b)
    if fa == 0:
        return a
    if fb == 0:
        return b
    if (fa > 0) == (fb > 0):
        raise ValueError("refine_root: the interval does not bracket a root")
    side, tol = 0, MP.ldexp(1, 8 - MP.prec)
    c = (a + b) / 2
    for _ in range(ROOT_STEPS):
        c = (a * fb - b * fa) / (fb - fa)
        fc = f(c)
        if fc == 0:
            return c
        if (fc > 0) == (fb > 0):
            b, fb = c, fc
            if side == -1:
                fa /= 2
            side = -1
        else:
            a, fa = c, fc
            if side == 1:
                fb /= 2
            side = 1
        if abs(b - a) <= tol * abs(c):
            break
    return c


@lru_cache(maxsize=256)
def _precise_roots(n: int, mu_t: float, j_t: float) -> tuple:
    """The first n roots in MP: a double-precision sign-change scan brackets them (a scan value
    off by rounding moves a bracket by one grid step at most, which the check in MP undoes), the
    refinement is MP's."""
    mu, j = mpf(mu_t), mpf(j_t)
    f = lambda lam: _frequency_function_mp(lam, mu, j)   # noqa: E731
    roots, start = [], 1e-9
    while len(roots) < n:
        grid = np.arange(start, start + 4 * np.pi, ROOT_GRID_STEP)
        values = frequency_function(grid, mu_t, j_t)
        if not np.all(np.isfinite(values)):
            raise ValueError("the frequency equation is not finite for these tip loads")
        for i in np.nonzero(np.signbit(values[:-1]) != np.signbit(values[1:]))[0]:
            a, b = grid[i], grid[i + 1]
            if (f(mpf(a)) > 0) == (f(mpf(b)) > 0):      # the scan's sign at an end was rounding's
                a, b = grid[max(i - 1, 0)], grid[min(i + 2, grid.size - 1)]
            root = refine_root(f, a, b)
            if not roots or root > roots[-1]:
                roots.append(root)
            if len(roots) == n:
                break
        start = grid[-1]
    return tuple(roots)


@lru_cache(maxsize=256)
def frequency_roots(n: int, mu_t: float = 0.0, j_t: float = 0.0) -> tuple:
    """The first n positive roots lambda_k = b_k L of the frequency equation, each the nearest
    double to the root (_precise_roots)."""
    return tuple(to_float(r) for r in _precise_roots(n, float(mu_t), float(j_t)))


# -- exponential polynomials: the exact integrals ---------------------------------------------
# A shape function of xi = x / L in [0, 1] as {(p, s): c}, the sum of c xi^p e^(s xi) (s real or
# complex in MP): products, derivatives and the integral over [0, 1] are closed forms, computed
# in MP and rounded once by the caller.

def poly_product(f: dict, g: dict) -> dict:
    out = {}
    for (p, s), c in f.items():
        for (q, r), d in g.items():
            key = (p + q, s + r)
            out[key] = out.get(key, 0) + c * d
    return out


def poly_derivative(f: dict, order: int = 1) -> dict:
    for _ in range(order):
        out = {}
        for (p, s), c in f.items():
            if s != 0:
                out[(p, s)] = out.get((p, s), 0) + c * s
            if p:
                out[(p - 1, s)] = out.get((p - 1, s), 0) + c * p
        f = out
    return f


def poly_value(f: dict, xi) -> object:
    xi = mpf(xi)
    return MP.fsum(c * xi**p * MP.exp(s * xi) if s != 0 else c * xi**p for (p, s), c in f.items())


@lru_cache(maxsize=65536)
def _moment(p: int, s) -> object:
    """int_0^1 xi^p e^(s xi) dxi: 1/(p+1) for s = 0, the power series for |s| < 1, else the
    recursion J_p = (e^s - p J_(p-1)) / s from expm1(s) / s, carried with log2(p!) more bits for
    what it cancels."""
    if s == 0:
        return MP.mpf(1) / (p + 1)
    if abs(s) < 1:
        total, term, k = 0, MP.mpf(1), 0
        while True:
            add = term / (p + k + 1)
            total += add
            if abs(add) <= MP.eps * abs(total) / 16:
                return total
            k += 1
            term = term * s / k
    with MP.workprec(MP.prec + int(math.lgamma(p + 1) / math.log(2)) + 8):
        e = MP.exp(s)
        J = MP.expm1(s) / s
        for k in range(1, p + 1):
            J = (e - k * J) / s
    return +J


def poly_integral(f: dict) -> object:
    """int_0^1 f, its real part."""
    total = MP.fsum(c * _moment(p, s) for (p, s), c in f.items())
    return total.real if isinstance(total, MP.mpc) else total


def poly_gram(fs, gs, symmetric=False) -> list:
    """[[int_0^1 f_i g_j]] (MP)."""
    out = [[None] * len(gs) for _ in fs]
    for i, f in enumerate(fs):
        for j, g in enumerate(gs):
            if symmetric and j < i:
                out[i][j] = out[j][i]
            else:
                out[i][j] = poly_integral(poly_product(f, g))
    return out


def rounded_matrix(rows) -> np.ndarray:
    """An MP matrix (list of rows) as doubles, each entry rounded once."""
    return np.array([[to_float(v) for v in row] for row in rows], dtype=float).reshape(
        len(rows), len(rows[0]) if rows else 0)


def rounded_vector(values) -> np.ndarray:
    return np.array([to_float(v) for v in values], dtype=float)


def _hyperbolic_coefficients(lam, mu_t, j_t) -> tuple:
    """(a, b, c, d) of psi(xi) = a e^(-lam xi) + b e^(lam (xi - 1)) + c cos(lam xi) + d sin(lam xi)
    in MP at the root lam: psi(0) = 0 and psi'(0) = 0 give c = -a - b e, d = a - b e (e = e^-lam);
    the tip moment and shear conditions (in y = bx, from EI u''(L) = -J_t u''_t'(L) and
    EI u'''(L) = m_t u_tt(L)) are then two equations in (a, b), singular at a root: (a, b) is the
    null vector of the larger."""
    e, c, s = MP.exp(-lam), MP.cos(lam), MP.sin(lam)
    f0, f1 = (e, 1, c, s), (-e, 1, -s, c)          # psi(1), psi'(1) / lam
    f2, f3 = (e, 1, -c, -s), (-e, 1, s, -c)        # psi''(1) / lam^2, psi'''(1) / lam^3
    k3, k1 = j_t * lam**3, mu_t * lam
    rows = []
    for r in ([f2[i] - k3 * f1[i] for i in range(4)], [f3[i] + k1 * f0[i] for i in range(4)]):
        rows.append((r[0] - r[2] + r[3], r[1] - e * r[2] - e * r[3]))
    ra, rb = max(rows, key=lambda r: abs(r[0]) + abs(r[1]))
    a, b = rb, -ra
    return a, b, -a - b * e, a - b * e


def _hyperbolic_poly(lam, coefficients) -> dict:
    """psi of _hyperbolic_coefficients as an exponential polynomial."""
    a, b, c, d = coefficients
    i = MP.mpc(0, 1)
    return {(0, -lam): a, (0, lam): b * MP.exp(-lam), (0, i * lam): (c - i * d) / 2,
            (0, -i * lam): (c + i * d) / 2}


@lru_cache(maxsize=256)
def _precise_modes(n: int, mu_t: float, j_t: float) -> tuple:
    """((lambda_k, (a, b, c, d)_k) in MP, k = 1..n): normalised so that int_0^1 psi^2 = 1, with
    a positive root curvature."""
    mu, j = mpf(mu_t), mpf(j_t)
    out = []
    for lam in _precise_roots(n, mu_t, j_t):
        coef = _hyperbolic_coefficients(lam, mu, j)
        f = _hyperbolic_poly(lam, coef)
        norm = MP.sqrt(poly_integral(poly_product(f, f)))
        curvature0 = coef[0] + coef[1] * MP.exp(-lam) - coef[2]      # psi''(0) / lam^2
        sign = 1 if curvature0 > 0 else -1
        out.append((lam, tuple(sign * v / norm for v in coef)))
    return tuple(out)


@dataclass(frozen=True)
class ModeShapes:
    """The n shape functions of one beam.

    polynomial: psi_k = (x/L)^(k+1). Otherwise psi_k(x) = a e^{-bx} + b e^{b(x-L)} + c cos bx
    + d sin bx with b = lambdas[k] / L and (a, b, c, d) = coefficients[k]: the doubles nearest
    the MP values (for the tip load mu_t, j_t) that the exact routines use (`polys`)."""
    family: str
    length: float
    n: int
    lambdas: tuple = ()
    coefficients: tuple = ()
    mu_t: float = 0.0
    j_t: float = 0.0

    def evaluate(self, x, derivative: int = 0) -> np.ndarray:
        """psi_k^(derivative)(x) for every mode: an (n, len(x)) array, by numpy (whose exp, sin
        and cos differ by CPU in the last bit: for plots and checks; `exact` for what is
        emitted)."""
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

    def polys(self) -> tuple:
        """Each psi_k(x) = f_k(x / L) as an exponential polynomial of xi, in MP."""
        return _shape_polys(self.family, self.n, self.mu_t, self.j_t)

    def exact(self, x, derivative: int = 0) -> np.ndarray:
        """evaluate() in MP, each value rounded once: the same on every machine."""
        return exact_values(self.polys(), self.length, x, derivative)

    def nodes(self, points: int = QUADRATURE_POINTS) -> "ModeNodes":
        return _mode_nodes(self.family, self.n, self.mu_t, self.j_t, points)


def exact_values(polys, length, x, derivative) -> np.ndarray:
    """f_k^(derivative)(x / L) / L^derivative of exponential polynomials f_k, rounded once."""
    L = mpf(length)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    scale = L ** -derivative
    return np.array([[to_float(poly_value(poly_derivative(f, derivative), mpf(v) / L) * scale)
                      for v in x] for f in polys], dtype=float).reshape(len(polys), x.size)


@lru_cache(maxsize=256)
def _shape_polys(family: str, n: int, mu_t: float, j_t: float) -> tuple:
    if family == "polynomial":
        return tuple({(k + 2, 0): MP.mpf(1)} for k in range(n))
    return tuple(_hyperbolic_poly(lam, coef) for lam, coef in _precise_modes(n, mu_t, j_t))


@dataclass(frozen=True)
class ModeNodes:
    """A family's shapes at the Gauss-Legendre nodes xi_k of [0, 1] (weights w), for the one
    quadrature without a closed form (the foreshortening's, spatial_beam): the basis functions
    there computed in MP and rounded once, so that what is built from them in IEEE double
    operations is the same on every machine. Hyperbolic mode k: basis[k] = (e^(-lam xi),
    e^(lam (xi - 1)), cos(lam xi), sin(lam xi)); polynomial: basis is empty. values: psi_k(xi)."""
    xi: np.ndarray
    w: np.ndarray
    basis: tuple
    values: np.ndarray


@lru_cache(maxsize=64)
def _mode_nodes(family, n, mu_t, j_t, points) -> ModeNodes:
    t, w = gauss_legendre(points)
    xi, w = (t + 1.0) / 2.0, w / 2.0
    if family == "polynomial":
        values = np.array([power(xi, k + 2) for k in range(n)]).reshape(n, points)
        return ModeNodes(xi, w, (), values)
    basis, values = [], []
    for lam, coef in _precise_modes(n, mu_t, j_t):
        em = np.array([to_float(MP.exp(-lam * mpf(v))) for v in xi])
        ep = np.array([to_float(MP.exp(lam * (mpf(v) - 1))) for v in xi])
        cs = [MP.cos_sin(lam * mpf(v)) for v in xi]
        cos = np.array([to_float(c) for c, _ in cs])
        sin = np.array([to_float(s) for _, s in cs])
        basis.append((em, ep, cos, sin))
        a, b, c, d = (to_float(v) for v in coef)
        values.append(a * em + b * ep + c * cos + d * sin)
    return ModeNodes(xi, w, tuple(basis), np.array(values).reshape(n, points))


def power(x, p: int) -> np.ndarray:
    """x^p by repeated multiplication (numpy's ** of other powers than 2 is libm's pow)."""
    out = np.ones_like(x)
    for _ in range(p):
        out = out * x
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
    mu_t, j_t = float(mu_t), float(j_t)
    if not (math.isfinite(mu_t) and math.isfinite(j_t)):
        raise ValueError("the tip load of the clamped_mass shapes is not finite")
    modes = _precise_modes(n, mu_t, j_t)
    return ModeShapes(family, length, n, tuple(to_float(lam) for lam, _ in modes),
                      tuple(tuple(to_float(v) for v in coef) for _, coef in modes), mu_t, j_t)


@dataclass(frozen=True)
class BeamIntegrals:
    """The constants a uniform beam's kinetic, elastic and gravity energy need (per unit basis):
    mass m, S1 = int rhoA x, J0 = int rhoA x^2, s = int rhoA psi, sx = int rhoA x psi,
    Mpp = int rhoA psi psi^T, Kb = int EI psi'' psi''^T, psi(L) and psi'(L). With
    foreshortening (u_f(x) = -1/2 g(x)^T z over the products z_p = q_i q_j of `pairs`), its
    integrals G1, Gx, Q4, C_y and the tip's G_tip, G_tip_matrix, as a spatial beam's
    (spatial_beam._foreshortening_integrals)."""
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
    foreshortening: bool = False
    pairs: tuple = ()
    G1: np.ndarray = None
    Gx: np.ndarray = None
    Q4: np.ndarray = None
    C_y: np.ndarray = None
    G_tip: np.ndarray = None
    G_tip_matrix: np.ndarray = None


# An off-diagonal entry of a modal Gram matrix below this fraction of sqrt(A_ii A_jj) is zero in
# exact arithmetic (orthogonal modes): the integrals in MP leave ~1e-33 of it, written as 0.
ORTHOGONAL = 1e-11


def without_quadrature_noise(A: np.ndarray) -> np.ndarray:
    """A symmetric positive semidefinite Gram matrix with its orthogonality noise set to 0."""
    A = np.array(A, dtype=float)
    scale = np.sqrt(np.abs(np.outer(np.diag(A), np.diag(A))))
    A[np.abs(A) <= ORTHOGONAL * scale] = 0.0
    return A


@dataclass(frozen=True)
class UnitIntegrals:
    """A family's integrals over xi in [0, 1], in MP (psi(x) = f(x / L), derivatives in xi):
    int f, int xi f, int f f^T, int f'' f''^T, f(1), f'(1)."""
    s: tuple
    sx: tuple
    gram: tuple
    gram2: tuple
    tip: tuple
    slope: tuple


@lru_cache(maxsize=256)
def unit_integrals_of(shapes) -> UnitIntegrals:
    """The UnitIntegrals of a ModeShapes or spatial_beam.TorsionShapes (memoised by its fields:
    a payload variant's beams repeat them)."""
    polys = shapes.polys()
    xi = {(1, 0): MP.mpf(1)}
    d1 = [poly_derivative(f) for f in polys]
    d2 = [poly_derivative(f, 2) for f in polys]
    return UnitIntegrals(
        tuple(poly_integral(f) for f in polys),
        tuple(poly_integral(poly_product(xi, f)) for f in polys),
        tuple(map(tuple, poly_gram(polys, polys, True))),
        tuple(map(tuple, poly_gram(d2, d2, True))),
        tuple(poly_value(f, 1) for f in polys), tuple(poly_value(f, 1) for f in d1))


@lru_cache(maxsize=256)
def slope_gram_of(shapes) -> tuple:
    """int_0^1 f' f'^T (MP rows)."""
    d1 = [poly_derivative(f) for f in shapes.polys()]
    return tuple(map(tuple, poly_gram(d1, d1, True)))


@lru_cache(maxsize=256)
def cross_gram_of(a, b) -> tuple:
    """int_0^1 f_a f_b^T of two families of one beam (MP rows)."""
    return tuple(map(tuple, poly_gram(a.polys(), b.polys())))


def scaled(values, factor) -> np.ndarray:
    """factor (MP) times each MP value, rounded once: a vector, or a matrix as row tuples."""
    if values and isinstance(values[0], tuple):
        return rounded_matrix([[factor * v for v in row] for row in values])
    return rounded_vector([factor * v for v in values])


def beam_integrals(shapes: ModeShapes, mass: float, EI: float) -> BeamIntegrals:
    """The shapes' exact integrals (UnitIntegrals: closed forms in MP) scaled to the beam, each
    rounded once: s = m int f, sx = m L int xi f, Mpp = m int f f^T, Kb = EI / L^3 int f'' f''^T,
    psi(L) = f(1), psi'(L) = f'(1) / L."""
    L, m = mpf(shapes.length), mpf(mass)
    u = unit_integrals_of(shapes)
    return BeamIntegrals(
        length=shapes.length, mass=mass, S1=mass * shapes.length / 2.0,
        J0=mass * shapes.length * shapes.length / 3.0,
        s=scaled(u.s, m), sx=scaled(u.sx, m * L),
        Mpp=without_quadrature_noise(scaled(u.gram, m)),
        Kb=without_quadrature_noise(scaled(u.gram2, mpf(EI) / L**3)),
        psi_tip=scaled(u.tip, 1), slope_tip=scaled(u.slope, 1 / L))


def clamped_modes(M, K):
    """(w, Phi) of K Phi = M Phi diag(w^2), Phi^T M Phi = I: a family's modes in its own basis."""
    w2, phi = scipy_linalg.eigh(K, M)
    return np.sqrt(np.clip(w2, 0.0, None)), phi


def modal_damping(M, K, zeta: float) -> np.ndarray:
    """M Phi diag(2 zeta w_k) Phi^T M of the modes (w, Phi) = clamped_modes(M, K): the damping
    that gives each of them the ratio zeta; in MP, rounded once (reproducible.modal_damping)."""
    return without_quadrature_noise(_exact_modal_damping(M, K, zeta))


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
    return np.sqrt(np.clip(scipy_linalg.eigh(K, loaded, eigvals_only=True), 0.0, None))


def tip_loaded_frequencies(integrals: BeamIntegrals, tip_mass: float, tip_inertia: float):
    """Rayleigh-Ritz natural frequencies (rad/s) of the clamped beam in its own basis, loaded at
    the tip by a rigid mass and rotary inertia."""
    return loaded_frequencies(integrals.Mpp, integrals.Kb, (tip_mass, integrals.psi_tip),
                              (tip_inertia, integrals.slope_tip))


def exact_tip_loaded_frequencies(n, length, mass, EI, tip_mass, tip_inertia):
    """w_k = lambda_k^2 sqrt(EI / (rhoA L^4)) from the exact frequency equation."""
    lambdas = np.array(frequency_roots(n, tip_mass / mass, tip_inertia / (mass * length**2)))
    return lambdas**2 * np.sqrt(EI / (mass / length * length**4))
