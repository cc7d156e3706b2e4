"""How far the arm linearised at rest is from passive, from the joint torques to the mu-tip rate
(Theorem 1's condition, eq. 18): the tuning's report and the verification both ask it."""
from __future__ import annotations

import numpy as np

PASSIVE_ZERO = 1e-9            # |deficit| below this (relative to the peak gain) counts as 0


def frequency_grid(M, K, D, nj, points=400, per_peak=201):
    """Log-spaced from a twentieth of the lowest to twenty times the highest elastic frequency of
    the joints-free arm, refined across each lightly damped peak (+-10 half-power widths)."""
    from scipy.linalg import eig
    w2, modes = eig(K, M)
    order = np.argsort(w2.real)
    w2, modes = w2.real[order][nj:], modes[:, order][:, nj:]
    w = np.sqrt(np.clip(w2, 1e-300, None))
    zeta = np.array([max(float(v.real @ D @ v.real) / (2 * wk * float(v.real @ M @ v.real)), 1e-4)
                     for v, wk in zip(modes.T, w)])
    grid = [np.logspace(np.log10(w.min() / 20), np.log10(w.max() * 20), points)]
    for wk, zk in zip(w, zeta):
        grid.append(wk * (1 + np.linspace(-10 * zk, 10 * zk, per_peak)))
    return np.unique(np.concatenate(grid)), w


def passivity_deficit_at(model, theta, mu) -> float:
    """min over frequency of the least eigenvalue of G(jw) + G(jw)^H, divided by the peak gain of
    G over the same grid, for the map tauhat -> rhodot_mu linearised at q = (theta, 0):
    G(s) = s C (M s^2 + D s + K)^-1 B J^T with C = [J_theta, mu J_e] (task rows); 0 where passive."""
    num = model.numeric()
    nj = model.nj
    rows = list(model.task.rows)
    q = np.concatenate([theta, np.zeros(model.ne)])
    M, K, D = num.mass_matrix(q), model.K, model.D
    Jt, Je = num.jacobians(q)
    Jt, Je = Jt[rows], Je[rows]
    B = np.vstack([Jt.T, np.zeros((model.ne, len(rows)))])
    C = np.hstack([Jt, mu * Je])
    grid, _ = frequency_grid(M, K, D, nj)
    least, peak = np.inf, 0.0
    for w in grid:
        G = 1j * w * C @ np.linalg.solve(K - w * w * M + 1j * w * D, B)
        least = min(least, float(np.linalg.eigvalsh(G + G.conj().T).min()))
        peak = max(peak, float(np.linalg.norm(G, 2)))
    value = least / peak
    return 0.0 if value > -PASSIVE_ZERO else value
