"""An independent reference model of a flexarm spec, for the tests and `flexarm verify`.

It shares no derivation code with flexarm.model: it reads the Spec dataclasses and nothing else.
* Shape functions in the textbook form psi = N [cosh bx - cos bx - s (sinh bx - sin bx)]
  (docs/physics.md), roots of the frequency equation found here with scipy, s from the
  tip-moment condition, N by quadrature; the polynomial family x^(k+1)/L^(k+1). (Adequate for the
  few modes of the bundled specs: bL < 20, where the textbook form does not yet cancel.)
* Every material point's world position by direct forward kinematics (a beam's axis shortened
  by u_f(x) = -1/2 int_0^x u'^2 where the spec asks for foreshortening, by a nested quadrature);
  velocities by CasADi's forward-mode AD; each beam's kinetic energy by Gauss-Legendre quadrature of 1/2 rhoA |v|^2,
  each rigid body's from its (m, c, I) in the world frame.
* M = Hessian of T in qd, h = d/dt(dT/dqd)|qdd=0 - dT/dq by AD, K = Hessian of the quadrature
  of 1/2 EI u''^2, g = gradient of the gravity potential, J = Jacobian of rho.
"""
from __future__ import annotations

import casadi as ca
import numpy as np
from numpy.polynomial.legendre import leggauss
from scipy.linalg import eigh
from scipy.optimize import brentq

from flexarm.spec import FlexibleBody, Joint

QUAD = 60  # Gauss-Legendre points per beam


def _freq_eq(lam, mu, j):
    c, s, ch, sh = np.cos(lam), np.sin(lam), np.cosh(lam), np.sinh(lam)
    return (1 + c * ch + mu * lam * (c * sh - s * ch) - j * lam**3 * (s * ch + c * sh)
            + mu * j * lam**4 * (1 - c * ch))


def _roots(n, mu, j):
    grid = np.linspace(1e-6, (n + 1.5) * np.pi, 40000)
    vals = _freq_eq(grid, mu, j)
    idx = np.nonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))[0][:n]
    return [brentq(_freq_eq, grid[i], grid[i + 1], args=(mu, j), xtol=1e-15) for i in idx]


class _Shape:
    """psi_k(x) as CasADi-compatible callables (value and second derivative via AD)."""

    def __init__(self, body: FlexibleBody, tip_mass, tip_inertia):
        L, n = body.length, body.modes
        self.L, self.n = L, n
        self.family = body.flexible.shape
        if self.family == "polynomial":
            return
        mu, j = ((tip_mass / body.mass, tip_inertia / (body.mass * L * L))
                 if self.family == "clamped_mass" else (0.0, 0.0))
        self.terms = []
        x, w = _nodes(L)
        for lam in _roots(n, mu, j):
            ch, c, sh, s = np.cosh(lam), np.cos(lam), np.sinh(lam), np.sin(lam)
            k3 = j * lam**3
            ratio = ((ch + c) - k3 * (sh + s)) / ((sh + s) - k3 * (ch - c))
            beta = lam / L
            vals = (np.cosh(beta * x) - np.cos(beta * x)
                    - ratio * (np.sinh(beta * x) - np.sin(beta * x)))
            norm = np.sqrt(np.dot(w, vals**2) / L)
            self.terms.append((beta, ratio, 1.0 / norm))

    def psi(self, x):
        """List of psi_k(x) for a CasADi or float x."""
        if self.family == "polynomial":
            return [(x / self.L) ** (k + 2) for k in range(self.n)]
        return [N * (ca.cosh(b * x) - ca.cos(b * x) - r * (ca.sinh(b * x) - ca.sin(b * x)))
                for b, r, N in self.terms]


def _nodes(L):
    t, w = leggauss(QUAD)
    return 0.5 * L * (t + 1), 0.5 * L * w


