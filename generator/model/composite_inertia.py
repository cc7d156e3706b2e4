"""M(q) by composite inertias over the articulated-body recursion's nodes (forward_dynamics.py):
the composite rigid-body algorithm carried over to nodes with several rates.

Each node b (a joint, a rigid body, a beam) has its frame's twist V_b, its own rates xd_b, and

    V_{b+1} = A_b V_b + B_b xd_b,     T_b = 1/2 [V_b; xd_b]^T [[I_b, G_b], [G_b^T, E_b]] [V_b; xd_b]

(forward_dynamics._node). T = sum T_b exactly, so M = sum_b J_b^T M_b J_b. With
Phi_{c,b} = A_{c-1} ... A_b (Phi_{b,b} = 1) and IC_b = sum_{c >= b} Phi_{c,b}^T I_c Phi_{c,b}, the
composite inertia of everything from node b outwards in b's frame, collecting the coefficients of
xd_k^T xd_j (k <= j) in T gives

    IC_b   = I_b + A_b^T IC_{b+1} A_b
    M_jj   = E_j + B_j^T IC_{j+1} B_j
    F_j    = A_j^T IC_{j+1} B_j + G_j                 (the force on node j's frame per unit xd_j)
    M_kj   = B_k^T Phi_{j,k+1}^T F_j   (k < j):       F <- A_i^T F from node j inwards,

O(n) inertias and O(n^2) force transforms. Every I_b is a rigid body's inertia (mass m, first
moment h, rotational inertia J about the frame's origin: a beam's is that of its deformed shape,
its twist's polar inertia in J) and every A_b a rigid motion of the frame (turned by E_b, moved
by r_b), so IC_b stays a rigid body's ten numbers (six in a plane) and A_b^T IC A_b is the
parallel-axis shift, never a 6 x 6 product.

A joint turns its frame about an arbitrary axis. In a spatial chain each joint's frames are
turned and moved along the axis to Denavit-Hartenberg frames (z along the axis, x along the
common normal to the next joint's axis), where the joint is a turn about z and the constant
motion between two joints is a turn about x and a move in the x-z plane: the transforms that
cost the most (the O(n^2) force transforms) are then four-element products. A frame next to a
beam stays the beam's own. Frames are changed by constant (numeric) motions only: the algebra
is the same, the model unchanged (to rounding of the constants).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from . import formulation as fm
from . import spatial as sp_fm
from .forward_dynamics import _node

# the mass matrix's routes: AD of the kinetic energy (sx.py), or this module's composite inertias
ROUTES = ("energy", "composite")

# a constant of a changed frame within this of 0 or +-1 is that number: rounding of our own
# numpy products, not geometry (a URDF's 4.9e-12 stays)
SNAP = 1e-14


# -- scalars: Python floats where a value is a number (so that zeros and ones cost nothing) ------

def _num(x):
    """x as a float if it is a number (a constant SX included), else the SX."""
    if isinstance(x, (int, float, np.floating, np.integer)):
        return float(x)
    x = ca.SX(x)
    if x.is_constant():
        return float(ca.DM(x))
    return x


def _is(x, value):
    return isinstance(x, float) and x == value


def _mul(a, b):
    if _is(a, 0.0) or _is(b, 0.0):
        return 0.0
    if _is(a, 1.0):
        return b
    if _is(b, 1.0):
        return a
    if _is(a, -1.0):
        return -b
    if _is(b, -1.0):
        return -a
    return a * b


def _add(a, b):
    if _is(a, 0.0):
        return b
    if _is(b, 0.0):
        return a
    return a + b


def _sub(a, b):
    if _is(b, 0.0):
        return a
    if _is(a, 0.0):
        return -b
    return a - b


def _sum(terms):
    out = 0.0
    for t in terms:
        out = _add(out, t)
    return out


def _dot(a, b):
    return _sum(_mul(x, y) for x, y in zip(a, b))


def _matvec(E, v):
    return [_dot(row, v) for row in E]


def _cross(a, b):
    return [_sub(_mul(a[1], b[2]), _mul(a[2], b[1])), _sub(_mul(a[2], b[0]), _mul(a[0], b[2])),
            _sub(_mul(a[0], b[1]), _mul(a[1], b[0]))]


# -- the chain: each node's inertia, motion and rates in the algorithm's terms --------------------

@dataclass
class Node:
    """One node with the frames it sits between: I (m, h, J) in its frame, the motion (E, r) to its
    tip frame (r the tip's origin and E its axes, in the node's frame), and its rates: q indices,
    B's columns (twists in the tip frame), the rates' block E_b and G_b's columns (forces in the
    node's frame). Planar: h and r have two entries, J is a number, E is (cos, sin) or None."""
    m: object
    h: list
    J: object
    E: object
    r: list
    coords: tuple = ()
    B: list = ()
    Erate: object = None
    G: list = ()
    kind: str = "rigid"      # "joint", "rigid" (E and r numbers), "beam"
    axis: tuple = ()         # a joint's unit axis
    angle: object = None     # a joint's coordinate (SX)
    turn: tuple = None       # (k, i, j, c, s): E is a turn about axis k (_axis_turn)


