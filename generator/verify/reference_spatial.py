"""An independent reference model of a spatial flexarm spec (CONVENTIONS section 7), for the tests.

It shares no derivation code with flexarm.model or flexarm.spec.geometry: it reads the Spec
dataclasses (flexarm.spec.types) and nothing else, and writes its own rotations, shape functions,
tip-load lumping, quadrature and energies. Everything is taken literally from CONVENTIONS 7:

* Joint j: R_out = R_in Rot(unit axis, theta_j) (Rodrigues), the origin unchanged; rotor energy
  1/2 I_r thetadot_j^2.
* Rigid body (m, s, I_o about the frame origin, in the body frame): the next frame at o + R offset,
  rotation R Rz(yaw) Ry(pitch) Rx(roll) (URDF rpy). T = 1/2 m |odot|^2 + odot.(omega x R s)
  + 1/2 omega^T (R I_o R^T) omega, which is 1/2 int |odot + omega x R r|^2 dm written out.
* Beam: the point at x is o + R (x + u_f(x), v(x), w(x)), v = psi_y^T q_y, w = psi_z^T q_z,
  u_f(x) = -1/2 int_0^x (v'^2 + w'^2) ds if foreshortening is on (a nested Gauss rule on [0, x]),
  twist phi = chi^T q_t. T = 1/2 int rhoA |pdot|^2 + 1/2 int rhoJ_p (omega_x + phidot)^2 (the
  second only for a beam that has `torsion`), by Gauss-Legendre quadrature on the material points
  (the velocity of each point by CasADi forward AD). V_el = 1/2 EI int v''^2 + 1/2 EI_z int w''^2
  + 1/2 GJ int phi'^2. The next frame: o + R (L + u_f(L), v(L), w(L)), rotation
  R Rz(v'(L)) Ry(-w'(L)) Rx(phi(L)).
* Payload at the last frame (as a rigid body); end effector at the payload origin
  + R_payload offset3, oriented as the payload frame.
* Gravity: V_g = -g . (sum of the first moments in the base frame), i.e. -int rhoA g.p dx per beam
  and -g.(m o + R s) per rigid body and the payload.
* q = col(theta, q_e), q_e per beam from the base: q_y, then q_z, then q_t, mode 1 first.
* M = Hessian of T in qd; h = C qd = d/dq(dT/dqd) qd - dT/dq (qdd = 0); g = dV_g/dq;
  K = the quadrature of the elastic energy's Hessian (per family int EI psi'' psi''^T, int GJ
  chi' chi'^T); D per beam and family M_f Phi diag(2 zeta w) Phi^T M_f (CONVENTIONS 3 and 7).
* J: linear rows = d(ee point)/dq; angular rows from omega = vee(Rdot R^T) with Rdot the AD
  directional derivative of the end-effector rotation along qd (omega is linear in qd).

Shape functions (CONVENTIONS 2 and 7). Bending: `polynomial` (x/L)^(k+1); `clamped_free` and
`clamped_mass` cosh bx - cos bx - s (sinh bx - sin bx), normalised to int psi^2 = L with
psi''(0) > 0. They are evaluated here in an overflow- and cancellation-free form (the growing
exponential written as e^{b(x - L)} times a coefficient computed without subtracting nearly equal
numbers), so high modes stay accurate. The roots lambda = bL solve the tip-loaded frequency
equation of CONVENTIONS 2, scaled by 2 e^{-lambda} so it neither overflows nor loses precision.
Torsion: `polynomial` (x/L)^k; `clamped_free` sqrt(2) sin((2k-1) pi x/(2L)); `clamped_mass`
c_k sin(b_k x) with b_k L tan(b_k L) = rhoJ_p L / J_t, solved as J_t lam sin(lam) = rhoJ_p L
cos(lam) in ((k-1) pi, (k-1/2) pi), c_k from the closed-form int sin^2 = L/2 - sin(2bL)/(4b).

Tip load of a `clamped_mass` beam: everything outboard (later bodies and the payload) lumped
rigidly in the straight pose (joints at 0, beams straight, rigid offsets and rotations applied): its
mass and its inertia tensor about the beam tip frame's origin, in the tip frame's axes (parallel
axis theorem with the bodies' first moments); rotors excluded, the load's first moment neglected in
the frequency equation. y-bending uses the zz entry, z-bending the yy entry, torsion the xx entry.
A straight beam lumped rigidly: m, first moment (mL/2, 0, 0), inertia diag(rhoJ_p L if it
twists else 0, mL^2/3, mL^2/3) about its root.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.linalg import eigh
from scipy.optimize import brentq

from flexarm.spec.types import FlexibleBody, Joint, RigidBody

QUAD = 60          # Gauss-Legendre points per beam (outer rule), more for high modes (below)
QUAD_INNER = 60    # points of the nested rule on [0, x] for the foreshortening integral
QUAD_NORM = 400    # points for the shape normalisation integrals


# ---------------------------------------------------------------------------------------------
# quadrature
def gauss(a, b, n):
    """Nodes and weights of the n-point Gauss-Legendre rule on [a, b]."""
    t, w = leggauss(n)
    return a + 0.5 * (b - a) * (t + 1.0), 0.5 * (b - a) * w


# ---------------------------------------------------------------------------------------------
# rotations (CasADi-or-float arguments)
def rodrigues(axis, angle):
    """Rot(axis, angle) = 1 + sin(a) [k]x + (1 - cos(a)) [k]x^2, k a unit 3-vector (floats)."""
    kx, ky, kz = axis
    K = ca.SX(np.array([[0.0, -kz, ky], [kz, 0.0, -kx], [-ky, kx, 0.0]]))
    return ca.SX.eye(3) + ca.sin(angle) * K + (1 - ca.cos(angle)) * (K @ K)


def rot_x(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))


def rot_y(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))


def rot_z(a):
    c, s = ca.cos(a), ca.sin(a)
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


def rpy(roll, pitch, yaw):
    """URDF's origin rpy: Rz(yaw) Ry(pitch) Rx(roll)."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def np_rpy(roll, pitch, yaw):
    return np.array(ca.DM(rpy(roll, pitch, yaw)), dtype=float)