def _axial_shortening(d1, qb):
    """x -> u_f(x) = -1/2 int_0^x u'^2 ds = -1/2 q_b^T G(x) q_b, u' = psi'(s)^T q_b: the
    foreshortening of the beam's axis, G(x) = int_0^x psi' psi'^T by a Gauss-Legendre rule on
    [0, x] (the integrand is smooth on it)."""
    def u_f(x):
        s, w = _nodes(x)
        slopes = [np.array(d1(si)).ravel() for si in s]
        G = sum(wi * np.outer(sl, sl) for wi, sl in zip(w, slopes))
        return -0.5 * ca.dot(qb, ca.DM(G) @ qb)
    return u_f


def _rot(phi):
    return ca.vertcat(ca.horzcat(ca.cos(phi), -ca.sin(phi)), ca.horzcat(ca.sin(phi), ca.cos(phi)))


def _straight_outboard(items, payload):
    """Mass and inertia about the start of `items` of everything in it, held straight, joints at 0."""
    m = inertia = 0.0
    x = 0.0
    y = 0.0
    for e in items:
        if isinstance(e, Joint):
            continue
        if isinstance(e, FlexibleBody):
            bm, cx, cy, bi, (ax, ay) = e.mass, e.mass * e.length / 2, 0.0, e.mass * e.length**2 / 3, (e.length, 0.0)
        else:
            bm, cx, cy, bi = e.mass, e.first_moment, e.first_moment_y, e.inertia
            ax, ay = e.offset if e.offset is not None else (e.length, 0.0)
        m += bm
        inertia += bi + 2 * (x * cx + y * cy) + bm * (x * x + y * y)
        x, y = x + ax, y + ay
    m += payload.mass
    inertia += (payload.inertia + 2 * (x * payload.first_moment + y * payload.first_moment_y)
                + payload.mass * (x * x + y * y))
    return m, inertia


