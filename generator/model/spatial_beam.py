"""A spatial beam's shape functions and modal integrals (docs/physics.md, spatial arms).

Families of coordinates, in q's order: bending along y (`flexible`), bending along z
(`bending_z`), twist about x (`torsion`). Bending shapes are shapes.mode_shapes; torsion shapes:
* polynomial:   chi_k = (x/L)^k,
* clamped_free: chi_k = sqrt(2) sin((2k-1) pi x / 2L), the clamped-free shaft's modes,
* clamped_mass: chi_k = c_k sin(b_k x), b_k L tan(b_k L) = rhoJ_p L / J_t, the shaft clamped at
  its root with a rigid inertia J_t at its tip (Rao, Mechanical Vibrations, torsion of a shaft
  carrying a disc), normalised so that the integral of chi_k^2 over [0, L] is L.
The integrals are those spatial.beam_kinetic_energy needs. Reproducible on every machine
(flexarm.reproducible): the roots, the shapes and every integral of one or two shape functions
are closed forms evaluated in MP and rounded once (shapes.py's exponential polynomials). With
foreshortening, u_f(x) = -1/2 b^T G(x) b with G(x) = int_0^x blockdiag(psi_y' psi_y'^T,
psi_z' psi_z'^T): G(x) is a closed form too, whose coefficients come from MP, evaluated at the
nodes of a Gauss-Legendre rule on [0, L] from the shapes' basis functions there (MP's, rounded
once), in IEEE double operations alone, and the integrals of its products are that rule's sums
by math.fsum.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from ..reproducible import MP, mpf, to_float
from .shapes import (QUADRATURE_POINTS, cross_gram_of, modal_damping, poly_derivative,
                     poly_product, power, refine_root, rounded_matrix, scaled, slope_gram_of,
                     unit_integrals_of, without_quadrature_noise)


@dataclass(frozen=True)
class TorsionShapes:
    """chi_k(x) = coefficients[k] sin(b_k x) (b_k = lambdas[k] / L), or (x/L)^k (polynomial); the
    doubles nearest the MP values (for the tip ratio rhoJ_p L / J_t, inf for none) that the exact
    routines use (`polys`)."""
    family: str
    length: float
    n: int
    lambdas: tuple = ()
    coefficients: tuple = ()
    ratio: float = math.inf

    def evaluate(self, x, derivative: int = 0) -> np.ndarray:
        """By numpy (its sin and cos differ by CPU in the last bit): `exact` for emitted values."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        L = self.length
        out = np.empty((self.n, x.size))
        if self.family == "polynomial":
            for k in range(self.n):
                power_ = k + 1
                coef = np.prod(np.arange(power_, power_ - derivative, -1)) if derivative else 1.0
                out[k] = 0.0 if power_ < derivative else coef * x ** (power_ - derivative) / L ** power_
            return out
        for k, (lam, c) in enumerate(zip(self.lambdas, self.coefficients)):
            b = lam / L
            phase = [np.sin, np.cos, lambda y: -np.sin(y), lambda y: -np.cos(y)][derivative % 4]
            out[k] = c * b ** derivative * phase(b * x)
        return out

    def polys(self) -> tuple:
        """chi_k(x) = f_k(x / L) as exponential polynomials of xi (shapes.py), in MP."""
        return _torsion_polys(self.family, self.n, self.ratio)

    def exact(self, x, derivative: int = 0) -> np.ndarray:
        """evaluate() in MP, each value rounded once."""
        from .shapes import exact_values
        return exact_values(self.polys(), self.length, x, derivative)


@lru_cache(maxsize=256)
def _precise_torsion_roots(n: int, ratio: float) -> tuple:
    """In MP: (2k - 1) pi / 2 for no tip inertia, else the root of lambda sin - ratio cos in
    ((k-1) pi, (k-1) pi + pi/2)."""
    if not math.isfinite(ratio):
        return tuple((2 * k - 1) * MP.pi / 2 for k in range(1, n + 1))
    r = mpf(ratio)
    f = lambda lam: lam * MP.sin(lam) - r * MP.cos(lam)   # noqa: E731
    return tuple(refine_root(f, (k - 1) * MP.pi, (k - 1) * MP.pi + MP.pi / 2) for k in range(1, n + 1))


