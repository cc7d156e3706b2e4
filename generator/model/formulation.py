"""The planar chain's kinematics and energy, written once over a math backend (sympy or CasADi SX).

The chain is a list of elements from the base: `JointElement` (revolute, rotor inertia),
`RigidElement` (m, c_x, c_y, I about its frame, attachment of the next frame) and `BeamElement`
(a beam's modal integrals and its elastic coordinates). Velocities are propagated outwards in
each body's own frame, so every expression depends on relative angles only, which keeps the
symbolic expressions small:

    joint j:   J_v <- R(theta_j)^T J_v,  J_w <- J_w + e_j
    offset o:  J_v <- J_v + [-o_y; o_x] J_w
    beam tip:  J_v <- R(u'_L)^T (J_v + [-u_L; L] J_w + [0; psi_L^T] E_b),  J_w <- J_w + psi'_L^T E_b
               (with foreshortening L + u_f(L) for L and d u_f(L)/dt in the first row)

where (J_v, J_w) map qd to the frame origin's velocity (in the frame) and the frame's angular
rate. With w_i = col(v_b, omega, qd_b) = J_i qd, each body's kinetic energy is 1/2 w_i^T M_i w_i
and M(q) = sum J_i^T M_i J_i + diag(rotor inertias) (docs/physics.md).
"""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca

from ..lazy import lazy_module
from .shapes import BeamIntegrals

sp = lazy_module("sympy")   # only the symbolic model (SympyOps) needs it


@dataclass(frozen=True)
class JointElement:
    index: int                # the joint's coordinate index in q
    rotor_inertia: object     # number or symbol


@dataclass(frozen=True)
class RigidElement:
    m: object
    cx: object
    cy: object
    inertia: object
    attach: tuple             # (ox, oy): the next frame's origin in this frame


@dataclass(frozen=True)
class BeamElement:
    integrals: BeamIntegrals
    coords: tuple             # indices of this beam's elastic coordinates in q
    # the beam's mass over the mass its integrals were computed with (a runtime mass: every
    # inertial integral is proportional to rhoA, the shapes stay those of the spec's value)
    mass_scale: object = 1.0


def scaled(k, x):
    """k x, without an operation where k is the number 1."""
    return x if isinstance(k, (int, float)) and k == 1 else k * x


def merge_rigid(a: RigidElement, b: RigidElement) -> RigidElement:
    """Two rigid bodies with no joint or beam between them (b's frame at a's attachment, same
    orientation) as one about a's frame, by the parallel-axis shift. Exact; it keeps a runtime
    payload's terms to a few operations on its parameters instead of one set per coordinate."""
    ox, oy = a.attach
    return RigidElement(a.m + b.m, a.cx + _times(b.m, ox) + b.cx, a.cy + _times(b.m, oy) + b.cy,
                        a.inertia + b.inertia + _times(b.cx, 2.0 * ox) + _times(b.cy, 2.0 * oy)
                        + _times(b.m, ox * ox + oy * oy),
                        (ox + b.attach[0], oy + b.attach[1]))


def _times(x, c: float):
    """x c, without an operation where the number c is 0 or 1."""
    return 0.0 if c == 0 else x if c == 1 else x * c


def merged(elements, rigid_type, merge) -> list:
    """`elements` with each run of consecutive rigid bodies merged into one (merge_rigid)."""
    out = []
    for el in elements:
        if out and isinstance(el, rigid_type) and isinstance(out[-1], rigid_type):
            out[-1] = merge(out[-1], el)
        else:
            out.append(el)
    return out


class SympyOps:
    """Dense sympy matrices."""
    @staticmethod
    def sin(x):
        return sp.sin(x)

    @staticmethod
    def cos(x):
        return sp.cos(x)

    @staticmethod
    def matrix(rows):
        return sp.Matrix(rows)

    @staticmethod
    def zeros(r, c):
        return sp.zeros(r, c)

    @staticmethod
    def jacobian(f, x):
        return f.jacobian(x)

    @staticmethod
    def vstack(*blocks):
        return sp.Matrix.vstack(*blocks)

    @staticmethod
    def hessian(f, x):
        return sp.hessian(f, x)

    @staticmethod
    def size(a):
        return a.shape