def _transform(el, q, planar):
    """(E, r) of the element's tip frame in its own (the motion its A_b is, forward_dynamics._node):
    the same expressions formulation.element_step and spatial.element_step propagate with."""
    ops = fm.CasadiOps
    if planar:
        if isinstance(el, fm.JointElement):
            return (ops.cos(q[el.index]), ops.sin(q[el.index])), [0.0, 0.0]
        if isinstance(el, fm.RigidElement):
            return None, [float(x) for x in el.attach]
        bi = el.integrals
        qb = [q[c] for c in el.coords]
        u_tip = sum(float(a) * b for a, b in zip(bi.psi_tip, qb))
        slope = sum(float(a) * b for a, b in zip(bi.slope_tip, qb))
        return (ops.cos(slope), ops.sin(slope)), [bi.length + fm.axial_tip(bi, qb), u_tip]
    if isinstance(el, sp_fm.SpatialJoint):
        return sp_fm.axis_rotation(ops, el.axis, q[el.index]), [0.0, 0.0, 0.0]
    if isinstance(el, sp_fm.SpatialRigid):
        return [list(row) for row in el.rotation], [float(x) for x in el.offset]
    st = sp_fm._BeamState(el.integrals, [q[c] for c in el.coords], None)
    r, E, _ = st.tip(ops)
    return E, r


def _motion_matrix(E, r, planar):
    """A_b of the motion (E, r): planar [[R^T, R^T (-r_y, r_x)], [0, 1]], spatial
    [[E^T, -E^T [r]x], [0, E^T]] (V_{b+1} = A_b V_b, formulation.element_step's propagation)."""
    if planar:
        c, s = (1.0, 0.0) if E is None else E
        Rt = ca.vertcat(ca.horzcat(c, s), ca.horzcat(-s, c))
        return ca.vertcat(ca.horzcat(Rt, Rt @ ca.vertcat(-r[1], r[0])), ca.horzcat(0, 0, 1))
    Et = ca.vertcat(*[ca.horzcat(*[E[j][i] for j in range(3)]) for i in range(3)])
    skew = ca.vertcat(ca.horzcat(0, -r[2], r[1]), ca.horzcat(r[2], 0, -r[0]),
                      ca.horzcat(-r[1], r[0], 0))
    return ca.vertcat(ca.horzcat(Et, -Et @ skew), ca.horzcat(ca.SX(3, 3), Et))


def _check_motion(A, E, r, q, planar):
    """The motion (E, r) read off the element is its A_b (forward_dynamics._node), at a seeded
    random q: a guard against the two drifting apart."""
    difference = ca.Function("motion", [q], [A - _motion_matrix(E, r, planar)])
    at = np.random.default_rng(1).uniform(-1.0, 1.0, q.numel())
    worst = float(np.abs(np.array(difference(at))).max())
    if worst > 1e-12:
        raise AssertionError(f"composite inertias: an element's tip motion is not its A_b ({worst:.1e})")


