"""A spatial beam's shape functions and modal integrals (docs/physics.md, spatial arms).

Families of coordinates, in q's order: bending along y (`flexible`), bending along z
(`bending_z`), twist about x (`torsion`). Bending shapes are shapes.mode_shapes; torsion shapes:
* polynomial:   chi_k = (x/L)^k,
* clamped_free: chi_k = sqrt(2) sin((2k-1) pi x / 2L), the clamped-free shaft's modes,
* clamped_mass: chi_k = c_k sin(b_k x), b_k L tan(b_k L) = rhoJ_p L / J_t, the shaft clamped at
  its root with a rigid inertia J_t at its tip (Rao, Mechanical Vibrations, torsion of a shaft
  carrying a disc), normalised so that the integral of chi_k^2 over [0, L] is L.
The integrals are those spatial.beam_kinetic_energy needs, by Gauss-Legendre quadrature; with
foreshortening, u_f(x) = -1/2 b^T G(x) b with G(x) = int_0^x blockdiag(psi_y' psi_y'^T,
psi_z' psi_z'^T), evaluated by a Gauss rule on [0, x] at every node.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from .shapes import QUADRATURE_POINTS, _quadrature, modal_damping, without_quadrature_noise

FORESHORTENING_POINTS = 80   # the inner rule of G(x): the slopes are smooth, 80 is exact to 1e-15


@dataclass(frozen=True)
class TorsionShapes:
    """chi_k(x) = coefficients[k] sin(b_k x) (b_k = lambdas[k] / L), or (x/L)^k (polynomial)."""
    family: str
    length: float
    n: int
    lambdas: tuple = ()
    coefficients: tuple = ()

    def evaluate(self, x, derivative: int = 0) -> np.ndarray:
        x = np.atleast_1d(np.asarray(x, dtype=float))
        L = self.length
        out = np.empty((self.n, x.size))
        if self.family == "polynomial":
            for k in range(self.n):
                power = k + 1
                coef = np.prod(np.arange(power, power - derivative, -1)) if derivative else 1.0
                out[k] = 0.0 if power < derivative else coef * x ** (power - derivative) / L ** power
            return out
        for k, (lam, c) in enumerate(zip(self.lambdas, self.coefficients)):
            b = lam / L
            phase = [np.sin, np.cos, lambda y: -np.sin(y), lambda y: -np.cos(y)][derivative % 4]
            out[k] = c * b ** derivative * phase(b * x)
        return out


def torsion_roots(n: int, ratio: float) -> tuple:
    """The first n roots of lambda tan(lambda) = ratio (ratio = rhoJ_p L / J_t; infinite for no
    tip inertia, whose roots are (2k - 1) pi / 2), as lambda sin - ratio cos = 0, one per interval
    ((k-1) pi, (k-1) pi + pi/2)."""
    if not np.isfinite(ratio):
        return tuple((2 * k - 1) * np.pi / 2 for k in range(1, n + 1))
    f = lambda lam: lam * np.sin(lam) - ratio * np.cos(lam)   # noqa: E731
    return tuple(brentq(f, (k - 1) * np.pi + (1e-300 if k == 1 else 0.0), (k - 1) * np.pi + np.pi / 2,
                        xtol=1e-15, rtol=4 * np.finfo(float).eps, maxiter=200)
                 for k in range(1, n + 1))


def torsion_shapes(family: str, length: float, n: int, polar_inertia: float = 1.0,
                   tip_inertia: float = 0.0) -> TorsionShapes:
    if family == "polynomial":
        return TorsionShapes("polynomial", length, n)
    if family == "clamped_free" or tip_inertia == 0.0:
        lambdas = torsion_roots(n, np.inf)
    elif family == "clamped_mass":
        lambdas = torsion_roots(n, polar_inertia * length / tip_inertia)
    else:
        raise ValueError(f"unknown shape family {family!r}")
    coefficients = []
    for lam in lambdas:
        mean_square = 0.5 - np.sin(2 * lam) / (4 * lam)      # (1/L) int_0^L sin^2(b x) dx
        coefficients.append(float(np.sqrt(1.0 / mean_square)))
    return TorsionShapes(family, length, n, tuple(lambdas), tuple(coefficients))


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

    def family_mass(self) -> tuple:
        """The isolated beam's mass matrices per family: (M_yy, M_zz, M_tt)."""
        return self.M_yy, self.M_zz, self.M_tt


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
    """shapes_z / shapes_t are None for a beam without that family."""
    L = shapes_y.length
    rho_a = mass / L
    x, w = _quadrature(L, QUADRATURE_POINTS)
    empty = np.zeros((0, x.size))
    psi_y = shapes_y.evaluate(x)
    psi_z = shapes_z.evaluate(x) if shapes_z is not None else empty
    chi = shapes_t.evaluate(x) if shapes_t is not None else empty
    ny, nz, nt = psi_y.shape[0], psi_z.shape[0], chi.shape[0]

    def gram(a, b, weight):
        return weight * (a * w) @ b.T

    def tip(shapes, derivative=0, size=0):
        return shapes.evaluate([L], derivative)[:, 0] if shapes is not None else np.zeros(size)

    K_y = without_quadrature_noise(gram(shapes_y.evaluate(x, 2), shapes_y.evaluate(x, 2), EI_y))
    K_z = (without_quadrature_noise(gram(shapes_z.evaluate(x, 2), shapes_z.evaluate(x, 2), EI_z))
           if nz else np.zeros((0, 0)))
    K_t = (without_quadrature_noise(gram(shapes_t.evaluate(x, 1), shapes_t.evaluate(x, 1), GJ))
           if nt else np.zeros((0, 0)))
    out = dict(
        length=L, mass=mass, ny=ny, nz=nz, nt=nt, S1=mass * L / 2.0, J0=mass * L * L / 3.0,
        s_y=rho_a * psi_y @ w, s_z=rho_a * psi_z @ w,
        sx_y=rho_a * psi_y @ (w * x), sx_z=rho_a * psi_z @ (w * x),
        M_yy=without_quadrature_noise(gram(psi_y, psi_y, rho_a)),
        M_zz=without_quadrature_noise(gram(psi_z, psi_z, rho_a)) if nz else np.zeros((0, 0)),
        M_yz=gram(psi_y, psi_z, rho_a),
        psi_y_tip=tip(shapes_y), psi_z_tip=tip(shapes_z),
        slope_y_tip=tip(shapes_y, 1), slope_z_tip=tip(shapes_z, 1),
        polar=(polar_inertia * L if nt else 0.0),
        j_t=(polar_inertia * chi @ w if nt else np.zeros(0)),
        M_tt=(without_quadrature_noise(gram(chi, chi, polar_inertia)) if nt else np.zeros((0, 0))),
        chi_tip=tip(shapes_t), K_y=K_y, K_z=K_z, K_t=K_t, foreshortening=bool(foreshortening))
    if foreshortening:
        out.update(_foreshortening_integrals(shapes_y, shapes_z, x, w, rho_a, psi_y, psi_z))
    return SpatialBeamIntegrals(**out)


