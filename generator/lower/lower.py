"""Stage 3: `lower(model) -> KernelSet`. Builds every emitted function as a CasADi SX graph from the
model's expressions, eliminates common subexpressions over all outputs of a function at once,
reads CasADi's instruction list back as a language-neutral kernel and folds its constants across
sums (affine.py) where that saves operations.

Speed choices (issue: fastest emitted code): the bias h and C_theta(theta, thetadot) v are formed
by automatic differentiation of M v products, never from Christoffel symbols; M is computed on its
upper triangle and mirrored; forward dynamics solves with an unrolled, square-root-free LDL^T of
the known size; structural zeros (the zero blocks of K, D, J_e ...) cost nothing.
"""
from __future__ import annotations

import dataclasses

import casadi as ca

from ..model import formulation as fm
from ..model.sx import inverse_dynamics
from ..model.lumping import rigid_links
from .affine import fold_affine
from .kernels import Arg, Kernel, KernelSet, count_arithmetic
from .sensing import gauge_positions
from .task import task_rows

_UNARY = {ca.OP_NEG: "neg", ca.OP_SQ: "sq", ca.OP_TWICE: "twice", ca.OP_SQRT: "sqrt",
          ca.OP_SIN: "sin", ca.OP_COS: "cos", ca.OP_TAN: "tan", ca.OP_EXP: "exp",
          ca.OP_LOG: "log", ca.OP_FABS: "fabs", ca.OP_INV: "inv", ca.OP_ASSIGN: "assign",
          ca.OP_ATAN: "atan", ca.OP_ASIN: "asin", ca.OP_ACOS: "acos", ca.OP_SINH: "sinh",
          ca.OP_COSH: "cosh", ca.OP_TANH: "tanh"}
_BINARY = {ca.OP_ADD: "add", ca.OP_SUB: "sub", ca.OP_MUL: "mul", ca.OP_DIV: "div",
           ca.OP_POW: "pow", ca.OP_CONSTPOW: "pow", ca.OP_ATAN2: "atan2", ca.OP_FMIN: "fmin",
           ca.OP_FMAX: "fmax"}


def kernel_from_sx(name, doc, inputs, outputs, public=True, fold=True) -> Kernel:
    """inputs: [(Arg, SX symbol column)], outputs: [(Arg, SX expression of Arg's shape)]. With
    `fold`, constants are folded across sums (affine.py) if that saves operations."""
    exprs = []
    for arg, expr in outputs:
        expr = ca.SX(expr)
        if expr.shape != (arg.rows, arg.cols):
            expr = ca.reshape(expr, arg.rows, arg.cols)
        exprs.append(ca.triu(expr) if arg.symmetric else expr)
    exprs = ca.cse(exprs)
    f = ca.Function(name, [sym for _, sym in inputs], exprs)
    triplets = [f.sparsity_out(k).get_triplet() for k in range(len(exprs))]
    ops = []
    for k in range(f.n_instructions()):
        code = f.instruction_id(k)
        ins, outs = f.instruction_input(k), f.instruction_output(k)
        if code == ca.OP_INPUT:
            ops.append(("input", outs[0], ins[0], ins[1]))
        elif code == ca.OP_OUTPUT:
            o, nz = outs
            arg = outputs[o][0]
            r, c = triplets[o][0][nz], triplets[o][1][nz]
            ops.append(("output", o, r * arg.cols + c, ins[0]))
            if arg.symmetric and r != c:
                ops.append(("output", o, c * arg.cols + r, ins[0]))
        elif code == ca.OP_CONST:
            ops.append(("const", outs[0], float(f.instruction_constant(k))))
        elif code in _UNARY:
            ops.append(("unary", outs[0], _UNARY[code], ins[0]))
        elif code in _BINARY:
            ops.append(("binary", outs[0], _BINARY[code], ins[0], ins[1]))
        else:
            raise NotImplementedError(f"{name}: CasADi operation {code} has no emitter")
    zero_fill = []
    for (arg, _), e in zip(outputs, exprs):
        stored = e.nnz() if not arg.symmetric else 2 * e.nnz() - sum(
            1 for r, c in zip(*e.sparsity().get_triplet()) if r == c)
        zero_fill.append(stored < arg.size)
    ops, n_slots = tuple(ops), f.sz_w()
    if fold:
        folded, folded_slots = fold_affine(ops)
        if count_arithmetic(folded) < count_arithmetic(ops):
            ops, n_slots = folded, folded_slots
    used = {op[2] for op in ops if op[0] == "input"}
    unused = tuple(arg.name for i, (arg, _) in enumerate(inputs) if i not in used)
    return Kernel(name, doc, tuple(a for a, _ in inputs), tuple(a for a, _ in outputs), ops,
                  n_slots, tuple(zero_fill), unused, public)


