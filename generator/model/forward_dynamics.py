"""Forward dynamics, qdd = M(q)^-1 (tau - h - D qd - K q - g), by two routes over CasADi SX:

* `mass_matrix`: M by AD of T (sx.py) or by composite inertias (composite_inertia.py), whichever
  lowers to fewer operations, then an unrolled root-free LDL^T of the whole n x n matrix: O(n^2)
  for M and O(n^3) for the factorisation.
* `articulated`: the articulated-body recursion (Featherstone's ABA; for flexible links the
  innovations factorisation of Rodriguez and Jain) over the chain's elements: O(n).

The articulated route treats each element (joint, rigid body, beam) as a node with its own rates
x_b (a joint's rate, a beam's modal rates, none for a rigid body). The node's frame moves with
V_b (planar (v_x, v_y, omega), spatial (v, w), each in the node's own axes) and hands its tip
frame on with

    V_{b+1} = A_b(q_b) V_b + B_b(q_b) xd_b,     T_b = 1/2 [V_b; xd_b]^T M_b(q_b) [V_b; xd_b],

A_b, B_b and M_b read off the very expressions the kinetic energy is built of
(formulation.element_step, spatial.element_step) by differentiating them: T = sum T_b exactly,
so M = sum J_b^T M_b J_b and the recursion solves the same M as the mass-matrix route. The
velocity-product, gravity, stiffness and damping forces are those of the mass-matrix route (h and
g by AD of T and V_g, each O(n), or by newton_euler.py's recursion, whichever the bias kernel
takes); the recursion replaces only M and its factorisation:

    tip to base:  D_b = E_b + B^T IA B,  U_b = B^T IA A + G_b^T,  u_b = f_b - B^T pA,
                  IA <- I_b + A^T IA A - U_b^T D_b^-1 U_b,   pA <- A^T pA + U_b^T D_b^-1 u_b
    base to tip:  xdd_b = D_b^-1 (u_b - U_b a),   a <- A a + B xdd_b         (a = 0 at the base)

with M_b = [[I_b, G_b], [G_b^T, E_b]] and (IA, pA) the articulated inertia and force of
everything beyond the node's tip. It is the block LDL^T factorisation of M with the tip's
coordinates eliminated first, its blocks D_b: M is positive definite iff every D_b is, so the
pivots of the D_b's LDL^T stand in for those of M.
"""
from __future__ import annotations

import casadi as ca

from . import formulation as fm
from . import spatial as sp_fm

ROUTES = ("articulated", "mass_matrix")


def ldl_factor(M):
    """(L, D, Dinv) of an unrolled root-free Cholesky M = L D L^T read from M's upper triangle."""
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
    return L, D, Dinv


def ldl_substitute(L, Dinv, b):
    """x = (L D L^T)^-1 b for one right-hand side b (a sequence of n scalars)."""
    n = len(Dinv)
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
    return x


def ldl_solve(M, b):
    """(x, pivots D): x = M^-1 b; M is positive definite iff every pivot is > 0."""
    L, D, Dinv = ldl_factor(M)
    return ca.vertcat(*ldl_substitute(L, Dinv, b)), ca.vertcat(*D)


def generalized_forces(sx, nj, ne, hg=None):
    """tau - h - D qd - K q - g: what M(q) qdd equals; hg: h + g's expression (default sx.h +
    sx.g, AD of T and V_g; or newton_euler's, the same vector)."""
    rhs = -(sx.h + sx.g if hg is None else hg) - sx.D @ sx.qd - sx.K @ sx.q
    return rhs + ca.vertcat(sx.tau, ca.SX(ne, 1))


def mass_matrix_route(sx, nj, ne, M=None, hg=None):
    """(qdd, pivots of M's LDL^T); M: the mass matrix's expression (default sx.M, AD of T; or
    composite_inertia's, the same matrix); hg: as generalized_forces'."""
    return ldl_solve(sx.M if M is None else M, generalized_forces(sx, nj, ne, hg))