@lru_cache(maxsize=256)
def _precise_torsion(n: int, ratio: float) -> tuple:
    """((lambda_k, c_k)) in MP, c_k = (1/2 - sin(2 lambda) / (4 lambda))^(-1/2): int_0^1 chi^2 = 1."""
    return tuple((lam, 1 / MP.sqrt(MP.mpf(1) / 2 - MP.sin(2 * lam) / (4 * lam)))
                 for lam in _precise_torsion_roots(n, ratio))


@lru_cache(maxsize=256)
def _torsion_polys(family: str, n: int, ratio: float) -> tuple:
    if family == "polynomial":
        return tuple({(k + 1, 0): MP.mpf(1)} for k in range(n))
    i = MP.mpc(0, 1)
    return tuple({(0, i * lam): c / (2 * i), (0, -i * lam): -c / (2 * i)}
                 for lam, c in _precise_torsion(n, ratio))


def torsion_roots(n: int, ratio: float) -> tuple:
    """The first n roots of lambda tan(lambda) = ratio (ratio = rhoJ_p L / J_t; infinite for no
    tip inertia, whose roots are (2k - 1) pi / 2), as lambda sin - ratio cos = 0, one per interval
    ((k-1) pi, (k-1) pi + pi/2): each the double nearest the root."""
    return tuple(to_float(lam) for lam in _precise_torsion_roots(n, float(ratio)))


def torsion_shapes(family: str, length: float, n: int, polar_inertia: float = 1.0,
                   tip_inertia: float = 0.0) -> TorsionShapes:
    if family == "polynomial":
        return TorsionShapes("polynomial", length, n)
    if family == "clamped_free" or tip_inertia == 0.0:
        ratio = math.inf
    elif family == "clamped_mass":
        ratio = float(polar_inertia * length / tip_inertia)
        if math.isnan(ratio):
            raise ValueError("the torsion tip ratio is not a number")
    else:
        raise ValueError(f"unknown shape family {family!r}")
    modes = _precise_torsion(n, ratio)
    return TorsionShapes(family, length, n, tuple(to_float(lam) for lam, _ in modes),
                         tuple(to_float(c) for _, c in modes), ratio)


def exact_torsion_frequencies(n, length, GJ, polar_inertia, tip_inertia):
    """w_k = (lambda_k / L) sqrt(GJ / rhoJ_p) of the shaft with a tip inertia (rad/s)."""
    ratio = polar_inertia * length / tip_inertia if tip_inertia > 0 else np.inf
    return np.array(torsion_roots(n, ratio)) / length * np.sqrt(GJ / polar_inertia)


@dataclass(frozen=True)
class SpatialBeamIntegrals:
    """The constants of a spatial beam's energy (rhoA weights every bending integral, rhoJ_p the
    torsion ones): s_y = int psi_y, sx_y = int x psi_y (and z), M_yy = int psi_y psi_y^T, M_zz,
    M_yz = int psi_y psi_z^T, the tip values and slopes; torsion j_t = int rhoJ_p chi, M_tt,
    polar = rhoJ_p L, chi(L); stiffness blocks K_y, K_z, K_t; foreshortening's integrals over the
    products z_p = b_i b_j of bending coordinates (_foreshortening_integrals)."""
    length: float
    mass: float
    ny: int
    nz: int
    nt: int
    S1: float
    J0: float
    s_y: np.ndarray
    s_z: np.ndarray
    sx_y: np.ndarray
    sx_z: np.ndarray
    M_yy: np.ndarray
    M_zz: np.ndarray
    M_yz: np.ndarray
    psi_y_tip: np.ndarray
    psi_z_tip: np.ndarray
    slope_y_tip: np.ndarray
    slope_z_tip: np.ndarray
    polar: float
    j_t: np.ndarray
    M_tt: np.ndarray
    chi_tip: np.ndarray
    K_y: np.ndarray
    K_z: np.ndarray
    K_t: np.ndarray
    foreshortening: bool
    pairs: tuple = ()
    G1: np.ndarray = None
    Gx: np.ndarray = None
    G_tip: np.ndarray = None
    G_tip_matrix: np.ndarray = None
    Q4: np.ndarray = None
    C_y: np.ndarray = None
    C_z: np.ndarray = None

    @property
    def n(self) -> int:
        return self.ny + self.nz + self.nt

    def stiffness(self) -> np.ndarray:
        """K_b = blockdiag(K_y, K_z, K_t)."""
        return _blockdiag(self.K_y, self.K_z, self.K_t)


