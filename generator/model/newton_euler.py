"""h(q, qd) and g(q) by the recursive Newton-Euler algorithm over the nodes of the composite
inertias (composite_inertia.py: the articulated-body recursion's nodes with every joint between
its Denavit-Hartenberg frames), for a spatial chain of joints and rigid bodies.

With each node's twist V_b = (v, w) of its frame (in its axes), its spatial acceleration a_b and
its tip frame moved by (E_b, r_b):

    outwards:  V_{b+1} = X_b V_b + S xd_b,   a_{b+1} = X_b a_b + V_{b+1} x S xd_b   (joints: S
               = (0, e_z); a rigid body's X_b is constant), a_0 = (-g, 0) for gravity
    forces:    f_b = I_b a_b + V_b x* (I_b V_b)      (the rate of the node's momentum)
    inwards:   F_b = f_b + X_b^T F_{b+1},            h_j + g_j = S^T F of joint j

(Featherstone, Rigid Body Dynamics Algorithms, 5.3), at qdd = 0: the joint torques of the motion
(q, qd) without acceleration, h + g. A rotor's energy 1/2 I_r qd_j^2 has no velocity term, so
h is the bodies' alone. T = sum T_b exactly (forward_dynamics._node), so this is the h and g of
sx.py's AD of T and V_g, by another algebra. A beam's node has no such simple pass (its inertia,
motion and rate map all move with its coordinates): chains with beams have no Newton-Euler route.
"""
from __future__ import annotations

import casadi as ca

from .composite_inertia import _Spatial, _add, _aligned, _cross, _mul, _nodes

ROUTES = ("energy", "newton_euler")   # h and g: AD of T and V_g (sx.py), or this recursion


def available(sx, planar) -> bool:
    """Whether the chain has a Newton-Euler route: spatial, joints and rigid bodies only."""
    return not planar and all(n.kind != "beam" for n in _nodes(sx, planar))


def _motion_to_child(V, E, r):
    """X V: the twist (v, w) of a frame as that of the frame moved by (E, r) from it, in its axes:
    v' = E^T (v + w x r), w' = E^T w."""
    v, w = V[:3], V[3:]
    u = [_add(v[i], x) for i, x in enumerate(_cross(w, r))]
    return _rotate_t(E, u) + _rotate_t(E, w)


def _rotate_t(E, v):
    if E is None:
        return list(v)
    return [_add(_add(_mul(E[0][i], v[0]), _mul(E[1][i], v[1])), _mul(E[2][i], v[2]))
            for i in range(3)]


def _force_cross(V, F):
    """V x* F = (w x f, v x f + w x n)."""
    v, w, f, n = V[:3], V[3:], F[:3], F[3:]
    return _cross(w, f) + [_add(a, b) for a, b in zip(_cross(v, f), _cross(w, n))]


def _neg(x):
    return -x if not isinstance(x, float) else (0.0 if x == 0.0 else -x)


def _z_cross(V, rate):
    """V x (0, e_z rate) = (v x e_z rate, w x e_z rate)."""
    v, w = V[:3], V[3:]
    return [_mul(v[1], rate), _neg(_mul(v[0], rate)), 0.0,
            _mul(w[1], rate), _neg(_mul(w[0], rate)), 0.0]


def newton_euler(sx, nj, ne, velocity=True, gravity=None):
    """SX column (n): h (velocity, no gravity), g (gravity, no velocity) or h + g, by the passes of
    the module docstring; gravity: the base frame's gravity vector (3), or None for none."""
    nodes = _aligned(_nodes(sx, False), sx.P)
    qd = sx.qd
    V = [0.0] * 6
    a = [0.0] * 6 if gravity is None else [-float(x) for x in gravity] + [0.0] * 3
    forces = []
    for node in nodes:
        own = (node.m, node.h, node.J)
        if not (isinstance(node.m, float) and node.m == 0.0 and all(
                isinstance(x, float) and x == 0.0 for x in node.h + [y for row in node.J for y in row])):
            f = _Spatial.times(own, a)
            if velocity:
                f = [_add(x, y) for x, y in zip(f, _force_cross(V, _Spatial.times(own, V)))]
            forces.append(f)
        else:
            forces.append(None)
        V, a = _motion_to_child(V, node.E, node.r), _motion_to_child(a, node.E, node.r)
        if node.kind == "joint" and velocity:
            rate = qd[node.coords[0]]
            V[5] = _add(V[5], rate)
            a = [_add(x, y) for x, y in zip(a, _z_cross(V, rate))]
    out = ca.SX(nj + ne, 1)
    F = None
    for node, f in zip(reversed(nodes), reversed(forces)):
        if F is not None:
            if node.kind == "joint":    # S^T F in its tip frame: the moment about its axis
                out[node.coords[0]] = F[5]
            F = _Spatial.force_to_parent(F, node.E, node.r)
        if f is not None:
            F = f if F is None else [_add(x, y) for x, y in zip(F, f)]
    return out