def articulated_route(sx, nj, ne, planar, hg=None):
    """(qdd, pivots of the D_b's LDL^T, in q's order): the recursion of the module docstring;
    hg: as generalized_forces'."""
    f = generalized_forces(sx, nj, ne, hg)
    nodes = [_node(el, sx.q, planar) for el in sx.elements]
    d = 3 if planar else 6
    IA, pA = ca.SX(d, d), ca.SX(d, 1)
    solved = []
    for node in reversed(nodes):
        A, B, Mb, coords = node
        m = len(coords)
        I = Mb[:d, :d]
        IA_A = ca.mtimes(IA, A)
        inertia = I + ca.mtimes(A.T, IA_A)
        force = ca.mtimes(A.T, pA)
        if m:
            G, E = Mb[:d, d:], Mb[d:, d:]
            Dm = _symmetric(E + ca.mtimes(B.T, ca.mtimes(IA, B)))
            U = ca.mtimes(B.T, IA_A) + G.T
            u = ca.vertcat(*[f[c] for c in coords]) - ca.mtimes(B.T, pA)
            L, piv, Dinv = ldl_factor(Dm)
            Y = ca.horzcat(*[ca.vertcat(*ldl_substitute(L, Dinv, [U[i, k] for i in range(m)]))
                             for k in range(d)])
            y = ca.vertcat(*ldl_substitute(L, Dinv, [u[i] for i in range(m)]))
            inertia = inertia - ca.mtimes(U.T, Y)
            force = force + ca.mtimes(U.T, y)
            solved.append((coords, Y, y, piv))
        else:
            solved.append(None)
        IA, pA = _symmetric(inertia), force
    return _forward_pass(nodes, list(reversed(solved)), d, nj + ne)


def _forward_pass(nodes, solved, d, n):
    """Base to tip: each node's accelerations from its frame's, then its tip frame's."""
    qdd, pivots = [None] * n, [None] * n
    a = ca.SX(d, 1)
    for (A, B, _, coords), block in zip(nodes, solved):
        if block is not None:
            _, Y, y, piv = block
            xdd = y - ca.mtimes(Y, a)
            for k, c in enumerate(coords):
                qdd[c], pivots[c] = xdd[k], piv[k]
            a = ca.mtimes(A, a) + ca.mtimes(B, xdd)
        else:
            a = ca.mtimes(A, a)
    return ca.vertcat(*qdd), ca.vertcat(*pivots)


def _symmetric(S):
    """S with its lower triangle the mirror of its upper one (one expression per pair)."""
    n = S.shape[0]
    out = ca.SX(n, n)
    for i in range(n):
        for j in range(i, n):
            if S.has_nz(i, j):
                out[i, j] = S[i, j]
                if i != j:
                    out[j, i] = S[i, j]
    return out


def _coordinates(el) -> tuple:
    """The indices in q of an element's own rates (none for a rigid body)."""
    if isinstance(el, (fm.JointElement, sp_fm.SpatialJoint)):
        return (el.index,)
    return tuple(getattr(el, "coords", ()))


def _node(el, q, planar):
    """(A, B, M_b, coords) of one element (module docstring), as SX in q."""
    coords = _coordinates(el)
    d = 3 if planar else 6
    V, xd = ca.SX.sym("V", d), ca.SX.sym("xd", len(coords))
    qd = ca.SX(q.numel(), 1)
    for k, c in enumerate(coords):
        qd[c] = xd[k]
    if planar:
        terms, out = fm.element_step(fm.CasadiOps, el, q, qd, (V[0], V[1], V[2]))
        out = ca.vertcat(*out)
    else:
        terms, (v, w) = sp_fm.element_step(fm.CasadiOps, el, q, qd,
                                           ([V[i] for i in range(3)], [V[i] for i in range(3, 6)]))
        out = ca.vertcat(*v, *w)
    T = sum(terms[1:], terms[0])
    w_b = ca.vertcat(V, xd)
    Mb = ca.hessian(T, w_b)[0] if not _is_zero(T) else ca.SX(d + len(coords), d + len(coords))
    A, B = ca.jacobian(out, V), ca.jacobian(out, xd)
    for name, expr in (("M_b", Mb), ("A_b", A), ("B_b", B)):
        if ca.depends_on(expr, w_b):
            raise AssertionError(f"{name} of {type(el).__name__} depends on the velocities: "
                                 "its kinetic energy is not quadratic or its map not linear")
    return A, B, Mb, coords


def _is_zero(x):
    return isinstance(x, (int, float)) and x == 0 or (isinstance(x, ca.SX) and x.is_zero())