def _nodes(sx, planar):
    """The chain's nodes (Node), read off forward_dynamics._node's M_b and B_b."""
    d = 3 if planar else 6
    out = []
    for el in sx.elements:
        A, B, Mb, coords = _node(el, sx.q, planar)
        E, r = _transform(el, sx.q, planar)
        _check_motion(A, E, r, sx.q, planar)
        E = None if E is None else ((_num(E[0]), _num(E[1])) if planar else
                                    [[_num(x) for x in row] for row in E])
        r = [_num(x) for x in r]
        at = lambda i, j: _num(Mb[i, j]) if Mb.has_nz(i, j) else 0.0   # noqa: E731
        if planar:   # [[m, 0, -cy], [0, m, cx], [-cy, cx, I]]
            m, h, J = at(0, 0), [at(1, 2), _num(-at(0, 2))], at(2, 2)
        else:        # [[m 1, -[h]x], [[h]x, J]]
            m, h = at(0, 0), [at(1, 5), at(2, 3), at(0, 4)]
            J = [[at(3 + i, 3 + j) for j in range(3)] for i in range(3)]
        nb = len(coords)
        cols = [[_num(B[i, k]) if B.has_nz(i, k) else 0.0 for i in range(d)] for k in range(nb)]
        G = [[at(i, d + k) for i in range(d)] for k in range(nb)]
        Erate = [[at(d + i, d + j) for j in range(nb)] for i in range(nb)]
        kind = ("joint" if isinstance(el, (fm.JointElement, sp_fm.SpatialJoint)) else
                "beam" if coords else "rigid")
        out.append(Node(m, h, J, E, r, coords, cols, Erate, G, kind,
                        tuple(float(a) for a in getattr(el, "axis", ())),
                        sx.q[coords[0]] if kind == "joint" else None))
    return out


# -- rigid-body algebra, planar and spatial ------------------------------------------------------

def _axis_turn(E):
    """(k, i, j, c, s) if the numeric E is a turn about the coordinate axis k (E_ii = E_jj = c,
    E_ji = -E_ij = s, (i, j, k) cyclic), else None: Denavit-Hartenberg frames make every
    constant rotation between joints one."""
    if E is None or not all(isinstance(x, float) for row in E for x in row):
        return None
    for k, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):
        if E[k][k] == 1.0 and all(E[k][x] == 0.0 and E[x][k] == 0.0 for x in (i, j)) and \
                abs(E[j][j] - E[i][i]) < 1e-15 and abs(E[i][j] + E[j][i]) < 1e-15:
            return k, i, j, E[i][i], E[j][i]
    return None


def _rotate_symmetric(E, J, turn=None):
    """E J E^T (J symmetric 3 x 3): a turn about an axis by its 2 x 2 block's half-angle-free
    form (J'_ii = c^2 J_ii + s^2 J_jj - 2 c s J_ij, J'_jj = J_ii + J_jj - J'_ii, J'_ij =
    c s (J_ii - J_jj) + (c^2 - s^2) J_ij), any other rotation by the two products."""
    if E is None:
        return J
    turn = turn or _axis_turn(E)
    if turn is None:
        EJ = [[_dot(E[i], [J[k][j] for k in range(3)]) for j in range(3)] for i in range(3)]
        out = [[None] * 3 for _ in range(3)]
        for i in range(3):
            for j in range(i, 3):
                out[i][j] = out[j][i] = _dot(EJ[i], E[j])
        return out
    k, i, j, c, s = turn
    cc, ss, cs = _mul(c, c), _mul(s, s), _mul(c, s)
    out = [[None] * 3 for _ in range(3)]
    out[k][k] = J[k][k]
    out[i][i] = _sub(_add(_mul(cc, J[i][i]), _mul(ss, J[j][j])), _mul(_mul(2.0, cs), J[i][j]))
    out[j][j] = _sub(_add(J[i][i], J[j][j]), out[i][i])
    out[i][j] = out[j][i] = _add(_mul(cs, _sub(J[i][i], J[j][j])), _mul(_sub(cc, ss), J[i][j]))
    out[i][k] = out[k][i] = _sub(_mul(c, J[i][k]), _mul(s, J[j][k]))
    out[j][k] = out[k][j] = _add(_mul(s, J[i][k]), _mul(c, J[j][k]))
    return out