def vee(S):
    """The vector of a (numerically) skew matrix, from its antisymmetric part."""
    return 0.5 * ca.vertcat(S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1])


# ---------------------------------------------------------------------------------------------
# bending shape functions
def _bending_equation(lam, mu, j):
    """CONVENTIONS 2's frequency equation times 2 e^{-lam} (ch, sh -> 1 +- e^{-2 lam})."""
    c, s = np.cos(lam), np.sin(lam)
    em, e2 = np.exp(-lam), np.exp(-2 * lam)
    ch2, sh2 = 1 + e2, 1 - e2            # 2 e^{-lam} cosh, 2 e^{-lam} sinh
    return (2 * em + c * ch2 + mu * lam * (c * sh2 - s * ch2) - j * lam**3 * (s * ch2 + c * sh2)
            + mu * j * lam**4 * (2 * em - c * ch2))


def bending_roots(n, mu=0.0, j=0.0):
    """The n lowest positive roots lambda_k of the tip-loaded clamped beam's equation."""
    def f(lam):
        # divided by a positive polynomial so the scan's magnitudes stay moderate
        return _bending_equation(lam, mu, j) / (1 + mu * lam + j * lam**3 + mu * j * lam**4)
    roots, hi, step = [], (n + 1.5) * np.pi, 1e-3
    grid = np.arange(1e-6, hi + step, step)
    vals = f(grid)
    for i in np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0]:
        roots.append(brentq(f, grid[i], grid[i + 1], xtol=1e-15, rtol=4 * np.finfo(float).eps))
        if len(roots) == n:
            break
    if len(roots) < n:
        raise ValueError(f"found only {len(roots)} of {n} bending roots (mu={mu}, j={j})")
    return roots