def _blockdiag(*blocks):
    n = sum(b.shape[0] for b in blocks)
    out = np.zeros((n, n))
    k = 0
    for b in blocks:
        m = b.shape[0]
        out[k:k + m, k:k + m] = b
        k += m
    return out


def spatial_beam_integrals(shapes_y, shapes_z, shapes_t, mass, EI_y, EI_z, GJ, polar_inertia,
                           foreshortening) -> SpatialBeamIntegrals:
    """shapes_z / shapes_t are None for a beam without that family. In xi = x / L with
    psi(x) = f(xi): s = m int f, sx = m L int xi f, M = m int f f^T, K = EI / L^3 int f'' f''^T
    (GJ / L int f' f'^T for the twist), j_t = rhoJ_p L int chi, M_tt = rhoJ_p L int chi chi^T;
    closed forms in MP, each rounded once."""
    L = shapes_y.length
    Lm, m, rho_j = mpf(L), mpf(mass), mpf(polar_inertia)
    uy = unit_integrals_of(shapes_y)
    uz = unit_integrals_of(shapes_z) if shapes_z is not None else None
    ut = unit_integrals_of(shapes_t) if shapes_t is not None else None
    ny, nz, nt = shapes_y.n, shapes_z.n if uz else 0, shapes_t.n if ut else 0

    def empty(*shape):
        return np.zeros(shape)

    out = dict(
        length=L, mass=mass, ny=ny, nz=nz, nt=nt, S1=mass * L / 2.0, J0=mass * L * L / 3.0,
        s_y=scaled(uy.s, m), s_z=scaled(uz.s, m) if uz else empty(0),
        sx_y=scaled(uy.sx, m * Lm), sx_z=scaled(uz.sx, m * Lm) if uz else empty(0),
        M_yy=without_quadrature_noise(scaled(uy.gram, m)),
        M_zz=without_quadrature_noise(scaled(uz.gram, m)) if uz else empty(0, 0),
        M_yz=scaled(cross_gram_of(shapes_y, shapes_z), m) if uz else empty(ny, 0),
        psi_y_tip=scaled(uy.tip, 1), psi_z_tip=scaled(uz.tip, 1) if uz else empty(0),
        slope_y_tip=scaled(uy.slope, 1 / Lm), slope_z_tip=scaled(uz.slope, 1 / Lm) if uz else empty(0),
        polar=(polar_inertia * L if nt else 0.0),
        j_t=scaled(ut.s, rho_j * Lm) if ut else empty(0),
        M_tt=without_quadrature_noise(scaled(ut.gram, rho_j * Lm)) if ut else empty(0, 0),
        chi_tip=scaled(ut.tip, 1) if ut else empty(0),
        K_y=without_quadrature_noise(scaled(uy.gram2, mpf(EI_y) / Lm**3)),
        K_z=without_quadrature_noise(scaled(uz.gram2, mpf(EI_z) / Lm**3)) if uz else empty(0, 0),
        K_t=(without_quadrature_noise(scaled(slope_gram_of(shapes_t), mpf(GJ) / Lm)) if ut
             else empty(0, 0)),
        foreshortening=bool(foreshortening))
    if foreshortening:
        out.update(_foreshortening_integrals(shapes_y, shapes_z, mass))
    return SpatialBeamIntegrals(**out)