def ldl_solve(M, b):
    """x = M^-1 b by an unrolled root-free Cholesky M = L D L^T of the upper triangle of M.
    Returns (x, pivots D): M is positive definite iff every pivot is > 0."""
    n = M.shape[0]
    L = [[None] * n for _ in range(n)]
    D, Dinv = [None] * n, [None] * n
    for j in range(n):
        d = M[j, j]
        for k in range(j):
            d = d - L[j][k] * L[j][k] * D[k]
        D[j], Dinv[j] = d, 1.0 / d
        for i in range(j + 1, n):
            s = M[j, i]   # upper triangle: M[j, i] = M[i, j]
            for k in range(j):
                s = s - L[i][k] * L[j][k] * D[k]
            L[i][j] = s * Dinv[j]
    z = [None] * n
    for i in range(n):
        z[i] = b[i]
        for k in range(i):
            z[i] = z[i] - L[i][k] * z[k]
    x = [None] * n
    for i in reversed(range(n)):
        x[i] = z[i] * Dinv[i]
        for k in range(i + 1, n):
            x[i] = x[i] - L[k][i] * x[k]
    return ca.vertcat(*x), ca.vertcat(*D)


def payload_dominated_kernels(model, Q, QD, TAU, tau):
    """The payload-dominated model of eqs. 6-10 in joint coordinates, for Theorem 1. With
    J = J_t(theta, 0) (task rows, square) and tauhat = J^-T tau:
      eq. 6:  M_tt(theta) thetadd + C_t thetad = tau   (1/2 rhod^T M_rr rhod = 1/2 thd^T M_tt thd),
      eq. 8:  Mhat_ee q_edd + (C_e + D_ee) q_ed + K_ee q_e = -J_e^T tauhat,
              Mhat_ee = M_ee - M_te^T M_tt^-1 M_te at (theta, 0) (eq. 9), C_e = 1/2 dMhat_ee/dt,
    storage S_mu = 1/2 thd^T M_tt thd + 1/2 (1 - mu) [q_ed^T Mhat_ee q_ed + q_e^T K_ee q_e]
    (eq. 17) and supply rhodot_mu^T tauhat with rhodot_mu = J thd - (1 - mu) J_e q_ed (eq. 14), so
    that dS/dt = rhodot_mu^T tauhat - (1 - mu) q_ed^T D_ee q_ed (eq. 18). Emitted only where the
    task Jacobian is square."""
    nj, ne, n = model.nj, model.ne, model.n
    rows = list(task_rows(nj))
    if ne == 0 or len(rows) != nj:
        return []
    sx = model.sx
    x = ca.SX.sym("x", 2 * n)
    mu = ca.SX.sym("mu", 1)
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
    Kee, Dee = ca.DM(model.K[nj:, nj:]), ca.DM(model.D[nj:, nj:])
    thdd = ca.solve(Mtt, tau - bias)
    qedd = ca.solve(Mhat, -Je.T @ tauhat - (Ce + Dee) @ qed - Kee @ qe)
    storage = 0.5 * ca.dot(thd, Mtt @ thd) + 0.5 * (1 - mu) * (ca.dot(qed, Mhat @ qed) + ca.dot(qe, Kee @ qe))
    rhodot_mu = J @ thd - (1 - mu) * (Je @ qed)
    supply = ca.dot(rhodot_mu, tauhat)
    dissipation = (1 - mu) * ca.dot(qed, Dee @ qed)
    X = Arg("x", 2 * n, dims=("2*NQ",), doc="(theta, q_e, thetadot, q_edot)")
    MU = Arg("mu", 1, dims=("1",), doc="mu of the mu-tip output")
    return [
        ("payload_dominated_dynamics", "payload-dominated model, eqs. 6 and 8-9: xdot(x, tau)",
         [(X, x), (TAU, tau)], [(Arg("xdot", 2 * n, dims=("2*NQ",)), ca.vertcat(thd, qed, thdd, qedd))]),
        ("payload_dominated_storage", "Theorem 1: storage S_mu (eq. 17), supply rhodot_mu^T tauhat "
         "and dissipation (1 - mu) q_ed^T D q_ed (eq. 18)", [(X, x), (TAU, tau), (MU, mu)],
         [(Arg("terms", 3, dims=("3",)), ca.vertcat(storage, supply, dissipation))]),
    ]