class CasadiOps:
    """Sparse CasADi SX matrices: structural zeros never become operations."""
    sin, cos = staticmethod(ca.sin), staticmethod(ca.cos)

    @staticmethod
    def matrix(rows):
        return ca.vertcat(*[ca.horzcat(*r) for r in rows])

    @staticmethod
    def zeros(r, c):
        return ca.SX(r, c)

    @staticmethod
    def jacobian(f, x):
        return ca.jacobian(f, x)

    @staticmethod
    def vstack(*blocks):
        return ca.vertcat(*blocks)

    @staticmethod
    def size(a):
        return a.shape


@dataclass
class BodyState:
    """One body's frame: velocity maps in its own frame, and world position and angle."""
    element: object
    J_v: object   # 2 x n
    J_w: object   # 1 x n
    p: object     # 2 x 1, world
    phi: object   # world angle


@dataclass
class ChainKinematics:
    bodies: list          # BodyState per rigid or beam element (payload included, it is rigid)
    rotors: list          # (index, rotor_inertia)
    ee_position: object   # 2 x 1 world
    ee_angle: object
    ee_jacobian: object   # 3 x n world: d(x, y, phi)/dt = J qd


def _selector(ops, n, coords, row=None):
    """E_b (len(coords) x n) or, with `row`, the 1 x n row row^T E_b."""
    if row is None:
        return ops.matrix([[1 if j == c else 0 for j in range(n)] for c in coords])
    out = ops.zeros(1, n)
    for value, c in zip(row, coords):
        out[0, c] = value if isinstance(value, int) else float(value)
    return out


def _rotate_t(ops, angle, J):
    """R(angle)^T J for a 2 x n J."""
    c, s = ops.cos(angle), ops.sin(angle)
    return ops.matrix([[c, s], [-s, c]]) @ J


def _rotate(ops, angle, v):
    """R(angle) v."""
    c, s = ops.cos(angle), ops.sin(angle)
    return ops.matrix([[c, -s], [s, c]]) @ v


def chain_kinematics(ops, elements, q, n, ee_offset=(0.0, 0.0)) -> ChainKinematics:
    """Walk the chain outwards (module docstring). `q` is an n-vector of the backend."""
    J_v, J_w = ops.zeros(2, n), ops.zeros(1, n)
    p, phi = ops.matrix([[0], [0]]), 0
    moving = False   # bodies fixed to the base before the first joint have no velocity
    bodies, rotors = [], []
    for el in elements:
        if isinstance(el, JointElement):
            rotors.append((el.index, el.rotor_inertia))
            theta = q[el.index]
            if moving:
                J_v = _rotate_t(ops, theta, J_v)
            J_w = J_w + _selector(ops, n, (el.index,), row=(1,))
            phi = phi + theta
            moving = True
        elif isinstance(el, RigidElement):
            bodies.append(BodyState(el, J_v, J_w, p, phi))
            ox, oy = el.attach
            if moving and (ox != 0 or oy != 0):
                J_v = J_v + ops.matrix([[-oy], [ox]]) @ J_w
            p = p + _rotate(ops, phi, ops.matrix([[ox], [oy]]))
        else:
            bi = el.integrals
            bodies.append(BodyState(el, J_v, J_w, p, phi))
            qb = [q[c] for c in el.coords]
            u_tip = sum(float(a) * b for a, b in zip(bi.psi_tip, qb))
            slope = sum(float(a) * b for a, b in zip(bi.slope_tip, qb))
            x_tip = bi.length + axial_tip(bi, qb)
            J_tip = J_v + ops.matrix([[-u_tip], [x_tip]]) @ J_w \
                + ops.vstack(_axial_rate_row(ops, n, bi, el.coords, qb),
                             _selector(ops, n, el.coords, row=bi.psi_tip))
            J_v = _rotate_t(ops, slope, J_tip)
            J_w = J_w + _selector(ops, n, el.coords, row=bi.slope_tip)
            p = p + _rotate(ops, phi, ops.matrix([[x_tip], [u_tip]]))
            phi = phi + slope
            moving = True
    ex, ey = ee_offset
    J_ee = J_v + ops.matrix([[-ey], [ex]]) @ J_w if (ex or ey) else J_v
    p_ee = p + _rotate(ops, phi, ops.matrix([[ex], [ey]]))
    J_world = ops.vstack(_rotate(ops, phi, J_ee), J_w)
    return ChainKinematics(bodies, rotors, p_ee, phi, J_world)


def _pair_products(bi, qb, qdb=None):
    """Foreshortening's variables z_p = q_i q_j over the beam's pairs, or with qdb their rates."""
    if qdb is None:
        return [qb[i] * qb[j] for i, j in bi.pairs]
    return [qdb[i] * qb[j] + qb[i] * qdb[j] for i, j in bi.pairs]


