"""The CasADi path of the model: T by velocity propagation, M, h, C and the rigid robot by AD.

With p = dT/dqd and T = 1/2 qd^T M qd,
    M = dp/dqd,  h = C qd = (dp/dq) qd - dT/dq,  C = 1/2 (Mdot + dp/dq - (dp/dq)^T),
the Christoffel-symbol matrix C_ij = sum_k Gamma_ijk qd_k contracted with qd before differentiating.
Every graph here grows linearly with the chain, so large arms derive in seconds.
"""
from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from . import formulation as fm
from . import spatial as sp_fm
from .arm_data import SPATIAL_TIPS, cubic_foreshortening
from .spatial_beam import bending_pairs


class SXModel:
    """CasADi SX symbols, expressions and Functions of one Model (the fast path)."""


def lagrangian_terms(T, q, qd):
    """(M, h, C) from the kinetic energy by AD (module docstring)."""
    p = ca.gradient(T, qd)
    M = ca.jacobian(p, qd)
    dp_dq = ca.jacobian(p, q)
    h = ca.jtimes(p, q, qd) - ca.gradient(T, q)
    C = 0.5 * (ca.jtimes(M, q, qd) + dp_dq - dp_dq.T)
    return M, h, C


def inverse_dynamics(T, q, qd, v, a):
    """M(q) a + C(q, qd) v from T without forming M or C:
    M a = d(dT/dqd)/dqd . a, and C v = 1/2 [d(M v)/dq qd + d(M qd)/dq v - grad_q(qd^T M v)]."""
    p = ca.gradient(T, qd)            # = M qd
    Mv = ca.jtimes(p, qd, v)
    Ma = ca.jtimes(p, qd, a)
    Cv = 0.5 * (ca.jtimes(Mv, q, qd) + ca.jtimes(p, q, v) - ca.gradient(ca.dot(qd, Mv), q))
    return Ma + Cv


def _tip_from_beam_tips(model, theta):
    """(tips, rho): the end-effector pose from the joint angles and each beam's tip deflection
    and slope tips = (u_L, u'_L) per beam, as strain gauges measure them (section 7.1): every
    beam becomes a two-coordinate element whose tip is its own coordinates (its foreshortening
    that of the cubic through them, as _tip_integrals')."""
    nj, nb = model.nj, len(model.beam_names)
    tips = ca.SX.sym("tips", 2 * nb)
    elements, k = [], 0
    for el in model.elements():
        if isinstance(el, fm.BeamElement):
            bi = dataclasses.replace(el.integrals, psi_tip=[1.0, 0.0], slope_tip=[0.0, 1.0])
            if bi.foreshortening:   # that of eq. 51's cubic through the tip values, as spatial
                Q = cubic_foreshortening(bi.length)
                bi = dataclasses.replace(bi, pairs=bending_pairs(2, 0), G_tip_matrix=Q,
                                         G_tip=np.array([Q[0, 0], 2 * Q[0, 1], Q[1, 1]]))
            el = fm.BeamElement(bi, (nj + 2 * k, nj + 2 * k + 1))
            k += 1
        elements.append(el)
    kin = fm.chain_kinematics(fm.CasadiOps, elements, ca.vertcat(theta, tips), nj + 2 * nb,
                              model.ee_offset)
    return tips, fm.rigid_forward_kinematics(fm.CasadiOps, kin)


def _tip_integrals(bi):
    """A spatial beam as a five-coordinate element whose tip values are its coordinates (v_L,
    v'_L, w_L, w'_L, phi_L), zero coefficients for a family it lacks. Its foreshortening, which
    the tips alone do not fix, is that of eq. 51's cubic through them (cubic_foreshortening):
    exact for a cubic deflection."""
    y, z, t = bi.ny > 0, bi.nz > 0, bi.nt > 0
    out = dict(ny=2, nz=2, nt=1, psi_y_tip=[float(y), 0.0], slope_y_tip=[0.0, float(y)],
               psi_z_tip=[float(z), 0.0], slope_z_tip=[0.0, float(z)], chi_tip=[float(t)])
    if bi.foreshortening:
        Q = cubic_foreshortening(bi.length)
        G = np.zeros((4, 4))
        G[:2, :2] = Q if y else 0.0
        G[2:, 2:] = Q if z else 0.0
        pairs = bending_pairs(2, 2)
        out.update(pairs=pairs, G_tip_matrix=G,
                   G_tip=np.array([G[i, j] * (1.0 if i == j else 2.0) for i, j in pairs]))
    return dataclasses.replace(bi, **out)


