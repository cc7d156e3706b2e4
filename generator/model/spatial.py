"""The spatial chain's kinematics and energy (docs/physics.md, spatial arms), written once over a
math backend (sympy or CasADi SX), as formulation.py is for the planar chain.

Elements from the base: `SpatialJoint` (unit axis, rotor inertia), `SpatialRigid` (m, first-moment
vector s, inertia tensor I about its frame's origin, the next frame's offset and rotation) and
`SpatialBeam` (a beam's modal integrals, spatial_beam.py, and its coordinates). Each frame's
velocity is carried in its own axes, so every expression depends on relative angles only:

    joint (axis a, Rot = Rot(a, theta)):  v <- Rot^T v,  w <- Rot^T w + a thetadot
    offset o, rotation Ro:                v <- Ro^T (v + w x o),  w <- Ro^T w
    beam tip (r_L, tip rotation E):       v <- E^T (v + w x r_L + rdot_L),  w <- E^T w + w_rel

with E = Rz(v'_L) Ry(-w'_L) Rx(phi_L) and w_rel its angular rate in the tip's axes. The same walk
applied to Jacobian matrices gives each body's (J_v, J_w) and the end effector's twist.
A beam's kinetic energy in its root frame, with r(x) = (x + u_f, v, w) (docs/physics.md):

    T = 1/2 m |v|^2 + v . (w x S + Sdot) + 1/2 w^T (tr P 1 - P) w + w . H + 1/2 int rhoA |rdot|^2
        + 1/2 rhoJ_p L w_x^2 + w_x j_t^T qd_t + 1/2 qd_t^T M_tt qd_t,

S = int rhoA r, P = int rhoA r r^T, H = int rhoA r x rdot, each a polynomial in the beam's
coordinates whose coefficients are the integrals of spatial_beam.SpatialBeamIntegrals, exact
(foreshortening's quartic terms included).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..reproducible import matmul
from .formulation import bilinear_form as _quad
from .formulation import linear_form as _lin
from .formulation import scaled


@dataclass(frozen=True)
class SpatialJoint:
    index: int
    axis: tuple               # unit vector in the frame the joint sits in
    rotor_inertia: object


@dataclass(frozen=True)
class SpatialRigid:
    m: object
    s: tuple                  # first moment m c (3), body frame
    inertia: tuple            # 3 x 3 about the frame's origin, rows
    offset: tuple = (0.0, 0.0, 0.0)
    rotation: tuple = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))   # numeric, rows


@dataclass(frozen=True)
class SpatialBeam:
    integrals: object         # spatial_beam.SpatialBeamIntegrals
    coords: tuple             # q indices: (q_y..., q_z..., q_t...)
    mass_scale: object = 1.0  # as formulation.BeamElement's: scales the rhoA integrals, not rhoJ_p


def merge_rigid(a: SpatialRigid, b: SpatialRigid) -> SpatialRigid:
    """Two rigid bodies with no joint or beam between them (b's frame at a's offset, turned by a's
    rotation R) as one about a's frame: s = s_a + m_b o + R s_b and the parallel-axis shift of
    lumping.lump3, I = I_a + R I_b R^T + m_b (|o|^2 1 - o o^T) + 2 (o . R s_b) 1 - o (R s_b)^T -
    (R s_b) o^T. Exact; it keeps a runtime payload's terms to a few operations."""
    R, o = a.rotation, [float(x) for x in a.offset]
    ws = _matvec(R, list(b.s))
    RI = [[_lin([R[i][k] for k in range(3)], [b.inertia[k][j] for k in range(3)])
           for j in range(3)] for i in range(3)]
    RIRt = [[_lin([R[j][k] for k in range(3)], RI[i]) for j in range(3)] for i in range(3)]
    oo, ows = sum(x * x for x in o), _lin(o, ws)
    inertia = []
    for i in range(3):
        row = []
        for j in range(3):
            shift = (oo if i == j else 0.0) - o[i] * o[j]
            value = a.inertia[i][j] + RIRt[i][j] + (b.m * shift if shift else 0.0)
            if i == j:
                value = value + 2.0 * ows
            value = value - _lin([o[i]], [ws[j]]) - _lin([o[j]], [ws[i]])
            row.append(value)
        inertia.append(tuple(row))
    s = tuple(a.s[i] + (b.m * o[i] if o[i] else 0.0) + ws[i] for i in range(3))
    offset = tuple(o[i] + _lin(R[i], b.offset) for i in range(3))
    rotation = rotation_numeric(matmul(R, b.rotation))   # MP: not the BLAS's product
    return SpatialRigid(a.m + b.m, s, tuple(inertia), offset, rotation)