def linear_form(coefficients, values):
    """sum c_k x_k for numbers c_k, skipping the zeros (no 0 * x operations)."""
    out = 0
    for c, x in zip(coefficients, values):
        c = float(c)
        if c != 0.0:
            out = out + c * x
    return out


def bilinear_form(A, x, y):
    """x^T A y for a numeric A, skipping its zeros."""
    out = 0
    for i in range(len(x)):
        for j in range(len(y)):
            c = float(A[i][j])
            if c != 0.0:
                out = out + c * x[i] * y[j]
    return out



def axial_tip(bi, qb):
    """The tip's axial displacement u_f(L) = -1/2 g(L)^T z (0 without foreshortening)."""
    return -linear_form(bi.G_tip, _pair_products(bi, qb)) / 2 if bi.foreshortening else 0


def _axial_rate_row(ops, n, bi, coords, qb):
    """d u_f(L)/dt as a 1 x n row in the beam's rates: -q_b^T G(L)."""
    out = ops.zeros(1, n)
    if not bi.foreshortening:
        return out
    for j, k in enumerate(coords):
        entry = -sum(float(bi.G_tip_matrix[i, j]) * qb[i] for i in range(len(coords))
                     if float(bi.G_tip_matrix[i, j]) != 0.0)
        if not (isinstance(entry, (int, float)) and entry == 0):
            out[0, k] = entry
    return out


def body_mass_matrix(ops, body: BodyState, q):
    """(J_i, M_i): w_i = J_i qd and T_i = 1/2 w_i^T M_i w_i, with w_i = col(v_x, v_y, omega[, qd_b])
    in the body frame. Rigid: M_i = [[m, 0, -c_y], [0, m, c_x], [-c_y, c_x, I]]. Beam
    (u = psi^T q_b; with foreshortening, the Hessian of element_step's energy instead):
        [[m,        0,  -s^T q_b,              0   ],
         [0,        m,   S1,                   s^T ],
         [-s^T q_b, S1,  J0 + q_b^T Mpp q_b,   sx^T],
         [0,        s,   sx,                   Mpp ]]."""
    el = body.element
    if isinstance(el, RigidElement):
        J = ops.vstack(body.J_v, body.J_w)
        Mi = ops.matrix([[el.m, 0, -el.cy], [0, el.m, el.cx], [-el.cy, el.cx, el.inertia]])
        return J, Mi
    J, Mi = _beam_mass_matrix(ops, el, body, q)
    return J, scaled(el.mass_scale, Mi)


def _beam_mass_matrix(ops, el, body, q):
    n = ops.size(body.J_v)[1]
    bi = el.integrals
    nb = len(el.coords)
    if bi.foreshortening:   # the Hessian of element_step's energy in (v_x, v_y, omega, qd_b)
        J = ops.vstack(body.J_v, body.J_w, _selector(ops, n, el.coords))
        rates = sp.symbols(f"v_x v_y omega qd_b0:{nb}", real=True)
        qd = dict(zip(el.coords, rates[3:]))
        (T,), _ = element_step(ops, BeamElement(bi, el.coords), q, qd, rates[:3])
        return J, ops.hessian(T, rates)
    qb = [q[c] for c in el.coords]
    s_q = sum(float(a) * b for a, b in zip(bi.s, qb))
    qMq = sum(float(bi.Mpp[i, j]) * qb[i] * qb[j] for i in range(nb) for j in range(nb))
    J = ops.vstack(body.J_v, body.J_w, _selector(ops, n, el.coords))
    rows = [[bi.mass, 0, -s_q] + [0] * nb,
            [0, bi.mass, bi.S1] + [float(v) for v in bi.s],
            [-s_q, bi.S1, bi.J0 + qMq] + [float(v) for v in bi.sx]]
    for i in range(nb):
        rows.append([0, float(bi.s[i]), float(bi.sx[i])] + [float(v) for v in bi.Mpp[i]])
    return J, ops.matrix(rows)


def kinetic_energy(ops, elements, q, qd):
    """T(q, qd) by propagating each frame's velocity (v, omega) outwards, the recursion of the
    module docstring applied to vectors instead of Jacobian matrices: O(bodies) operations, so
    AD of T gives M, h and C at a fraction of the cost of differentiating an assembled M."""
    velocity = (0, 0, 0)
    T = 0
    for el in elements:
        terms, velocity = element_step(ops, el, q, qd, velocity)
        for term in terms:   # added one by one: the graph (and the emitted code) of before
            T = T + term
    return T