def lower(model, progress=None, fold=True) -> KernelSet:
    """progress(done, total, name), if given, is called as each kernel is lowered; `fold=False`
    keeps CasADi's operations as they are (for comparison)."""
    sx = model.sx
    n, nj, ne = model.n, model.nj, model.ne
    npar = len(model.parameter_names)
    q, qd, theta, thetadot, v, a = sx.q, sx.qd, sx.theta, sx.thetadot, sx.v, sx.a
    Q = Arg("q", n, dims=("NQ",), doc="generalized coordinates (theta, q_e)")
    QD = Arg("qd", n, dims=("NQ",), doc="generalized rates")
    TH = Arg("theta", nj, dims=("NJ",), doc="joint angles")
    THD = Arg("thetadot", nj, dims=("NJ",), doc="joint rates")
    V = Arg("v", nj, dims=("NJ",), doc="velocity-like argument")
    A = Arg("a", nj, dims=("NJ",), doc="acceleration-like argument")
    tau = ca.SX.sym("tau", nj)
    TAU = Arg("tau", nj, dims=("NJ",), doc="joint torques")

    rhs = -sx.h - ca.DM(model.D) @ qd - ca.DM(model.K) @ q - sx.g
    rhs = rhs + ca.vertcat(tau, ca.SX(ne, 1))
    qdd, pivots = ldl_solve(sx.M, rhs)

    # the rigid robot with its known parameters, for the fixed-gain feedforward
    rigid_elements = model.rigid_elements(list(model.parameter_values))
    rigid = fm.chain_kinematics(fm.CasadiOps, rigid_elements, theta, nj, model.ee_offset)
    T_rigid = fm.kinetic_energy(fm.CasadiOps, rigid_elements, theta, thetadot)
    tau_rigid = inverse_dynamics(T_rigid, theta, thetadot, v, a)
    F_r = fm.rigid_forward_kinematics(fm.CasadiOps, rigid)
    J_r = rigid.ee_jacobian
    Jdot_r = ca.jtimes(J_r, theta, thetadot)

    # the end-effector pose from each beam's measured tip deflection and slope (strain gauges)
    nb = len(model.beam_names)
    tips = ca.SX.sym("tips", 2 * nb)
    elements, k = [], 0
    for el in model.elements():
        if isinstance(el, fm.BeamElement):
            bi = dataclasses.replace(el.integrals, psi_tip=[1.0, 0.0], slope_tip=[0.0, 1.0])
            el = fm.BeamElement(bi, (nj + 2 * k, nj + 2 * k + 1))
            k += 1
        elements.append(el)
    tip_kin = fm.chain_kinematics(fm.CasadiOps, elements, ca.vertcat(theta, tips), nj + 2 * nb,
                                  model.ee_offset)

    specs = [
        ("mass_matrix", "mass matrix M(q)", [(Q, q)], [(Arg("M", n, n, symmetric=True, dims=("NQ", "NQ")), sx.M)]),
        ("bias", "bias h = C(q, qd) qd", [(Q, q), (QD, qd)], [(Arg("h", n, dims=("NQ",)), sx.h)]),
        ("coriolis", "Coriolis matrix C(q, qd) (Christoffel; Mdot - 2C skew)", [(Q, q), (QD, qd)],
          [(Arg("C", n, n, dims=("NQ", "NQ")), sx.C)]),
        ("gravity", "gravity vector g(q)", [(Q, q)], [(Arg("g", n, dims=("NQ",)), sx.g)]),
        ("stiffness", "stiffness matrix K", [], [(Arg("K", n, n, dims=("NQ", "NQ")), ca.DM(model.K))]),
        ("damping", "structural damping matrix D", [], [(Arg("D", n, n, dims=("NQ", "NQ")), ca.DM(model.D))]),
        ("tip_pose", "end-effector pose rho = (x, y, phi)", [(Q, q)], [(Arg("rho", 3, dims=("3",)), sx.rho)]),
        ("jacobians", "rigid and elastic Jacobians, rhodot = J_theta thetadot + J_e q_edot (eq. 3)",
          [(Q, q)], [(Arg("J_theta", 3, nj, dims=("3", "NJ")), sx.J_theta), (Arg("J_e", 3, ne, dims=("3", "NE")), sx.J_e)]),
        ("jacobian_dot_theta", "time derivative of J_theta(q) along qd", [(Q, q), (QD, qd)],
          [(Arg("Jdot_theta", 3, nj, dims=("3", "NJ")), sx.Jdot_theta)]),
        ("rigid_regressor", "rigid regressor: Y alpha = M_tt(theta) a + C_t(theta, thetadot) v",
          [(TH, theta), (THD, thetadot), (V, v), (A, a)], [(Arg("Y", nj, npar, dims=("NJ", "NP")), sx.Y)]),
        ("rigid_inverse_dynamics", "M_tt(theta) a + C_t(theta, thetadot) v of the rigid robot",
          [(TH, theta), (THD, thetadot), (V, v), (A, a)], [(Arg("tau", nj, dims=("NJ",)), tau_rigid)]),
        ("rigid_tip_pose", "rigid forward kinematics F_r(theta)", [(TH, theta)],
          [(Arg("rho", 3, dims=("3",)), F_r)]),
        ("rigid_jacobian", "rigid Jacobian J_theta(theta, 0)", [(TH, theta)],
          [(Arg("J", 3, nj, dims=("3", "NJ")), J_r)]),
        ("rigid_jacobian_dot", "d/dt J_theta(theta, 0) along thetadot", [(TH, theta), (THD, thetadot)],
          [(Arg("Jdot", 3, nj, dims=("3", "NJ")), Jdot_r)]),
        ("tip_pose_from_beam_tips", "end-effector pose from the joint angles and each beam's tip "
          "deflection and slope (u_L, u'_L)", [(TH, theta), (Arg("tips", 2 * nb, dims=("2*NB",)), tips)],
          [(Arg("rho", 3, dims=("3",)), fm.rigid_forward_kinematics(fm.CasadiOps, tip_kin))]),
        ("forward_dynamics_kernel", "qdd and the LDL^T pivots of M", [(Q, q), (QD, qd), (TAU, tau)],
          [(Arg("qdd", n, dims=("NQ",)), qdd), (Arg("pivots", n, dims=("NQ",)), pivots)], False),
    ]
    specs += payload_dominated_kernels(model, Q, QD, TAU, tau)
    kernels = []
    for i, spec in enumerate(specs):
        if progress:
            progress(i, len(specs), spec[0])
        kernels.append(kernel_from_sx(*spec, fold=fold))
    if progress:
        progress(len(specs), len(specs), "")
    base_reach, links = rigid_links(model.spec)
    constants = {
        "base_reach": tuple(base_reach),
        "link_reaches": tuple(tuple(link.reach) for link in links),
        "ee_offset": tuple(model.ee_offset),
        "K": model.K.tolist(),
        "D": model.D.tolist(),
        "beam_lengths": tuple(b.length for b in model.spec.beams),
        # psi_k''(x_i) at each beam's gauges (k x modes), for simulated strain gauges
        "gauge_psi2": {b.name: model.shapes[b.name].evaluate(gauge_positions(b.length), 2).T.tolist()
                       for b in model.spec.beams},
        "beam_coords": {b.name: list(model.beam_coords[b.name]) for b in model.spec.beams},
    }
    macros = [(f"Q_{j.upper()}", i) for i, j in enumerate(model.joint_names)]
    for beam in model.spec.beams:
        for m_, idx in enumerate(model.beam_coords[beam.name]):
            macros.append((f"MODE_{beam.name.upper()}_{m_ + 1}", idx))
    return KernelSet(name=model.name, spec_source=model.spec.source, spec_sha256=model.spec.sha256,
                     nq=n, nj=nj, ne=ne, np=npar, coordinate_macros=tuple(macros),
                     parameter_names=tuple(model.parameter_names),
                     parameter_values=tuple(float(x) for x in model.parameter_values),
                     joint_names=tuple(model.joint_names), beam_names=tuple(model.beam_names),
                     kernels=tuple(kernels), constants=constants)