# -- small 3-vector algebra on lists of backend scalars ------------------------------------------

def _cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _add(*vs):
    return [sum(c) for c in zip(*vs)]


def _scale(k, v):
    return [k * c for c in v]


def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def _matvec(R, v):
    return [sum(R[i][j] * v[j] for j in range(3)) for i in range(3)]


def _matTvec(R, v):
    return [sum(R[j][i] * v[j] for j in range(3)) for i in range(3)]


def _matmul(A, B):
    return [[sum(A[i][k] * B[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def _is_zero(x):
    return isinstance(x, (int, float)) and x == 0


def axis_rotation(ops, axis, angle):
    """Rot(axis, angle) = c 1 + s [a]x + (1 - c) a a^T (Rodrigues) as nested lists."""
    c, s = ops.cos(angle), ops.sin(angle)
    ax, ay, az = (float(a) for a in axis)
    K = [[0.0, -az, ay], [az, 0.0, -ax], [-ay, ax, 0.0]]
    a = (ax, ay, az)
    out = []
    for i in range(3):
        row = []
        for j in range(3):
            term = 0
            if i == j:
                term = term + c
            if K[i][j] != 0.0:
                term = term + K[i][j] * s
            if a[i] * a[j] != 0.0:
                term = term + a[i] * a[j] * (1 - c)
            row.append(term)
        out.append(row)
    return out


def _rz(ops, t):
    c, s = ops.cos(t), ops.sin(t)
    return [[c, -s, 0], [s, c, 0], [0, 0, 1]]


def _ry(ops, t):
    c, s = ops.cos(t), ops.sin(t)
    return [[c, 0, s], [0, 1, 0], [-s, 0, c]]


def _rx(ops, t):
    c, s = ops.cos(t), ops.sin(t)
    return [[1, 0, 0], [0, c, -s], [0, s, c]]


class _BeamState:
    """A beam's deflection quantities at a state: coordinates e = (q_y, q_z, q_t) and rates."""

    def __init__(self, bi, q_values, qd_values):
        self.bi = bi
        ny, nz = bi.ny, bi.nz
        self.qy, self.qz, self.qt = q_values[:ny], q_values[ny:ny + nz], q_values[ny + nz:]
        self.b = q_values[:ny + nz]            # bending coordinates, foreshortening's variables
        # z_p = b_i b_j over the pairs (i, j) foreshortening couples, and its rate
        self.z = [self.b[i] * self.b[j] for i, j in bi.pairs]
        if qd_values is not None:
            self.qdy, self.qdz = qd_values[:ny], qd_values[ny:ny + nz]
            self.qdt, self.bd = qd_values[ny + nz:], qd_values[:ny + nz]
            self.zd = [self.bd[i] * self.b[j] + self.b[i] * self.bd[j] for i, j in bi.pairs]

    def tip(self, ops):
        """(r_L, E): the tip's position in the root frame and its rotation Rz(a) Ry(-w'_L) Rx(c)."""
        bi = self.bi
        u = -_lin(bi.G_tip, self.z) / 2 if bi.foreshortening else 0
        r = [bi.length + u, _lin(bi.psi_y_tip, self.qy), _lin(bi.psi_z_tip, self.qz)]
        a, bb, c = self.tip_angles()
        E = _matmul(_matmul(_rz(ops, a), _ry(ops, bb)), _rx(ops, c))
        return r, E, (a, bb, c)

    def tip_angles(self):
        bi = self.bi
        return (_lin(bi.slope_y_tip, self.qy), -_lin(bi.slope_z_tip, self.qz),
                _lin(bi.chi_tip, self.qt))


def _tip_angle_rates(bi, qd_y, qd_z, qd_t):
    return (_lin(bi.slope_y_tip, qd_y), -_lin(bi.slope_z_tip, qd_z), _lin(bi.chi_tip, qd_t))


def _rate_axes(ops, angles):
    """The axes of E = Rz(a) Ry(b) Rx(c)'s three turns in the tip's axes, Rx(c)^T Ry(b)^T e_z,
    Rx(c)^T e_y and e_x: E's angular velocity relative to the root is their sum weighted by
    (adot, bdot, cdot)."""
    _, b, c = angles
    Rx, Ry = _rx(ops, c), _ry(ops, b)
    return _matTvec(Rx, _matTvec(Ry, [0, 0, 1])), _matTvec(Rx, [0, 1, 0]), [1, 0, 0]


def _relative_rate(ops, angles, rates):
    """E's angular velocity relative to the root, in the tip's axes (_rate_axes)."""
    return _add(*(_scale(rate, axis) for rate, axis in zip(rates, _rate_axes(ops, angles))))


def beam_moments(bi, st: _BeamState):
    """(S, P): int rhoA r and int rhoA r r^T (3 x 3) in the root frame; with foreshortening
    u_f = -1/2 g^T z (spatial_beam._foreshortening_integrals)."""
    qy, qz, z = st.qy, st.qz, st.z
    S = [bi.S1, _lin(bi.s_y, qy), _lin(bi.s_z, qz)]
    Pxx, Pxy, Pxz = bi.J0, _lin(bi.sx_y, qy), _lin(bi.sx_z, qz)
    if bi.foreshortening:
        S[0] = S[0] - _lin(bi.G1, z) / 2
        Pxx = Pxx - _lin(bi.Gx, z) + _quad(bi.Q4, z, z) / 4
        Pxy = Pxy - _quad(bi.C_y, z, qy) / 2
        Pxz = Pxz - _quad(bi.C_z, z, qz) / 2
    Pyy, Pzz, Pyz = _quad(bi.M_yy, qy, qy), _quad(bi.M_zz, qz, qz), _quad(bi.M_yz, qy, qz)
    P = [[Pxx, Pxy, Pxz], [Pxy, Pyy, Pyz], [Pxz, Pyz, Pzz]]
    return S, P


def beam_kinetic_energy(bi, st: _BeamState, v, w, mass_scale=1.0):
    """T of a beam from its root frame's (v, w) in that frame (module docstring); mass_scale
    multiplies the rhoA terms (a runtime beam mass), not the torsion's rhoJ_p ones."""
    qy, qz, qdy, qdz = st.qy, st.qz, st.qdy, st.qdz
    S, P = beam_moments(bi, st)
    Sdot = [0, _lin(bi.s_y, qdy), _lin(bi.s_z, qdz)]
    Hx = _quad(bi.M_yz, qy, qdz) - _quad(bi.M_yz, qdy, qz)
    Hy = -_lin(bi.sx_z, qdz)
    Hz = _lin(bi.sx_y, qdy)
    rdot2 = _quad(bi.M_yy, qdy, qdy) + _quad(bi.M_zz, qdz, qdz)
    if bi.foreshortening:
        z, zd = st.z, st.zd
        Sdot[0] = -_lin(bi.G1, zd) / 2
        Hy = Hy + _quad(bi.C_z, z, qdz) / 2 - _quad(bi.C_z, zd, qz) / 2
        Hz = Hz - _quad(bi.C_y, z, qdy) / 2 + _quad(bi.C_y, zd, qy) / 2
        rdot2 = rdot2 + _quad(bi.Q4, zd, zd) / 4
    trace = P[0][0] + P[1][1] + P[2][2]
    theta_w = [trace * w[i] - sum(P[i][j] * w[j] for j in range(3)) for i in range(3)]
    T = scaled(mass_scale, bi.mass * _dot(v, v) / 2 + _dot(v, _add(_cross(w, S), Sdot))
               + _dot(w, theta_w) / 2 + _dot(w, [Hx, Hy, Hz]) + rdot2 / 2)
    if bi.nt:
        T = T + (bi.polar * w[0] * w[0] / 2 + w[0] * _lin(bi.j_t, st.qdt)
                 + _quad(bi.M_tt, st.qdt, st.qdt) / 2)
    return T


def rigid_kinetic_energy(el: SpatialRigid, v, w):
    """1/2 m |v|^2 + v . (w x s) + 1/2 w^T I w."""
    Iw = [sum(el.inertia[i][j] * w[j] for j in range(3) if not _is_zero(el.inertia[i][j]))
          for i in range(3)]
    return el.m * _dot(v, v) / 2 + _dot(v, _cross(w, list(el.s))) + _dot(w, Iw) / 2


def kinetic_energy(ops, elements, q, qd):
    """T(q, qd) by propagating each frame's (v, w) outwards in its own axes (module docstring)."""
    velocity = ([0, 0, 0], [0, 0, 0])
    T = 0
    for el in elements:
        terms, velocity = element_step(ops, el, q, qd, velocity)
        for term in terms:
            T = T + term
    return T


def element_step(ops, el, q, qd, velocity):
    """(terms, (v, w) out): one element's kinetic energy as a sum of terms (as
    formulation.element_step's) and the velocity of the next frame in its own axes, from the
    velocity (v, w) of the element's frame. Reads only the element's own coordinates of q and qd
    (the articulated-body recursion relies on it)."""
    v, w = velocity
    if isinstance(el, SpatialJoint):
        Rot = axis_rotation(ops, el.axis, q[el.index])
        v, w = _matTvec(Rot, v), _add(_matTvec(Rot, w), _scale(qd[el.index], list(el.axis)))
        return (el.rotor_inertia * qd[el.index] * qd[el.index] / 2,), (v, w)
    if isinstance(el, SpatialRigid):
        T = rigid_kinetic_energy(el, v, w)
        return (T,), (_matTvec(el.rotation, _add(v, _cross(w, list(el.offset)))),
                   _matTvec(el.rotation, w))
    bi = el.integrals
    st = _BeamState(bi, [q[c] for c in el.coords], [qd[c] for c in el.coords])
    T = beam_kinetic_energy(bi, st, v, w, el.mass_scale)
    r, E, angles = st.tip(ops)
    rdot = [-_lin(bi.G_tip, st.zd) / 2 if bi.foreshortening else 0,
            _lin(bi.psi_y_tip, st.qdy), _lin(bi.psi_z_tip, st.qdz)]
    return (T,), (_matTvec(E, _add(v, _cross(w, r), rdot)),
               _add(_matTvec(E, w),
                    _relative_rate(ops, angles, _tip_angle_rates(bi, st.qdy, st.qdz, st.qdt))))


@dataclass
class SpatialBody:
    """One body's frame: its velocity Jacobians in its own axes, world rotation and position."""
    element: object
    J_v: object     # 3 x n backend matrix
    J_w: object
    R: list         # 3 x 3 nested list, world
    p: list         # 3, world


@dataclass
class SpatialKinematics:
    bodies: list
    rotors: list
    ee_position: list     # world
    ee_rotation: list     # 3 x 3 world
    ee_jacobian: object   # 6 x n: (v; w) of the end effector in the world frame


def _row_selector(ops, n, coords, coefficients):
    """1 x n: sum_k c_k e_{coords[k]}^T."""
    out = ops.zeros(1, n)
    for c, k in zip(coefficients, coords):
        c = float(c)
        if c != 0.0:
            out[0, k] = c
    return out


def chain_kinematics(ops, elements, q, n, ee_offset=(0.0, 0.0, 0.0)) -> SpatialKinematics:
    """The walk of the module docstring on Jacobian matrices, with world rotations and positions."""
    J_v, J_w = ops.zeros(3, n), ops.zeros(3, n)
    R = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    p = [0, 0, 0]
    bodies, rotors = [], []
    for el in elements:
        if isinstance(el, SpatialJoint):
            rotors.append((el.index, el.rotor_inertia))
            Rot = axis_rotation(ops, el.axis, q[el.index])
            RotT = ops.matrix([[Rot[j][i] for j in range(3)] for i in range(3)])
            J_v = RotT @ J_v
            J_w = RotT @ J_w
            for i in range(3):
                if el.axis[i] != 0.0:
                    J_w[i, el.index] = J_w[i, el.index] + float(el.axis[i])
            R = _matmul(R, Rot)
        elif isinstance(el, SpatialRigid):
            bodies.append(SpatialBody(el, J_v, J_w, R, p))
            o = [float(x) for x in el.offset]
            RoT = ops.matrix([[float(el.rotation[j][i]) for j in range(3)] for i in range(3)])
            if any(o):
                J_v = J_v - ops.matrix(_skew(o)) @ J_w
            J_v, J_w = RoT @ J_v, RoT @ J_w
            p = _add(p, _matvec(R, o))
            R = _matmul(R, [[float(x) for x in row] for row in el.rotation])
        else:
            bi = el.integrals
            bodies.append(SpatialBody(el, J_v, J_w, R, p))
            qs = [q[c] for c in el.coords]
            st = _BeamState(bi, qs, None)
            r, E, angles = st.tip(ops)
            ny, nz = bi.ny, bi.nz
            coords = el.coords
            rdot = ops.vstack(
                _foreshortening_rate_row(ops, n, bi, st, coords[:ny + nz]),
                _row_selector(ops, n, coords[:ny], bi.psi_y_tip),
                _row_selector(ops, n, coords[ny:ny + nz], bi.psi_z_tip))
            ET = ops.matrix([[E[j][i] for j in range(3)] for i in range(3)])
            J_v = ET @ (J_v - ops.matrix(_skew(r)) @ J_w + rdot)
            rates = (_row_selector(ops, n, coords[:ny], bi.slope_y_tip),
                     -1 * _row_selector(ops, n, coords[ny:ny + nz], bi.slope_z_tip),
                     _row_selector(ops, n, coords[ny + nz:], bi.chi_tip))
            w_rel = ops.zeros(3, n)
            for rate, axis in zip(rates, _rate_axes(ops, angles)):
                w_rel = w_rel + ops.matrix([[x] for x in axis]) @ rate
            J_w = ET @ J_w + w_rel
            p = _add(p, _matvec(R, r))
            R = _matmul(R, E)
    e = [float(x) for x in ee_offset]
    if any(e):
        J_v = J_v - ops.matrix(_skew(e)) @ J_w
    p_ee = _add(p, _matvec(R, e))
    Rm = ops.matrix(R)
    return SpatialKinematics(bodies, rotors, p_ee, R, ops.vstack(Rm @ J_v, Rm @ J_w))


def _foreshortening_rate_row(ops, n, bi, st, coords):
    """d(u_f(L))/dt as a 1 x n row in bdot: -b^T G(L)."""
    out = ops.zeros(1, n)
    if not bi.foreshortening:
        return out
    for j, k in enumerate(coords):
        entry = 0
        for i in range(len(coords)):
            c = float(bi.G_tip_matrix[i][j])
            if c != 0.0:
                entry = entry - c * st.b[i]
        if not _is_zero(entry):
            out[0, k] = entry
    return out


def _skew(o):
    x, y, z = o
    return [[0, -z, y], [z, 0, -x], [-y, x, 0]]


def body_velocity_inertia(ops, body: SpatialBody, q, symbols):
    """(J_i, M_i) with w_i = J_i qd = col(v, w[, qd_b]) in the body's axes and T_i = 1/2 w_i^T M_i
    w_i; M_i is the Hessian of the body's kinetic energy (sympy only: `symbols` makes the
    placeholders)."""
    el = body.element
    n = ops.size(body.J_v)[1]
    v, w = list(symbols("v", 3)), list(symbols("w", 3))
    if isinstance(el, SpatialRigid):
        T = rigid_kinetic_energy(el, v, w)
        placeholders = v + w
        J = ops.vstack(body.J_v, body.J_w)
    else:
        bi = el.integrals
        ed = list(symbols("ed", len(el.coords)))
        st = _BeamState(bi, [q[c] for c in el.coords], ed)
        T = beam_kinetic_energy(bi, st, v, w, el.mass_scale)
        placeholders = v + w + ed
        sel = ops.zeros(len(el.coords), n)
        for i, c in enumerate(el.coords):
            sel[i, c] = 1
        J = ops.vstack(body.J_v, body.J_w, sel)
    return J, ops.hessian(T, placeholders)


def gravity_potential(ops, kin: SpatialKinematics, q, gravity):
    """V_g = -g . (sum of world first moments): rigid m p + R s, beam m p + R S(q)."""
    g = [float(x) for x in gravity]
    if not any(g):
        return 0
    V = 0
    for body in kin.bodies:
        el = body.element
        if isinstance(el, SpatialRigid):
            m, s = el.m, list(el.s)
        else:
            bi = el.integrals
            m = scaled(el.mass_scale, bi.mass)
            s, _ = beam_moments(bi, _BeamState(bi, [q[c] for c in el.coords], None))
            s = [scaled(el.mass_scale, x) for x in s]
        first = _add(_scale(m, body.p), _matvec(body.R, s))
        V = V - _dot(g, first)
    return V


def forward_kinematics(ops, kin: SpatialKinematics):
    """(position 3 x 1, rotation 3 x 3) of the end effector as backend matrices."""
    return ops.matrix([[x] for x in kin.ee_position]), ops.matrix(kin.ee_rotation)


def rotation_numeric(rows) -> tuple:
    return tuple(tuple(float(x) for x in row) for row in np.asarray(rows, dtype=float))