class BendingShapes:
    """psi_k, psi_k', psi_k'' (k = 1..n) of one bending family, numeric in x (numpy arrays)."""

    def __init__(self, family, L, n, rho_a=None, tip_mass=0.0, tip_inertia=0.0):
        self.family, self.L, self.n = family, L, n
        if family == "polynomial":
            return
        if family == "clamped_mass":
            mu, j = tip_mass / (rho_a * L), tip_inertia / (rho_a * L**3)
        else:
            mu, j = 0.0, 0.0
        self.lambdas = bending_roots(n, mu, j)
        self.terms = []
        for lam in self.lambdas:
            c, s, em = np.cos(lam), np.sin(lam), np.exp(-lam)
            k3 = j * lam**3
            # s_k from the tip moment condition (the same expression as the textbook
            # ratio ((ch + c) - k3 (sh + s)) / ((sh + s) - k3 (ch - c)), with ch, sh scaled by
            # 2 e^{-lam}: numerator and denominator both multiplied by 2 e^{-lam})
            num = (1 + em**2 + 2 * c * em) - k3 * (1 - em**2 + 2 * s * em)
            den = (1 - em**2 + 2 * s * em) - k3 * (1 + em**2 - 2 * c * em)
            r = num / den
            # cosh bx - r sinh bx = a e^{b(x-L)} + (1 + r)/2 e^{-bx} with
            # a = (1 - r) e^{lam} / 2 = (den - num) / (2 den e^{-lam}); den - num has no
            # cancellation: (1 + k3)(-2 e^{-2 lam}) + 2 e^{-lam} ((s - c) + k3 (s + c))
            a = (-(1 + k3) * 2 * em**2 + 2 * em * ((s - c) + k3 * (s + c))) / (2 * den * em)
            beta = lam / L
            self.terms.append([beta, r, a, 1.0])
        x, w = gauss(0.0, L, QUAD_NORM)
        vals = self.values(x)[0]
        for k, t in enumerate(self.terms):
            t[3] = 1.0 / np.sqrt(np.dot(w, vals[k] ** 2) / L)   # int psi^2 = L

    def values(self, x):
        """(psi, psi', psi''), each n x len(x)."""
        x = np.atleast_1d(np.asarray(x, float))
        if self.family == "polynomial":
            L = self.L
            p = [np.array([(x / L) ** (k + 1) for k in range(1, self.n + 1)]),
                 np.array([(k + 1) * x**k / L ** (k + 1) for k in range(1, self.n + 1)]),
                 np.array([(k + 1) * k * x ** (k - 1) / L ** (k + 1) for k in range(1, self.n + 1)])]
            return tuple(p)
        out = np.zeros((3, self.n, x.size))
        for k, (b, r, a, N) in enumerate(self.terms):
            grow, decay = a * np.exp(b * (x - self.L)), 0.5 * (1 + r) * np.exp(-b * x)
            cs, sn = np.cos(b * x), np.sin(b * x)
            out[0, k] = N * (grow + decay - cs + r * sn)
            out[1, k] = N * b * (grow - decay + sn + r * cs)
            out[2, k] = N * b * b * (grow + decay + cs - r * sn)
        return out[0], out[1], out[2]


# ---------------------------------------------------------------------------------------------
# torsion shape functions
def torsion_roots(n, ratio_inv):
    """lam_k, k = 1..n, of lam tan(lam) = rhoJ_p L / J_t written as
    J_t' lam sin(lam) - cos(lam) = 0 with J_t' = J_t / (rhoJ_p L) = ratio_inv; J_t' = 0 is the
    clamped-free shaft, lam_k = (2k - 1) pi / 2. Root k lies in ((k - 1) pi, (k - 1/2) pi]."""
    if ratio_inv == 0.0:
        return [(2 * k - 1) * np.pi / 2 for k in range(1, n + 1)]
    f = lambda lam: ratio_inv * lam * np.sin(lam) - np.cos(lam)  # noqa: E731
    return [brentq(f, (k - 1) * np.pi, (k - 0.5) * np.pi, xtol=1e-15, rtol=4 * np.finfo(float).eps)
            for k in range(1, n + 1)]


class TorsionShapes:
    """chi_k, chi_k' (k = 1..n), numeric in x."""

    def __init__(self, family, L, n, rho_j=None, tip_inertia=0.0):
        self.family, self.L, self.n = family, L, n
        if family == "polynomial":
            return
        jt = tip_inertia / (rho_j * L) if family == "clamped_mass" else 0.0
        self.lambdas = torsion_roots(n, jt)
        self.terms = []
        for lam in self.lambdas:
            b = lam / L
            if family == "clamped_free":
                c = np.sqrt(2.0)          # CONVENTIONS' form, exactly
            else:
                c = np.sqrt(L / (L / 2 - np.sin(2 * lam) / (4 * b)))   # int c^2 sin^2 = L
            self.terms.append((b, c))

    def values(self, x):
        """(chi, chi'), each n x len(x)."""
        x = np.atleast_1d(np.asarray(x, float))
        if self.family == "polynomial":
            L = self.L
            return (np.array([(x / L) ** k for k in range(1, self.n + 1)]),
                    np.array([k * x ** (k - 1) / L**k for k in range(1, self.n + 1)]))
        chi = np.array([c * np.sin(b * x) for b, c in self.terms])
        dchi = np.array([c * b * np.cos(b * x) for b, c in self.terms])
        return chi, dchi


