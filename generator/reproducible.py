"""Arithmetic whose result is the same on every machine (docs/commands/generate.md: the same
bytes on every machine).

The numbers flexarm writes into the emitted code must not depend on the machine that generates
it, yet numpy hands matrix products, norms and dot products to the BLAS (OpenBLAS picks its
kernels by CPU: FMA or not, another summation order), LAPACK's eigen- and singular value
routines and solvers go through the same kernels, and numpy's float64 exp, sin and cos have
SIMD code paths by CPU. The rules here, used wherever a value reaches the emitted code:
* a value is computed in mpmath (pure Python integer arithmetic, a dependency of sympy) at
  PRECISION bits, well beyond double, and rounded once to double at the end (`to_float`);
* a sum over many doubles is `math.fsum` (exactly rounded) of products each rounded once, the
  elementwise products and sums of numpy arrays being IEEE operations that every machine rounds
  alike (no BLAS, no numpy reduction, no libm function);
* Gauss-Legendre nodes come from a fixed Newton iteration in those operations (`gauss_legendre`)
  started from mpmath's cosines, not from numpy's leggauss (LAPACK's eigenvalues).
The mpmath context is private (MP): sympy's and the user's global precision are left alone.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from mpmath.ctx_mp import MPContext

PRECISION = 113            # bits: IEEE quad; the product of two doubles is exact in it
MP = MPContext()
MP.prec = PRECISION


def mpf(x):
    """A double (or an mpmath number) as an mpmath number, exactly."""
    return x if isinstance(x, (MP.mpf, MP.mpc)) else MP.mpf(float(x))


def to_float(x) -> float:
    """The nearest double (the real part of a complex value)."""
    if isinstance(x, MP.mpc):
        x = x.real
    return float(x)


def _finite(A, what):
    A = np.asarray(A, dtype=float)
    if not np.all(np.isfinite(A)):
        raise np.linalg.LinAlgError(f"{what}: the matrix holds values that are not finite")
    return A


def matrix(A):
    """A numpy matrix (2-D) or vector (1-D, a column) as an MP matrix."""
    A = np.asarray(A, dtype=float)
    if A.ndim == 1:
        A = A[:, None]
    return MP.matrix([[MP.mpf(float(v)) for v in row] for row in A])


def to_array(M, rows=None, cols=None) -> np.ndarray:
    """An MP matrix as a numpy array of doubles, each entry rounded once."""
    rows = M.rows if rows is None else rows
    cols = M.cols if cols is None else cols
    return np.array([[to_float(M[i, j]) for j in range(cols)] for i in range(rows)], dtype=float)


def matmul(*factors) -> np.ndarray:
    """The product of numpy matrices (2-D; a 1-D factor is a column), in MP, rounded once."""
    out = matrix(factors[0])
    for f in factors[1:]:
        out = out * matrix(f)
    return to_array(out)


def rpy_matrix(rpy) -> np.ndarray:
    """URDF's R = Rz(yaw) Ry(pitch) Rx(roll), written out and rounded once."""
    r, p, y = (mpf(v) for v in rpy)
    cr, sr = MP.cos(r), MP.sin(r)
    cp, sp = MP.cos(p), MP.sin(p)
    cy, sy = MP.cos(y), MP.sin(y)
    R = MP.matrix([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                   [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                   [-sp, cp * sr, cp * cr]])
    return to_array(R)


def _cholesky(M, what):
    try:
        return MP.cholesky(M)
    except (ValueError, ZeroDivisionError):
        raise np.linalg.LinAlgError(f"{what}: the mass matrix is not positive definite") from None


def _as_matrix(A, what):
    return A if isinstance(A, MP.matrix) else matrix(_finite(A, what))


def _reduced(K, M, what):
    """(L, A) with M = L L^T and A = L^-1 K L^-T, the symmetric form of K phi = lam M phi."""
    L = _cholesky(_as_matrix(M, what), what)
    Li = MP.inverse(L)
    A = Li * _as_matrix(K, what) * Li.T
    n = A.rows
    for i in range(n):              # symmetric to the last bit: eigsy reads one triangle
        for j in range(i + 1, n):
            A[i, j] = A[j, i] = (A[i, j] + A[j, i]) / 2
    return L, A


def generalized_eigenvalues(K, M, what="eigenvalues") -> np.ndarray:
    """The eigenvalues of K phi = lam M phi (K symmetric, M symmetric positive definite; numpy
    arrays or MP matrices), ascending; in MP (Cholesky, then mpmath's symmetric QL), each
    rounded once."""
    if (K.rows if isinstance(K, MP.matrix) else np.asarray(K).size) == 0:
        return np.zeros(0)
    _, A = _reduced(K, M, what)
    E = MP.eigsy(A, eigvals_only=True)
    return np.array(sorted(to_float(E[i]) for i in range(A.rows)))


@lru_cache(maxsize=512)
def _modal_damping(M: tuple, K: tuple, zeta: float) -> tuple:
    n = math.isqrt(len(M))
    L, A = _reduced(np.array(K).reshape(n, n), np.array(M).reshape(n, n), "modal damping")
    E, Q = MP.eigsy(A)
    LQ = L * Q
    scale = 2 * mpf(zeta)
    D = MP.matrix(n, n)
    for i in range(n):
        for j in range(i, n):
            D[i, j] = D[j, i] = scale * MP.fsum(LQ[i, k] * LQ[j, k] * MP.sqrt(max(E[k], 0))
                                                for k in range(n))
    return tuple(to_array(D).ravel())


def modal_damping(M, K, zeta: float) -> np.ndarray:
    """M Phi diag(2 zeta w_k) Phi^T M of K Phi = M Phi diag(w^2), Phi^T M Phi = I: with
    M = L L^T and L^-1 K L^-T = Q diag(w^2) Q^T, it is 2 zeta (L Q) diag(w) (L Q)^T, in MP and
    rounded once (memoised: a payload variant's beams repeat it)."""
    M, K = np.asarray(M, dtype=float), np.asarray(K, dtype=float)
    n = M.shape[0]
    if n == 0:
        return np.zeros((0, 0))
    return np.array(_modal_damping(tuple(M.ravel()), tuple(K.ravel()), float(zeta))).reshape(n, n)


def pinv(A, rcond: float = 1e-15) -> np.ndarray:
    """numpy.linalg.pinv's pseudo-inverse (singular values up to rcond times the largest
    dropped), from mpmath's SVD, rounded once."""
    A = _finite(A, "pseudo-inverse")
    m, n = A.shape
    if A.size == 0:
        return np.zeros((n, m))
    if m < n:                       # mpmath's SVD takes rows >= columns
        return pinv(A.T, rcond).T
    U, S, V = MP.svd_r(matrix(A))
    top = max((S[k] for k in range(n)), default=0)
    out = MP.matrix(n, m)
    for k in range(n):
        if S[k] > rcond * top and S[k] > 0:
            inv = 1 / S[k]
            for i in range(n):
                for j in range(m):
                    out[i, j] += V[k, i] * inv * U[j, k]
    return to_array(out)


NEWTON_STEPS = 8      # from the asymptotic start, 3 reach double precision; the rest settle it


@lru_cache(maxsize=16)
def gauss_legendre(n: int):
    """The n-point Gauss-Legendre rule on [-1, 1] (nodes ascending, weights): Newton's method on
    the three-term recurrence of P_n, NEWTON_STEPS steps from Tricomi's cos(pi (k - 1/4) /
    (n + 1/2)) (mpmath's), in elementwise IEEE operations alone; accurate to a few units in the
    last place, like numpy's leggauss, and the same on every machine."""
    half = n // 2
    x = np.array([to_float(MP.cos(MP.pi * (k - MP.mpf(1) / 4) / (n + MP.mpf(1) / 2)))
                  for k in range(1, half + 1)])

    def legendre(x):
        p0, p1 = np.ones_like(x), x.copy()
        for j in range(2, n + 1):
            p0, p1 = p1, ((2.0 * j - 1.0) * x * p1 - (j - 1.0) * p0) / j
        # P_n and P_n'; 1 - x^2 as (1 - x)(1 + x), exact near the ends where it is small
        return p1, n * (p0 - x * p1) / ((1.0 - x) * (1.0 + x))

    for _ in range(NEWTON_STEPS):
        p, dp = legendre(x)
        x = x - p / dp
    _, dp = legendre(x)
    w = 2.0 / ((1.0 - x) * (1.0 + x) * dp * dp)
    nodes, weights = [-x, x[::-1]], [w, w[::-1]]
    if n % 2:                      # the middle node 0: P_n'(0) from the recurrence at 0
        _, d0 = legendre(np.zeros(1))
        nodes.insert(1, np.zeros(1))
        weights.insert(1, 2.0 / (d0 * d0))
    return np.concatenate(nodes), np.concatenate(weights)
