"""The payload-dominated model of the paper's section 3 (eqs. 6-10) and Theorem 1's storage
(eqs. 17-19), as CasADi expressions of the state, for verification.

With J = J_t(theta, 0) (task rows, square) and tauhat = J^-T tau:
  eq. 6:  M_tt(theta) thetadd + C_t thetad = tau   (1/2 rhod^T M_rr rhod = 1/2 thd^T M_tt thd),
  eq. 8:  Mhat_ee q_edd + (C_e + D_ee) q_ed + K_ee q_e = -J_e^T tauhat,
          Mhat_ee = M_ee - M_te^T M_tt^-1 M_te at (theta, 0) (eq. 9), C_e = 1/2 dMhat_ee/dt,
storage S_mu = 1/2 thd^T M_tt thd + 1/2 (1 - mu) [q_ed^T Mhat_ee q_ed + q_e^T K_ee q_e] (eq. 17)
and supply rhodot_mu^T tauhat with rhodot_mu = J thd - (1 - mu) J_e q_ed (eq. 14), so that
dS/dt = rhodot_mu^T tauhat - (1 - mu) q_ed^T D_ee q_ed (eq. 18).
Planar or spatial alike: a spatial arm's J are the task rows of its six (v; omega). No gravity,
as in the paper's eqs. 6-8 (flexarm verify balances gravity's energy on the full model).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca


@dataclass(frozen=True)
class PayloadDominated:
    x: ca.SX          # (theta, q_e, thetadot, q_edot)
    tau: ca.SX        # joint torques
    mu: ca.SX         # the mu of the mu-tip output
    xdot: ca.SX       # the model's state derivative
    terms: ca.SX      # (S_mu, supply rhodot_mu^T tauhat, dissipation (1 - mu) q_ed^T D q_ed)


def payload_dominated(model, sx=None):
    """The expressions of the module docstring, or None where they do not exist: a rigid arm,
    or a task Jacobian that is not square. `sx`: the model's CasADi expressions to build on
    (default model.sx; model.sx_runtime makes them functions of the runtime values too)."""
    nj, ne, n = model.nj, model.ne, model.n
    rows = list(model.task.rows)
    if ne == 0 or len(rows) != nj:
        return None
    sx = model.sx if sx is None else sx
    x = ca.SX.sym("x", 2 * n)
    mu = ca.SX.sym("mu", 1)
    tau = sx.tau
    theta, qe, thd, qed = x[:nj], x[nj:n], x[n:n + nj], x[n + nj:]
    straight = ca.vertcat(theta, ca.SX.zeros(ne, 1))   # dense: substitute needs matching sparsity
    rigid_rates = ca.vertcat(thd, ca.SX.zeros(ne, 1))
    M = ca.substitute(sx.M, sx.q, straight)
    Mtt, Mte, Mee = M[:nj, :nj], M[:nj, nj:], M[nj:, nj:]
    Mhat = Mee - Mte.T @ ca.solve(Mtt, Mte)
    J = ca.substitute(sx.J_theta, sx.q, straight)[rows, :]
    Je = ca.substitute(sx.J_e, sx.q, straight)[rows, :]
    tauhat = ca.solve(J.T, tau)
    bias = ca.substitute(ca.substitute(sx.h, sx.q, straight), sx.qd, rigid_rates)[:nj]
    Ce = 0.5 * ca.jtimes(Mhat, theta, thd)
    Kee, Dee = sx.K[nj:, nj:], sx.D[nj:, nj:]
    thdd = ca.solve(Mtt, tau - bias)
    qedd = ca.solve(Mhat, -Je.T @ tauhat - (Ce + Dee) @ qed - Kee @ qe)
    storage = 0.5 * ca.dot(thd, Mtt @ thd) + 0.5 * (1 - mu) * (ca.dot(qed, Mhat @ qed) + ca.dot(qe, Kee @ qe))
    rhodot_mu = J @ thd - (1 - mu) * (Je @ qed)
    supply = ca.dot(rhodot_mu, tauhat)
    dissipation = (1 - mu) * ca.dot(qed, Dee @ qed)
    return PayloadDominated(x, tau, mu, ca.vertcat(thd, qed, thdd, qedd),
                            ca.vertcat(storage, supply, dissipation))