def bending_pairs(ny, nz) -> tuple:
    """The pairs (i, j), i <= j, of bending coordinates within one family: v'^2 + w'^2 has no
    v' w' term, so u_f is a form in these products z_p = b_i b_j alone."""
    out = [(i, j) for i in range(ny) for j in range(i, ny)]
    return tuple(out + [(ny + i, ny + j) for i in range(nz) for j in range(i, nz)])


# a hyperbolic mode's basis v_m(xi) = e^(s_m xi - sigma_m): e^(-lam xi), e^(lam (xi - 1)),
# e^(i lam xi), e^(-i lam xi); the rates s_m / lam and the offsets sigma_m / lam
_RATES = ((-1, 0), (1, 0), (0, 1), (0, -1))
_OFFSETS = (0, 1, 0, 0)


def _v_basis(lam, coefficients):
    """[(alpha_m, s_m, sigma_m)]: f'(xi) = sum_m alpha_m v_m(xi) for f of (a, b, c, d) (MP)."""
    a, b, c, d = coefficients
    i = MP.mpc(0, 1)
    coef = (a, b, (c - i * d) / 2, (c + i * d) / 2)
    out = []
    for k, ((re, im), off) in enumerate(zip(_RATES, _OFFSETS)):
        s = MP.mpc(re * lam, im * lam)
        out.append((coef[k] * s, s, off * lam))
    return out


def _v_values(basis):
    """The v_m at the nodes as (real, imaginary) double arrays, from (em, ep, cos, sin)."""
    em, ep, cos, sin = basis
    zero = np.zeros_like(em)
    return ((em, zero), (ep, zero), (cos, sin), (cos, -sin))


def _slope_antiderivative(shapes, i, j, nodes) -> np.ndarray:
    """Ghat_ij(xi) = int_0^xi f_i' f_j' at the nodes. Hyperbolic: the sum over the basis pairs
    alpha_m alpha_n int_0^xi v_m v_n = K_mn (v_m v_n (xi) - e^(-sigma_m - sigma_n)) with
    K_mn = alpha_m alpha_n / (s_m + s_n) (the pair times xi where s_m + s_n = 0): K, the xi
    term and the constant in MP, rounded once; the products of the v's at the nodes in IEEE
    doubles. Polynomial: (i+2)(j+2) xi^(i+j+3) / (i+j+3)."""
    xi = nodes.xi
    if shapes.family == "polynomial":
        term = poly_product(poly_derivative(shapes.polys()[i]), poly_derivative(shapes.polys()[j]))
        total = np.zeros_like(xi)
        for (p, _), c in sorted(term.items(), key=lambda t: t[0][0]):
            total = total + to_float(c / (p + 1)) * power(xi, p + 1)
        return total
    from .shapes import _precise_modes
    modes = _precise_modes(shapes.n, shapes.mu_t, shapes.j_t)
    bi, bj = _v_basis(*modes[i]), _v_basis(*modes[j])
    vi, vj = _v_values(nodes.basis[i]), _v_values(nodes.basis[j])
    total = np.zeros_like(xi)
    linear, constant = MP.mpf(0), MP.mpf(0)
    for m, (am, sm, om) in enumerate(bi):
        for n, (an, sn, on) in enumerate(bj):
            pair, rate, e0 = am * an, sm + sn, MP.exp(-(om + on))
            if rate == 0:
                linear += pair * e0
                continue
            K = pair / rate
            constant -= K * e0
            (xr, xim), (yr, yim) = vi[m], vj[n]
            wr, wi = xr * yr - xim * yim, xr * yim + xim * yr
            total = total + (to_float(K.real) * wr - to_float(K.imag) * wi)
    return total + to_float(MP.re(linear)) * xi + to_float(MP.re(constant))