# ---------------------------------------------------------------------------------------------
# the straight-pose lumping of everything outboard of a beam (its tip load)
def _add_rigid(acc, p, R, m, s, I_o):
    """Add a body (m, first moment s and inertia I_o about its origin, both in its frame) whose
    frame is at p with rotation R (in the lumping frame) to acc = [m, I about the lumping origin].
    int (|p + r|^2 1 - (p + r)(p + r)^T) dm = R I_o R^T + m (|p|^2 1 - p p^T)
    + 2 (p . S) 1 - p S^T - S p^T, S = R s."""
    S = R @ s
    acc[0] += m
    acc[1] += (R @ I_o @ R.T + m * (p @ p * np.eye(3) - np.outer(p, p))
               + 2 * (p @ S) * np.eye(3) - np.outer(p, S) - np.outer(S, p))


def straight_beam_lump(beam):
    """(m, s, I about the root) of a beam held straight (CONVENTIONS / the brief)."""
    m, L = beam.mass, beam.length
    jx = beam.torsion.polar_inertia * L if beam.torsion is not None else 0.0
    return m, np.array([m * L / 2, 0.0, 0.0]), np.diag([jx, m * L * L / 3, m * L * L / 3])


def tip_load(outboard, payload):
    """(mass, 3x3 inertia about the beam tip origin in the tip axes) of the outboard chain held
    straight with every joint at 0, plus the payload; rotor inertias excluded."""
    acc = [0.0, np.zeros((3, 3))]
    p, R = np.zeros(3), np.eye(3)
    for e in outboard:
        if isinstance(e, Joint):
            continue                              # Rot(axis, 0) = 1, no offset; rotor excluded
        if isinstance(e, FlexibleBody):
            _add_rigid(acc, p, R, *straight_beam_lump(e))
            p = p + R @ np.array([e.length, 0.0, 0.0])
        else:
            _add_rigid(acc, p, R, e.mass, np.array(e.moment3, float), np.array(e.tensor, float))
            p = p + R @ np.array(e.attachment3, float)
            R = R @ np_rpy(*e.rotation3)
    _add_rigid(acc, p, R, payload.mass, np.array(payload.moment3, float),
               np.array(payload.tensor, float))
    return acc[0], acc[1]


def isolated_damping(Mf, Kf, zeta):
    """D_f = M_f Phi diag(2 zeta w_k) Phi^T M_f, (w^2, Phi) from K_f Phi = M_f Phi w^2 with
    Phi^T M_f Phi = 1 (CONVENTIONS 3)."""
    w2, Phi = eigh(Kf, Mf)
    MPhi = Mf @ Phi
    return MPhi @ np.diag(2 * zeta * np.sqrt(np.maximum(w2, 0.0))) @ MPhi.T