class _Planar:
    """Twists (v_x, v_y, w), forces (f_x, f_y, n), inertias (m, (c_x, c_y), I)."""

    @staticmethod
    def rotate(E, v):
        if E is None:
            return list(v)
        c, s = E
        return [_sub(_mul(c, v[0]), _mul(s, v[1])), _add(_mul(s, v[0]), _mul(c, v[1]))]

    @classmethod
    def force_to_parent(cls, f, E, r):
        """A^T f: the force f on the tip frame as one on the node's frame."""
        fx, fy = cls.rotate(E, f[:2])
        return [fx, fy, _add(f[2], _sub(_mul(r[0], fy), _mul(r[1], fx)))]

    @classmethod
    def inertia_to_parent(cls, inertia, E, r, turn=None):
        """A^T IC A: the tip frame's composite inertia about the node's frame (turn: unused, a
        plane's rotations cost the same)."""
        m, h, J = inertia
        c = cls.rotate(E, h)
        J = _add(J, _add(_mul(m, _dot(r, r)) if not _is(m, 0.0) else 0.0, _mul(2.0, _dot(r, c))))
        return m, [_add(c[i], _mul(m, r[i])) for i in range(2)], J

    @staticmethod
    def times(inertia, v):
        """IC v: the momentum of the motion v."""
        m, (cx, cy), J = inertia
        return [_sub(_mul(m, v[0]), _mul(cy, v[2])), _add(_mul(m, v[1]), _mul(cx, v[2])),
                _add(_sub(_mul(cx, v[1]), _mul(cy, v[0])), _mul(J, v[2]))]

    @staticmethod
    def add(a, b):
        return (_add(a[0], b[0]), [_add(x, y) for x, y in zip(a[1], b[1])], _add(a[2], b[2]))


class _Spatial:
    """Twists (v, w), forces (f, n), inertias (m, h, J)."""

    @staticmethod
    def rotate(E, v):
        return _matvec(E, v) if E is not None else list(v)

    @classmethod
    def force_to_parent(cls, f, E, r):
        fe, ne = cls.rotate(E, f[:3]), cls.rotate(E, f[3:])
        return fe + [_add(a, b) for a, b in zip(ne, _cross(r, fe))]

    @classmethod
    def inertia_to_parent(cls, inertia, E, r, turn=None):
        """m, h = m r + c, J = E J' E^T + m (|r|^2 1 - r r^T) + 2 (r.c) 1 - r c^T - c r^T with
        c = E h' (spatial.merge_rigid's shift), its diagonal written 2 sum_{k != i} r_k c_k so
        that a move along an axis costs only the entries it changes."""
        m, h, J = inertia
        c = cls.rotate(E, h)
        J = _rotate_symmetric(E, J, turn)
        out = [[None] * 3 for _ in range(3)]
        for i in range(3):
            others = [k for k in range(3) if k != i]
            square = _sum(_mul(r[k], r[k]) for k in others)
            out[i][i] = _add(_add(J[i][i], _mul(m, square)),
                             _dot([_mul(2.0, r[k]) for k in others], [c[k] for k in others]))
            for j in range(i + 1, 3):
                value = _sub(J[i][j], _mul(m, _mul(r[i], r[j])))
                out[i][j] = out[j][i] = _sub(value, _add(_mul(r[i], c[j]), _mul(r[j], c[i])))
        return m, [_add(c[i], _mul(m, r[i])) for i in range(3)], out

    @staticmethod
    def times(inertia, v):
        m, h, J = inertia
        lin, ang = v[:3], v[3:]
        f = [_add(_mul(m, lin[i]), x) for i, x in enumerate(_cross(ang, h))]
        n = [_add(a, _dot(J[i], ang)) for i, a in enumerate(_cross(h, lin))]
        return f + n

    @staticmethod
    def add(a, b):
        return (_add(a[0], b[0]), [_add(x, y) for x, y in zip(a[1], b[1])],
                [[_add(x, y) for x, y in zip(ra, rb)] for ra, rb in zip(a[2], b[2])])


def _diagonal(M, node, S, F):
    """M's block of the node's own rates: E_b + S^T F (upper triangle, mirrored)."""
    for i, ci in enumerate(node.coords):
        for j in range(i, len(node.coords)):
            value = _add(node.Erate[i][j], _dot(S[i], F[j]))
            if not _is(value, 0.0):
                M[ci, node.coords[j]] = M[node.coords[j], ci] = value