def _foreshortening_integrals(shapes_y, shapes_z, mass):
    """With z_p = b_i b_j over bending_pairs and g_p(x) = G_ij(x) (twice off the diagonal),
    u_f(x) = -1/2 g(x)^T z: the integrals are G1 = int rhoA g, Gx = int rhoA x g, G_tip = g(L),
    Q4 = int rhoA g g^T, C_y = int rhoA g psi_y^T (and C_z), with G_tip_matrix = G(L).
    In xi, g_p = weight_p Ghat_ij(xi) / L: G(L) = int_0^1 f' f'^T / L in MP, the rest by the
    Gauss-Legendre rule on [0, 1] (math.fsum of IEEE products)."""
    L = shapes_y.length
    ny, nz = shapes_y.n, shapes_z.n if shapes_z is not None else 0
    pairs = bending_pairs(ny, nz)
    rows = np.array([i for i, _ in pairs], dtype=int)
    cols = np.array([j for _, j in pairs], dtype=int)
    weight = np.where(rows == cols, 1.0, 2.0)
    families = [(shapes_y, 0)] + ([(shapes_z, ny)] if nz else [])
    nodes = {start: shapes.nodes(QUADRATURE_POINTS) for shapes, start in families}
    xi, w = nodes[0].xi, nodes[0].w
    h = np.empty((len(pairs), xi.size))
    for p, (i, j) in enumerate(pairs):
        shapes, start = families[0] if i < ny else families[1]
        h[p] = _slope_antiderivative(shapes, i - start, j - start, nodes[start])
    G_tip_matrix = np.zeros((ny + nz, ny + nz))
    for shapes, start in families:
        k = slice(start, start + shapes.n)
        G_tip_matrix[k, k] = rounded_matrix([[v / mpf(L) for v in row] for row in slope_gram_of(shapes)])
    wx = w * xi

    def integral(*factors):
        prod = factors[0]
        for f in factors[1:]:
            prod = prod * f
        return math.fsum(prod.tolist())

    P = len(pairs)
    Q4 = np.empty((P, P))
    for p in range(P):
        for q in range(p, P):
            Q4[p, q] = Q4[q, p] = mass * weight[p] * weight[q] / (L * L) * integral(w, h[p], h[q])

    def coupling(shapes, start):
        if shapes is None:
            return np.zeros((P, 0))
        values = nodes[start].values
        return np.array([[mass * weight[p] / L * integral(w, h[p], values[k])
                          for k in range(shapes.n)] for p in range(P)]).reshape(P, shapes.n)

    return dict(
        pairs=pairs,
        G1=np.array([mass * weight[p] / L * integral(w, h[p]) for p in range(P)]),
        Gx=np.array([mass * weight[p] * integral(wx, h[p]) for p in range(P)]),
        G_tip=weight * G_tip_matrix[rows, cols], G_tip_matrix=G_tip_matrix, Q4=Q4,
        C_y=coupling(shapes_y, 0), C_z=coupling(shapes_z, ny) if nz else np.zeros((P, 0)))


def planar_foreshortening(shapes_y, mass) -> dict:
    """The foreshortening integrals of a planar beam (bending along y alone), as the fields of
    shapes.BeamIntegrals: the spatial beam's with no z family, so that the planar model of a
    beam is the spatial model's restricted to its plane."""
    out = _foreshortening_integrals(shapes_y, None, mass)
    del out["C_z"]
    return dict(out, foreshortening=True)


def family_damping(bi: SpatialBeamIntegrals, zeta: float) -> np.ndarray:
    """D_b = blockdiag over the families of M Phi diag(2 zeta w) Phi^T M, each family damped as an
    isolated clamped beam (docs/physics.md)."""
    return _blockdiag(*(modal_damping(M, K, zeta) if M.shape[0] else np.zeros((0, 0))
                        for M, K in ((bi.M_yy, bi.K_y), (bi.M_zz, bi.K_z), (bi.M_tt, bi.K_t))))