def element_step(ops, el, q, qd, velocity):
    """(terms, velocity out): one element's kinetic energy as a sum of terms, and the velocity
    (v_x, v_y, omega) of the next frame in its own axes, from the velocity of the element's frame.
    Reads only the element's own coordinates of q and qd (the articulated-body recursion relies
    on it)."""
    vx, vy, w = velocity
    if isinstance(el, JointElement):
        c, s = ops.cos(q[el.index]), ops.sin(q[el.index])
        vx, vy = c * vx + s * vy, -s * vx + c * vy
        w = w + qd[el.index]
        return (el.rotor_inertia * qd[el.index] * qd[el.index] / 2,), (vx, vy, w)
    if isinstance(el, RigidElement):
        ox, oy = el.attach
        return ((el.m * (vx * vx + vy * vy) + el.inertia * w * w) / 2,
                w * (vy * el.cx - vx * el.cy)), (vx - w * oy, vy + w * ox, w)
    bi = el.integrals
    qb = [q[c] for c in el.coords]
    qdb = [qd[c] for c in el.coords]
    nb = len(qb)
    dot = lambda a, b: sum(float(x) * y for x, y in zip(a, b))  # noqa: E731
    quad = lambda x: sum(float(bi.Mpp[i, j]) * x[i] * x[j]       # noqa: E731
                         for i in range(nb) for j in range(nb))
    T_beam = (bi.mass * (vx * vx + vy * vy) + w * w * (bi.J0 + quad(qb)) + quad(qdb)) / 2 \
        + w * (vy * bi.S1 - vx * dot(bi.s, qb)) + vy * dot(bi.s, qdb) + w * dot(bi.sx, qdb)
    u_tip, slope = dot(bi.psi_tip, qb), dot(bi.slope_tip, qb)
    tx, ty = vx - w * u_tip, vy + w * bi.length + dot(bi.psi_tip, qdb)
    if bi.foreshortening:
        # the spatial beam's energy (spatial.beam_kinetic_energy) in its plane: the axis moved
        # by u_f = -1/2 g^T z adds to S_x, P_xx, the relative angular momentum and |rdot|^2
        z, zd = _pair_products(bi, qb), _pair_products(bi, qb, qdb)
        lin, quad = linear_form, bilinear_form
        T_beam = T_beam + vx * (-lin(bi.G1, zd) / 2) + w * vy * (-lin(bi.G1, z) / 2) \
            + w * w * (quad(bi.Q4, z, z) / 4 - lin(bi.Gx, z)) / 2 \
            + w * (quad(bi.C_y, zd, qb) - quad(bi.C_y, z, qdb)) / 2 + quad(bi.Q4, zd, zd) / 8
        tx, ty = tx - lin(bi.G_tip, zd) / 2, ty + w * (-lin(bi.G_tip, z) / 2)
    c, s = ops.cos(slope), ops.sin(slope)
    return (scaled(el.mass_scale, T_beam),), (c * tx + s * ty, -s * tx + c * ty,
                                           w + dot(bi.slope_tip, qdb))


def gravity_potential(ops, kin: ChainKinematics, q, gravity):
    """V_g = -g . (sum of world first moments): rigid m p + R c, beam m p + R (S1, s^T q_b)
    (S1 - 1/2 G1^T z with foreshortening)."""
    gx, gy = gravity
    if gx == 0 and gy == 0:
        return 0
    V = 0
    for body in kin.bodies:
        el = body.element
        if isinstance(el, RigidElement):
            m, c = el.m, ops.matrix([[el.cx], [el.cy]])
        else:
            bi = el.integrals
            m = scaled(el.mass_scale, bi.mass)
            qb = [q[k] for k in el.coords]
            S_x = (bi.S1 - linear_form(bi.G1, _pair_products(bi, qb)) / 2 if bi.foreshortening
                   else bi.S1)
            c = scaled(el.mass_scale, ops.matrix(
                [[S_x], [sum(float(a) * x for a, x in zip(bi.s, qb))]]))
        first = m * body.p + _rotate(ops, body.phi, c)
        V = V - (gx * first[0] + gy * first[1])
    return V


def rigid_forward_kinematics(ops, kin: ChainKinematics):
    """rho = (x, y, phi) of the end effector."""
    return ops.vstack(kin.ee_position, ops.matrix([[kin.ee_angle]]))