def _transform_from_beam_tips(model, theta):
    """(tips, T): the end effector's 4 x 4 transform from the joint angles and each beam's tip
    values tips = (v_L, v'_L, w_L, w'_L, phi_L) per beam, as the gauges give them."""
    nj, nb = model.nj, len(model.beam_names)
    tips = ca.SX.sym("tips", SPATIAL_TIPS * nb)
    elements, k = [], 0
    for el in model.elements():
        if isinstance(el, sp_fm.SpatialBeam):
            first = nj + SPATIAL_TIPS * k
            el = sp_fm.SpatialBeam(_tip_integrals(el.integrals),
                                   tuple(range(first, first + SPATIAL_TIPS)))
            k += 1
        elements.append(el)
    kin = sp_fm.chain_kinematics(fm.CasadiOps, elements, ca.vertcat(theta, tips),
                                 nj + SPATIAL_TIPS * nb, model.ee_offset)
    p, R = sp_fm.forward_kinematics(fm.CasadiOps, kin)
    return tips, ca.vertcat(ca.horzcat(R, p), ca.horzcat(0, 0, 0, 1))


def _rigid_gravity(model, kin, theta):
    """g_theta(theta) = dV_g/dtheta of the rigid robot whose chain kinematics are `kin` (zero
    without gravity)."""
    if not model.spec.has_gravity:
        return ca.SX(model.nj, 1)
    Vg = model.formulation.gravity_potential(fm.CasadiOps, kin, theta, model.gravity_vector)
    return ca.gradient(Vg, theta)


def _pose(model, kin):
    """(rho, tip transform): the planar pose (x, y, phi) (None for a spatial arm) and the 4 x 4
    homogeneous transform of the end effector."""
    if model.planar:
        rho = fm.rigid_forward_kinematics(fm.CasadiOps, kin)
        c, s = ca.cos(rho[2]), ca.sin(rho[2])
        return rho, ca.vertcat(ca.horzcat(c, -s, 0, rho[0]), ca.horzcat(s, c, 0, rho[1]),
                               ca.horzcat(0, 0, 1, 0), ca.horzcat(0, 0, 0, 1))
    p, R = sp_fm.forward_kinematics(fm.CasadiOps, kin)
    return None, ca.vertcat(ca.horzcat(R, p), ca.horzcat(0, 0, 0, 1))