def _slopes(shapes_y, shapes_z, x):
    """The bending slopes (psi_y', psi_z') stacked: (ny + nz) x len(x)."""
    rows = [shapes_y.evaluate(x, 1)]
    if shapes_z is not None:
        rows.append(shapes_z.evaluate(x, 1))
    return np.vstack(rows)


def _block_mask(ny, nz):
    """G couples a family's slopes with its own only: v'^2 + w'^2 has no v' w' term."""
    mask = np.zeros((ny + nz, ny + nz))
    mask[:ny, :ny] = 1.0
    mask[ny:, ny:] = 1.0
    return mask


def bending_pairs(ny, nz) -> tuple:
    """The pairs (i, j), i <= j, of bending coordinates within one family: v'^2 + w'^2 has no
    v' w' term, so u_f is a form in these products z_p = b_i b_j alone."""
    out = [(i, j) for i in range(ny) for j in range(i, ny)]
    return tuple(out + [(ny + i, ny + j) for i in range(nz) for j in range(i, nz)])


def _foreshortening_integrals(shapes_y, shapes_z, x, w, rho_a, psi_y, psi_z):
    """With z_p = b_i b_j over bending_pairs and g_p(x) = G_ij(x) (twice off the diagonal),
    u_f(x) = -1/2 g(x)^T z: the integrals are G1 = int rhoA g, Gx = int rhoA x g, G_tip = g(L),
    Q4 = int rhoA g g^T, C_y = int rhoA g psi_y^T (and C_z), with G_tip_matrix = G(L)."""
    ny, nz = psi_y.shape[0], psi_z.shape[0]
    pairs = bending_pairs(ny, nz)
    rows = np.array([i for i, _ in pairs])
    cols = np.array([j for _, j in pairs])
    weight = np.where(rows == cols, 1.0, 2.0)
    t, tw = np.polynomial.legendre.leggauss(FORESHORTENING_POINTS)
    g = np.empty((len(pairs), x.size))
    for k, xk in enumerate(x):                      # G(x_k) by a Gauss rule on [0, x_k]
        xs, ws = 0.5 * xk * (t + 1.0), 0.5 * xk * tw
        d = _slopes(shapes_y, shapes_z, xs)
        g[:, k] = weight * ((d[rows] * d[cols]) @ ws)
    d = _slopes(shapes_y, shapes_z, x)
    G_tip_matrix = _block_mask(ny, nz) * ((d * w) @ d.T)
    wr = rho_a * w
    return dict(
        pairs=pairs, G1=g @ wr, Gx=g @ (wr * x), G_tip=weight * G_tip_matrix[rows, cols],
        G_tip_matrix=G_tip_matrix, Q4=(g * wr) @ g.T, C_y=(g * wr) @ psi_y.T,
        C_z=(g * wr) @ psi_z.T if nz else np.zeros((len(pairs), 0)))


def family_damping(bi: SpatialBeamIntegrals, zeta: float) -> np.ndarray:
    """D_b = blockdiag over the families of M Phi diag(2 zeta w) Phi^T M, each family damped as an
    isolated clamped beam (docs/physics.md)."""
    return _blockdiag(*(modal_damping(M, K, zeta) if M.shape[0] else np.zeros((0, 0))
                        for M, K in ((bi.M_yy, bi.K_y), (bi.M_zz, bi.K_z), (bi.M_tt, bi.K_t))))