def composite_inertia_mass_matrix(sx, nj, ne, planar):
    """M(q) (SX, n x n, symmetric) by the composite inertias of the module docstring, over the
    nodes of forward_dynamics._node: the same M as sx.M (AD of T), by another algebra."""
    alg = _Planar if planar else _Spatial
    nodes = _nodes(sx, planar) if planar else _aligned(_nodes(sx, planar), sx.P)
    n = nj + ne
    M = ca.SX(n, n)
    IC = None                      # the composite inertia beyond the current node (none: zero)
    forces = [None] * len(nodes)   # F_j of each node with rates, in its own frame
    for b in reversed(range(len(nodes))):
        node = nodes[b]
        if node.coords and node.kind != "joint":
            ICB = [alg.times(IC, col) if IC is not None else [0.0] * len(col) for col in node.B]
            forces[b] = [[_add(x, g) for x, g in zip(alg.force_to_parent(f, node.E, node.r), G)]
                         for f, G in zip(ICB, node.G)]
            _diagonal(M, node, node.B, ICB)
        own = (node.m, node.h, node.J)
        IC = own if IC is None else alg.add(own, alg.inertia_to_parent(IC, node.E, node.r, node.turn))
        if node.kind == "joint":
            # no inertia and no coupling of its own, and its axis the same in both its frames
            # (about z, through the origin): F = A^T IC_{b+1} B = IC_b S, M_bb = E_b + S^T IC_b S
            S = [0.0] * (2 if planar else 5) + [1.0]
            forces[b] = [alg.times(IC, S)]
            _diagonal(M, node, [S], forces[b])
    for j, node in enumerate(nodes):
        if forces[j] is None:
            continue
        F = forces[j]
        for i in reversed(range(j)):
            inner = nodes[i]
            if not any(x.coords for x in nodes[:i + 1]):
                break                  # no rates inboard: nothing more of this column
            for a, ci in enumerate(inner.coords):
                for k, cj in enumerate(node.coords):
                    value = _dot(inner.B[a], F[k])
                    if not _is(value, 0.0):
                        M[ci, cj] = M[cj, ci] = value
            F = [alg.force_to_parent(f, inner.E, inner.r) for f in F]
    return M


# -- Denavit-Hartenberg frames for the spatial chain's joints (module docstring) ----------------

def _snap(x):
    """A constant of our own products with its rounding to 0 or +-1 removed (SNAP)."""
    x = float(x)
    for value in (0.0, 1.0, -1.0):
        if abs(x - value) < SNAP:
            return value
    return x


def _snapped(E, r):
    return [[_snap(x) for x in row] for row in np.asarray(E)], [_snap(x) for x in r]


def _perpendicular(a):
    """A unit vector normal to the unit a: the frame's own x (or y) made normal to it, so that a
    joint about z keeps its frame."""
    for e in np.eye(3)[:2]:
        x = e - (e @ a) * a
        if np.linalg.norm(x) > 1e-6:
            return x / np.linalg.norm(x)
    raise AssertionError("unreachable: e_x and e_y are both parallel to a")


def _frame(a, x):
    """The axes [x, a x x, a] (columns) of a frame with z along a."""
    return np.column_stack([x, np.cross(a, x), a])


def _common_normal(a, x_in, t_in, E_C, r_C, a_k):
    """DH frames of two joint axes: the line (0, a) of a joint's frame and the line (r_C, E_C a_k)
    of the next joint's, in the first's frame. Returns (x, t1, t2): the common normal's direction
    x and its feet t1 a and r_C + t2 E_C a_k. Parallel axes keep the first foot at t_in, coincident
    ones also the direction x_in (then the joint between needs no offset and no extra turn)."""
    u = E_C @ a_k
    w = np.cross(a, u)
    if np.linalg.norm(w) > 1e-9:
        x = w / np.linalg.norm(w)
        t1, t2, lam = np.linalg.solve(np.column_stack([a, -u, x]), r_C)
        return (x if lam >= 0 else -x), t1, t2
    d = r_C - (r_C @ a) * a
    if np.linalg.norm(d) > 1e-12:
        x = d / np.linalg.norm(d)
    else:
        x = x_in
    foot = t_in * a + d
    return x, t_in, float((foot - r_C) @ u)


def _compose(E1, r1, E2, r2):
    """The motion (E1, r1) followed by (E2, r2) (the second in the first's tip frame)."""
    return E1 @ E2, r1 + E1 @ r2


def _constant(E, r):
    """A node of no inertia and no rates: a constant change of frame."""
    E, r = _snapped(E, r)
    return Node(0.0, [0.0] * 3, [[0.0] * 3 for _ in range(3)], E, r)