def build_sx(model, P=None) -> SXModel:
    """The CasADi path: T by velocity propagation (formulation.kinetic_energy), everything else by
    AD of it; kinematics by the Jacobian recursion. Independent of the sympy path's assembly of M.
    With P (an SX column of the runtime values, Model.runtime) every expression is a function of
    it too, and `functions` is not built (its users evaluate the spec's model)."""
    sx = SXModel()
    form = model.formulation
    n, nj = model.n, model.nj
    q, qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)
    elements = model.elements(P)
    T = form.kinetic_energy(fm.CasadiOps, elements, q, qd)
    M, h, C = lagrangian_terms(T, q, qd)
    kin = form.chain_kinematics(fm.CasadiOps, elements, q, n, model.ee_offset)
    Vg = form.gravity_potential(fm.CasadiOps, kin, q, model.gravity_vector)
    g = ca.gradient(Vg, q) if model.spec.has_gravity else ca.SX(n, 1)
    rho, tip_transform = _pose(model, kin)
    J = kin.ee_jacobian
    J_theta, J_e = J[:, :nj], J[:, nj:]
    Jdot_theta = ca.jtimes(J_theta, q, qd)

    theta, thetadot = ca.SX.sym("theta", nj), ca.SX.sym("thetadot", nj)
    v, a = ca.SX.sym("v", nj), ca.SX.sym("a", nj)
    alpha = ca.SX.sym("alpha", len(model.parameter_names))
    symbolic = model.rigid_elements([alpha[k] for k in range(alpha.numel())])
    Tr = form.kinetic_energy(fm.CasadiOps, symbolic, theta, thetadot)
    Mr, _, Cr = lagrangian_terms(Tr, theta, thetadot)
    gr = _rigid_gravity(model, form.chain_kinematics(fm.CasadiOps, symbolic, theta, nj,
                                                     model.ee_offset), theta)
    # = Y alpha, linear in alpha (eq. 47), with the rigid robot's gravity where the spec has it
    Y_alpha = inverse_dynamics(Tr, theta, thetadot, v, a) + gr
    Y = ca.jacobian(Y_alpha, alpha)

    # the rigid robot with the spec's parameter values: its inverse dynamics (eq. 47 at the known
    # alpha) and kinematics F_r(theta), J_theta(theta, 0) and its rate, for the controllers
    alpha_known = model.rigid_parameters(P)
    known = model.rigid_elements([alpha_known[k] for k in range(alpha.numel())])
    rigid = form.chain_kinematics(fm.CasadiOps, known, theta, nj, model.ee_offset)
    tau_rigid = inverse_dynamics(form.kinetic_energy(fm.CasadiOps, known, theta, thetadot),
                                 theta, thetadot, v, a) + _rigid_gravity(model, rigid, theta)
    J_r = rigid.ee_jacobian
    sx.F_r, sx.rigid_tip_transform = _pose(model, rigid)
    sx.J_r, sx.Jdot_r = J_r, ca.jtimes(J_r, theta, thetadot)
    sx.tau_rigid = tau_rigid
    sx.tips, sx.rho_from_tips = _tip_from_beam_tips(model, theta) if model.planar else \
        _transform_from_beam_tips(model, theta)     # spatial: the 4 x 4 transform

    sx.q, sx.qd, sx.theta, sx.thetadot, sx.v, sx.a, sx.alpha = q, qd, theta, thetadot, v, a, alpha
    sx.P = ca.SX.sym("p", 0) if P is None else P
    sx.K, sx.D = (ca.DM(x) for x in model.stiffness_damping()) if P is None \
        else model.stiffness_damping(P)
    sx.alpha_known = ca.DM(alpha_known) if P is None else alpha_known
    sx.tau = ca.SX.sym("tau", nj)
    sx.elements = elements   # the chain T was built from (forward_dynamics.articulated_route)
    sx.T, sx.M, sx.h, sx.C, sx.g, sx.rho = T, M, h, C, g, rho
    sx.tip_transform, sx.Vg = tip_transform, Vg
    sx.J_theta, sx.J_e, sx.Jdot_theta = J_theta, J_e, Jdot_theta
    sx.T_rigid, sx.M_rigid, sx.C_rigid, sx.g_rigid, sx.Y, sx.Y_alpha = Tr, Mr, Cr, gr, Y, Y_alpha
    if P is not None:
        sx.functions = None
        return sx
    F = ca.Function
    sx.functions = {
        "mass_matrix": F("mass_matrix", [q], [M]),
        "bias": F("bias", [q, qd], [h]),
        "coriolis": F("coriolis", [q, qd], [C]),
        "gravity": F("gravity", [q], [g]),
        "tip_transform": F("tip_transform", [q], [tip_transform]),
        "rigid_tip_transform": F("rigid_tip_transform", [theta], [sx.rigid_tip_transform]),
        "jacobians": F("jacobians", [q], [J_theta, J_e]),
        "jdot_theta": F("jdot_theta", [q, qd], [Jdot_theta]),
        "rigid_mass_matrix": F("rigid_mass_matrix", [theta, alpha], [Mr]),
        "rigid_coriolis": F("rigid_coriolis", [theta, thetadot, alpha], [Cr]),
        "rigid_gravity": F("rigid_gravity", [theta, alpha], [gr]),
        "rigid_regressor": F("rigid_regressor", [theta, thetadot, v, a], [Y]),
    }
    if rho is not None:
        sx.functions["tip_pose"] = F("tip_pose", [q], [rho])
    return sx