# ---------------------------------------------------------------------------------------------
class SpatialReferenceModel:
    """The reference model of a spec (planar or spatial). Attributes n, nj, ne; methods
    mass_matrix(q), bias(q, qd), gravity(q), stiffness(), damping(), tip_transform(q),
    jacobians(q) -> (J_theta, J_e) (6 rows: linear velocity of the end-effector point, then the
    end-effector frame's angular velocity, both in the base frame), energies(q, qd) ->
    (T, V_elastic, V_gravity). `shapes` lists, per beam, its family objects (for inspection)."""

    def __init__(self, spec):
        self.spec = spec
        chain = list(spec.chain)
        self.nj = sum(isinstance(e, Joint) for e in chain)
        self.ne = sum(e.modes for e in chain if isinstance(e, FlexibleBody))
        n = self.n = self.nj + self.ne
        q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)

        def rate(expr):
            """d/dt of an expression of q along qd (forward AD)."""
            return ca.jtimes(expr, q, qd)

        T = 0                       # kinetic energy
        first_moment = ca.SX.zeros(3, 1)   # sum of m p over all mass, base frame (for gravity)
        self.K = np.zeros((n, n))
        self.D = np.zeros((n, n))
        self.shapes = []
        p, R = ca.SX.zeros(3, 1), ca.SX.eye(3)   # current frame: origin and rotation
        ji, ei = 0, self.nj
        for index, e in enumerate(chain):
            if isinstance(e, Joint):
                T += 0.5 * e.rotor_inertia * qd[ji] ** 2
                R = R @ rodrigues(e.unit_axis, q[ji])
                ji += 1
                continue
            pdot, Rdot = rate(p), rate(R)
            omega = vee(Rdot @ R.T)           # the frame's angular velocity, base frame
            if isinstance(e, RigidBody):
                m, s, I_o = e.mass, ca.DM(e.moment3), ca.DM(np.array(e.tensor, float))
                T += (0.5 * m * ca.dot(pdot, pdot) + ca.dot(pdot, ca.cross(omega, R @ s))
                      + 0.5 * ca.dot(omega, R @ I_o @ R.T @ omega))
                first_moment += m * p + R @ s
                p = p + R @ ca.DM(e.attachment3)
                R = R @ rpy(*e.rotation3)
                continue
            # ---- a flexible beam
            L, rho_a = e.length, e.mass / e.length
            tm, tI = tip_load(chain[index + 1:], spec.payload)
            fy = BendingShapes(e.flexible.shape, L, e.flexible.modes, rho_a, tm, tI[2, 2])
            fz = (BendingShapes(e.bending_z.shape, L, e.bending_z.modes, rho_a, tm, tI[1, 1])
                  if e.bending_z is not None else None)
            tor = e.torsion
            ft = (TorsionShapes(tor.shape, L, tor.modes, tor.polar_inertia, tI[0, 0])
                  if tor is not None else None)
            self.shapes.append((fy, fz, ft))
            ny = e.flexible.modes
            nz = e.bending_z.modes if fz is not None else 0
            nt = tor.modes if ft is not None else 0
            qy = q[ei:ei + ny]
            qz = q[ei + ny:ei + ny + nz]
            qt = q[ei + ny + nz:ei + ny + nz + nt]
            # products of modes oscillate like cos(2 lambda x / L): 60 points resolve them to
            # rounding for lambda up to ~45; beyond, about 1.2 lambda + 10 points
            lam_max = max([0.0] + [max(f.lambdas) for f in (fy, fz, ft)
                                   if f is not None and f.family != "polynomial"])
            xs, ws = gauss(0.0, L, max(QUAD, int(1.2 * lam_max) + 10))

            def fore(x):
                """u_f(x) = -1/2 int_0^x (v'^2 + w'^2) ds, a nested Gauss rule on [0, x]."""
                if not e.foreshortening:
                    return 0
                si, wi = gauss(0.0, x, QUAD_INNER)
                dy = fy.values(si)[1]
                u = -0.5 * ca.dot(qy, ca.DM((dy * wi) @ dy.T) @ qy)
                if fz is not None:
                    dz = fz.values(si)[1]
                    u += -0.5 * ca.dot(qz, ca.DM((dz * wi) @ dz.T) @ qz)
                return u

            psy, dpsy, d2psy = fy.values(xs)
            psz, dpsz, d2psz = fz.values(xs) if fz is not None else (None,) * 3
            chi, dchi = ft.values(xs) if ft is not None else (None, None)
            omega_x = ca.dot(R[:, 0], omega)      # (R^T omega)_x: about the beam's own x
            for i, (x, w) in enumerate(zip(xs, ws)):
                v = ca.dot(ca.DM(psy[:, i]), qy)
                wz = ca.dot(ca.DM(psz[:, i]), qz) if fz is not None else 0
                rho = ca.vertcat(x + fore(x), v, wz)          # in the beam frame
                r = p + R @ rho
                rdot = pdot + Rdot @ rho + R @ rate(rho)
                T += 0.5 * rho_a * w * ca.dot(rdot, rdot)
                first_moment += rho_a * w * r
                if ft is not None:
                    phidot = ca.dot(ca.DM(chi[:, i]), qd[ei + ny + nz:ei + ny + nz + nt])
                    T += 0.5 * tor.polar_inertia * w * (omega_x + phidot) ** 2
            # stiffness and damping, family by family (isolated clamped beam)
            zeta = e.flexible.damping_ratio
            blocks = [(ny, rho_a * (psy * ws) @ psy.T, e.flexible.EI * (d2psy * ws) @ d2psy.T)]
            if fz is not None:
                blocks.append((nz, rho_a * (psz * ws) @ psz.T,
                               e.bending_z.EI * (d2psz * ws) @ d2psz.T))
            if ft is not None:
                blocks.append((nt, tor.polar_inertia * (chi * ws) @ chi.T,
                               tor.GJ * (dchi * ws) @ dchi.T))
            k0 = ei
            for nf, Mf, Kf in blocks:
                sl = slice(k0, k0 + nf)
                self.K[sl, sl] = Kf
                self.D[sl, sl] = isolated_damping(Mf, Kf, zeta)
                k0 += nf
            # the next frame: o + R (L + u_f(L), v(L), w(L)), R Rz(v'(L)) Ry(-w'(L)) Rx(phi(L))
            py, dpy, _ = fy.values(L)
            vL, slope_y = ca.dot(ca.DM(py[:, 0]), qy), ca.dot(ca.DM(dpy[:, 0]), qy)
            wL = slope_z = phiL = 0
            if fz is not None:
                pz, dpz, _ = fz.values(L)
                wL, slope_z = ca.dot(ca.DM(pz[:, 0]), qz), ca.dot(ca.DM(dpz[:, 0]), qz)
            if ft is not None:
                phiL = ca.dot(ca.DM(ft.values(L)[0][:, 0]), qt)
            p = p + R @ ca.vertcat(L + fore(L), vL, wL)
            R = R @ rot_z(slope_y) @ rot_y(-slope_z) @ rot_x(phiL)
            ei += e.modes
        # ---- payload at the last frame, end effector in it
        pl = spec.payload
        pdot, Rdot = rate(p), rate(R)
        omega = vee(Rdot @ R.T)
        s, I_o = ca.DM(pl.moment3), ca.DM(np.array(pl.tensor, float))
        T += (0.5 * pl.mass * ca.dot(pdot, pdot) + ca.dot(pdot, ca.cross(omega, R @ s))
              + 0.5 * ca.dot(omega, R @ I_o @ R.T @ omega))
        first_moment += pl.mass * p + R @ s
        ee = p + R @ ca.DM(spec.end_effector.offset3)
        Vg = -ca.dot(ca.DM(spec.gravity3), first_moment)
        # elastic energy from K (K itself is the quadrature of the energy's Hessian)
        qe = q[self.nj:]
        V_el = (0.5 * ca.dot(qe, ca.DM(self.K[self.nj:, self.nj:]) @ qe) if self.ne else
                ca.SX(0))

        M = ca.hessian(T, qd)[0]
        dT_dqd = ca.gradient(T, qd)
        h = ca.jtimes(dT_dqd, q, qd) - ca.gradient(T, q)     # d/dt(dT/dqd)|qdd=0 - dT/dq
        J = ca.vertcat(ca.jacobian(ee, q), ca.jacobian(omega, qd))
        pose = ca.vertcat(ca.horzcat(R, ee), ca.DM([[0, 0, 0, 1]]))
        self._M = ca.Function("M", [q], [M])
        self._h = ca.Function("h", [q, qd], [h])
        self._g = ca.Function("g", [q], [ca.gradient(Vg, q)])
        self._pose = ca.Function("pose", [q], [pose])
        self._J = ca.Function("J", [q], [ca.substitute(J, qd, ca.DM.zeros(n))
                                         if ca.depends_on(J, qd) else J])
        self._E = ca.Function("E", [q, qd], [T, V_el, Vg])

    # ------------------------------------------------------------------ numeric interface
    def mass_matrix(self, q):
        return np.array(self._M(q))

    def bias(self, q, qd):
        """h(q, qd) = C(q, qd) qd, gravity excluded."""
        return np.array(self._h(q, qd)).ravel()

    def gravity(self, q):
        """g(q) = dV_g/dq."""
        return np.array(self._g(q)).ravel()

    def stiffness(self):
        return self.K.copy()

    def damping(self):
        return self.D.copy()

    def tip_transform(self, q):
        """4 x 4 homogeneous transform of the end-effector frame in the base frame."""
        return np.array(self._pose(q))

    def jacobians(self, q):
        """(J_theta 6 x nj, J_e 6 x ne): rows 0-2 the end-effector point's linear velocity,
        rows 3-5 the end-effector frame's angular velocity, both in the base frame."""
        J = np.array(self._J(q))
        return J[:, :self.nj], J[:, self.nj:]

    def energies(self, q, qd):
        """(T, V_elastic, V_gravity)."""
        return tuple(float(v) for v in self._E(q, qd))