def _dh_frames(nodes):
    """{joint node index: ((Q_in, t_in), (Q_out, t_out))}: each joint's frames before and after
    it, z along its axis and the origin t a on it, as the module docstring says."""
    joints = [i for i, n in enumerate(nodes) if n.kind == "joint"]
    frames = {}
    for j in joints:
        a = np.asarray(nodes[j].axis)
        G_in = frames.get(j, (None,))[0]
        x_in, t_in = (G_in[0][:, 0], G_in[1]) if G_in else (_perpendicular(a), 0.0)
        k = next((i for i in range(j + 1, len(nodes)) if nodes[i].kind != "rigid"), None)
        G_out = None
        if k is not None and nodes[k].kind == "joint":
            E_C, r_C = np.eye(3), np.zeros(3)
            for node in nodes[j + 1:k]:
                E_C, r_C = _compose(E_C, r_C, np.asarray(node.E, float), np.asarray(node.r, float))
            a_k = np.asarray(nodes[k].axis)
            x, t1, t2 = _common_normal(a, x_in, t_in, E_C, r_C, a_k)
            G_out = (_frame(a, x), t1)
            frames[k] = ((E_C.T @ _frame(E_C @ a_k, x), t2), None)
        if G_in is None:
            G_in = G_out or (_frame(a, x_in), 0.0)
        frames[j] = (G_in, G_out or G_in)
    return frames


def _affine(x, P):
    """x, an expression of the runtime values P alone, as c0 + sum c_k P_k if it is affine in them
    (a rigid body's or the payload's inertia moved by constant motions is): the nested constant
    rotations of the payload's tensor collapse to one row of coefficients per entry."""
    if isinstance(x, float) or P.numel() == 0:
        return x
    grad = ca.jacobian(x, P)
    if not grad.is_constant():
        return x
    grad = np.array(ca.DM(grad)).ravel()
    out = float(ca.DM(ca.substitute(x, P, ca.DM.zeros(P.numel()))))
    for k, c in enumerate(grad):
        if c != 0.0:
            out = _add(out, _mul(float(c), P[k]))
    return out


def _aligned(nodes, P):
    """The spatial chain with every joint between its DH frames (_dh_frames): the joint a turn
    about z by theta + beta and a move delta along it, each run of constant nodes (rigid bodies,
    the changes of frame) merged into one whose inertia is re-expressed in the new frame."""
    frames = _dh_frames(nodes)
    expanded = []
    for i, node in enumerate(nodes):
        if node.kind != "joint":
            expanded.append(node)
            continue
        a = np.asarray(node.axis)
        (Q_in, t_in), (Q_out, t_out) = frames[i]
        R = Q_in.T @ Q_out                     # Rz(beta)
        beta, delta = _snap(np.arctan2(R[1, 0], R[0, 0])), _snap(t_out - t_in)
        angle = node.angle if beta == 0.0 else node.angle + beta
        c, s = _num(ca.cos(angle)), _num(ca.sin(angle))
        joint = Node(0.0, [0.0] * 3, [[0.0] * 3 for _ in range(3)],
                     [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], [0.0, 0.0, delta],
                     node.coords, [[0.0] * 5 + [1.0]], node.Erate, [[0.0] * 6], "joint", (0.0, 0.0, 1.0),
                     node.angle, (2, 0, 1, c, s))
        expanded += [_constant(Q_in, t_in * a), joint, _constant(Q_out.T, -t_out * (Q_out.T @ a))]
    merged = []
    for node in expanded:
        if node.kind == "rigid" and merged and merged[-1].kind == "rigid":
            merged[-1] = _merge(merged[-1], node)
        else:
            merged.append(node)
    for node in merged:
        if node.kind == "rigid":
            node.m, node.h = _affine(node.m, P), [_affine(x, P) for x in node.h]
            node.J = [[_affine(x, P) for x in row] for row in node.J]
    return merged


def _merge(a: Node, b: Node) -> Node:
    """Two constant nodes as one: b's inertia moved into a's frame, the motions composed."""
    m, h, J = _Spatial.add((a.m, a.h, a.J), _Spatial.inertia_to_parent((b.m, b.h, b.J), a.E, a.r))
    E, r = _compose(np.asarray(a.E, float), np.asarray(a.r, float), np.asarray(b.E, float),
                    np.asarray(b.r, float))
    E, r = _snapped(E, r)
    return Node(m, h, J, E, r)