class ReferenceModel:
    def __init__(self, spec):
        self.spec = spec
        joints = spec.joints
        self.nj = len(joints)
        self.ne = sum(b.modes for b in spec.beams)
        n = self.n = self.nj + self.ne
        q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
        T = 0
        V_el = 0
        first_moment = ca.SX.zeros(2, 1)    # world first moment, for gravity
        p, phi = ca.SX.zeros(2, 1), 0
        ji, ei = 0, self.nj
        chain = list(spec.chain)
        self.beam_blocks = []
        for k, e in enumerate(chain):
            if isinstance(e, Joint):
                T += 0.5 * e.rotor_inertia * qd[ji] ** 2
                phi = phi + q[ji]
                ji += 1
                continue
            R = _rot(phi)
            pdot = ca.jtimes(p, q, qd)
            phidot = ca.jtimes(phi, q, qd) if isinstance(phi, ca.SX) else 0
            if isinstance(e, FlexibleBody):
                tm, ti = _straight_outboard(chain[k + 1:], spec.payload)
                shape = _Shape(e, tm, ti)
                qb = q[ei:ei + e.modes]
                xs, ws = _nodes(e.length)
                rho_a = e.mass / e.length
                xsym = ca.SX.sym("x")
                psi_expr = ca.vertcat(*shape.psi(xsym))
                psi_fn = ca.Function("psi", [xsym], [psi_expr])
                d2 = ca.Function("psi2", [xsym], [ca.jacobian(ca.jacobian(psi_expr, xsym), xsym)])
                d1 = ca.Function("psi1", [xsym], [ca.jacobian(psi_expr, xsym)])
                Mb = np.zeros((e.modes, e.modes))
                Kb = np.zeros((e.modes, e.modes))
                axial = _axial_shortening(d1, qb) if e.foreshortening else (lambda x: 0)
                for xg, wg in zip(xs, ws):
                    psi = psi_fn(xg)
                    u = ca.dot(psi, qb)
                    r = p + R @ ca.vertcat(xg + axial(xg), u)
                    v = ca.jtimes(r, q, qd)
                    T += 0.5 * rho_a * wg * ca.dot(v, v)
                    first_moment += rho_a * wg * r
                    curv = ca.dot(d2(xg), qb)
                    V_el += 0.5 * e.flexible.EI * wg * curv**2
                    pv, p2 = np.array(psi).ravel(), np.array(d2(xg)).ravel()
                    Mb += rho_a * wg * np.outer(pv, pv)
                    Kb += e.flexible.EI * wg * np.outer(p2, p2)
                w2, Phi = eigh(Kb, Mb)
                MPhi = Mb @ Phi
                Db = MPhi @ np.diag(2 * e.flexible.damping_ratio * np.sqrt(w2)) @ MPhi.T
                self.beam_blocks.append((slice(ei, ei + e.modes), Kb, Db))
                uL = ca.dot(psi_fn(e.length), qb)
                slope = ca.dot(d1(e.length), qb)
                p = p + R @ ca.vertcat(e.length + axial(e.length), uL)
                phi = phi + slope
                ei += e.modes
            else:
                c = ca.vertcat(e.first_moment, e.first_moment_y)
                T += (0.5 * e.mass * ca.dot(pdot, pdot)
                      + phidot * ca.dot(pdot, _perp(R @ c)) + 0.5 * e.inertia * phidot**2)
                first_moment += e.mass * p + R @ c
                off = e.offset if e.offset is not None else (e.length, 0.0)
                p = p + R @ ca.vertcat(*off)
        pl = spec.payload
        R = _rot(phi)
        pdot = ca.jtimes(p, q, qd)
        phidot = ca.jtimes(phi, q, qd)
        c = ca.vertcat(pl.first_moment, pl.first_moment_y)
        T += 0.5 * pl.mass * ca.dot(pdot, pdot) + phidot * ca.dot(pdot, _perp(R @ c)) \
            + 0.5 * pl.inertia * phidot**2
        first_moment += pl.mass * p + R @ c
        ee = p + R @ ca.vertcat(*spec.end_effector.offset)
        rho = ca.vertcat(ee, phi)
        gvec = ca.vertcat(*spec.gravity)
        Vg = -ca.dot(gvec, first_moment)
        M = ca.hessian(T, qd)[0]
        dp_qd = ca.jtimes(ca.gradient(T, qd), q, qd)
        dT_dq = ca.gradient(T, q)
        h = dp_qd - dT_dq
        # h = C qd can cancel to far below its terms (a matrix-vector product is only
        # backward-stable; the pendulum's h = 0 comes out of this model as 1e-17 rounding), so
        # its error is measured against the size of the terms it is made of: ||C|| ||qd|| with
        # C = 1/2 (Mdot + dp/dq - dp/dq^T) of this model's own M, plus ||M|| ||qd||^2
        dp_dq = ca.jacobian(ca.gradient(T, qd), q)
        C = 0.5 * (ca.jtimes(M, q, qd) + dp_dq - dp_dq.T)
        h_scale = ca.norm_fro(C) * ca.norm_2(qd) + ca.norm_fro(M) * ca.dot(qd, qd)
        J = ca.jacobian(rho, q)
        Jdot = ca.jtimes(J, q, qd)
        self._f = ca.Function("ref", [q, qd], [M, h, rho, J, ca.gradient(Vg, q), T, Vg, h_scale,
                                                Jdot, V_el])
        self.K = np.zeros((n, n))
        self.D = np.zeros((n, n))
        for sl, Kb, Db in self.beam_blocks:
            self.K[sl, sl] = Kb
            self.D[sl, sl] = Db
        self.K_from_energy = np.array(ca.Function("K", [q], [ca.hessian(V_el, q)[0]])(np.zeros(n)))

    def evaluate(self, q, qd):
        """dict of M, h, rho, J_theta, J_e, Jdot_theta, g, T, V (elastic + gravity), Vg and
        h_scale (above) at (q, qd)."""
        M, h, rho, J, g, T, Vg, hs, Jdot, Ve = (np.array(x) for x in self._f(q, qd))
        return {"M": M, "h": h.ravel(), "rho": rho.ravel(), "J_theta": J[:, :self.nj],
                "J_e": J[:, self.nj:], "g": g.ravel(), "T": T.item(), "Vg": Vg.item(),
                "h_scale": hs.item(), "Jdot_theta": Jdot[:, :self.nj], "V": Ve.item() + Vg.item()}


def _perp(v):
    """k x v for a planar v."""
    return ca.vertcat(-v[1], v[0])
