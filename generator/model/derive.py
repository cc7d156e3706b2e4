"""Stage 2: `derive(spec) -> Model`, the equations of motion of the arm (docs/physics.md).

Two formulations of the same chain (formulation.py), on two backends, checked against each other:
* CasADi SX (sx.py), built eagerly: T by propagating velocities outwards, then M, h, C by automatic
  differentiation of T. The fast path behind `model.numeric()` and the code emitter: its graphs
  grow linearly with the chain, so a 33-coordinate arm derives in seconds.
* sympy, built on first access of a symbolic attribute (`model.M`, `model.C`, ...): the readable
  closed form, M = sum J_i^T M_i J_i assembled from each body's Jacobian.

On both, with p = dT/dqd = M qd and T = 1/2 qd^T M qd,
    h = C qd = (dp/dq) qd - dT/dq,
    C = 1/2 (Mdot + dp/dq - (dp/dq)^T),   Mdot = sum_k dM/dq_k qd_k,
which is the Christoffel-symbol matrix C_ij = sum_k Gamma_ijk qd_k, Gamma_ijk = 1/2 (dM_ij/dq_k
+ dM_ik/dq_j - dM_jk/dq_i), contracted with qd before differentiating (n^2 derivatives instead of
n^3). Mdot - 2C = (dp/dq)^T - dp/dq is skew-symmetric by construction.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from functools import cached_property
from typing import Optional

import casadi as ca
import numpy as np

from ..errors import SpecError
from ..spec import Joint, RigidBody, Spec
from ..spec.geometry import rpy_matrix
from ..spec.runtime import runtime_slices, runtime_values, with_values
from . import formulation as fm
from .formulation import sp   # sympy, loaded on first use
from . import spatial as sp_fm
from ..spec.structure import task_rows
from .analysis import arm_frequencies
from .arm_data import (ArmData, InverseKinematics, example_loop, example_start, gauge_beam,
                       inverse_kinematics, source_name, spatial_gauge_beam, task_space)
from .lumping import beam_tip_load, beam_tip_load3, rigid_links, rigid_links3
from .payload_dominated import payload_dominated
from .parameters import base_parameters, link_values, parameter_names, parameter_values
from .shapes import beam_integrals, damping_matrix, modal_damping, mode_shapes
from .spatial_beam import (family_damping, planar_foreshortening, spatial_beam_integrals,
                           torsion_shapes)
from .sx import build_sx

BASE_PARAMETER_SAMPLES = 40


class Model:
    """The derived model of one arm. Immutable: nothing here changes after `derive`.

    Sizes: nj joints, ne elastic coordinates, n = nj + ne; q = col(theta, q_e), joints first, then
    each beam's modes from the base (docs/physics.md)."""

    def __init__(self, spec: Spec, shapes_from: Optional[Spec] = None):
        t0 = time.perf_counter()
        self.spec = spec
        self.name = spec.name
        self.planar = spec.is_planar
        self.joint_names = [j.name for j in spec.joints]
        self.beam_names = [b.name for b in spec.beams]
        self.nj = len(self.joint_names)
        self.ne = sum(b.modes for b in spec.beams)
        self.n = self.nj + self.ne
        self.coordinate_names = [f"theta_{j}" for j in self.joint_names] + [
            name for b in spec.beams for name in _beam_coordinate_names(b, self.planar)]
        # the values that stay symbols of the emitted code (spec/runtime.py), flat in that order
        self.runtime = runtime_values(spec)
        self.runtime_defaults = np.array([v for r in self.runtime for v in r.values], dtype=float)

        # beams: shapes (those of `shapes_from`'s values where given: a runtime value's shapes
        # stay the spec's), modal integrals, K and D blocks
        shape_source = shapes_from or spec
        self.shapes, self.integrals, self.tip_loads = {}, {}, {}
        self.K = np.zeros((self.n, self.n))
        self.D = np.zeros((self.n, self.n))
        self.beam_coords, self.family_blocks = {}, []
        offset = self.nj
        for beam in spec.beams:
            shaped = next(b for b in shape_source.beams if b.name == beam.name)
            zeta = beam.flexible.damping_ratio
            if self.planar:
                load = beam_tip_load(shape_source, shaped)
                shapes = mode_shapes(beam.flexible.shape, beam.length, beam.modes,
                                     tip_mass=load.m, tip_inertia=load.Izz, beam_mass=shaped.mass)
                bi = beam_integrals(shapes, beam.mass, beam.flexible.EI)
                if beam.foreshortening:
                    bi = dataclasses.replace(bi, **planar_foreshortening(shapes, beam.mass))
                Kb, Db = bi.Kb, damping_matrix(bi, zeta)
                families = [(0, beam.modes, bi.Mpp, bi.Kb, "EI", beam.flexible.EI, True)]
            else:
                load = beam_tip_load3(shape_source, shaped)
                shapes = spatial_beam_shapes(shaped, load)
                bi = spatial_beam_integrals(
                    shapes["y"], shapes.get("z"), shapes.get("t"), beam.mass, beam.flexible.EI,
                    beam.bending_z.EI if beam.bending_z else 0.0,
                    beam.torsion.GJ if beam.torsion else 0.0,
                    beam.torsion.polar_inertia if beam.torsion else 0.0, beam.foreshortening)
                Kb, Db = bi.stiffness(), family_damping(bi, zeta)
                families = _spatial_family_blocks(beam, bi)
            sl = slice(offset, offset + beam.modes)
            self.K[sl, sl] = Kb
            self.D[sl, sl] = Db
            for start, stop, M0, K0, key, stiffness, mass_scaled in families:
                self.family_blocks.append(FamilyBlock(
                    beam.name, offset + start, offset + stop, M0, K0, f"{beam.name}.{key}",
                    stiffness, beam.mass if mass_scaled else None, zeta))
            self.shapes[beam.name], self.integrals[beam.name] = shapes, bi
            self.tip_loads[beam.name] = load
            self.beam_coords[beam.name] = tuple(range(sl.start, sl.stop))
            offset += beam.modes
        self.B = np.vstack([np.eye(self.nj), np.zeros((self.ne, self.nj))])

        self.parameter_names = parameter_names(self.nj, self.planar)
        self.parameter_values = parameter_values(spec)
        self.task = task_space(self.nj, self.planar, spec.task)
        self.timings = {"beams": time.perf_counter() - t0}

        t1 = time.perf_counter()
        self.sx = build_sx(self)
        self.timings["casadi"] = time.perf_counter() - t1

        t2 = time.perf_counter()
        self.base = _identify_base(self)
        self.timings["base_parameters"] = time.perf_counter() - t2

    @property
    def formulation(self):
        """The module that writes this chain's kinematics and energy: formulation (planar) or
        spatial."""
        return fm if self.planar else sp_fm

    # -- chain descriptions handed to the formulation -------------------------------------
    def runtime_entries(self, P=None) -> dict:
        """{key: [the entries of P]} of each runtime value; {} for P None (the spec's numbers)."""
        if P is None:
            return {}
        return {r.key: [P[i] for i in range(at.start, at.stop)]
                for r, at in runtime_slices(self.runtime)}

    def _mass_properties(self, owner, body, entries):
        """(m, first moment, inertia) of a rigid body or the payload: planar (m, (cx, cy), Izz),
        spatial (m, s (3), 3 x 3 tensor), each a runtime symbol where `entries` has one."""
        m = entries.get(f"{owner}.mass", [body.mass])[0]
        moment = entries.get(f"{owner}.first_moment")
        inertia = entries.get(f"{owner}.inertia")
        if self.planar:
            return (m, tuple(moment) if moment else (body.first_moment, body.first_moment_y),
                    inertia[0] if inertia else body.inertia)
        if inertia:
            xx, yy, zz, xy, xz, yz = inertia
            tensor = ((xx, xy, xz), (xy, yy, yz), (xz, yz, zz))
        else:
            tensor = body.tensor
        return m, tuple(moment) if moment else body.moment3, tensor

    def elements(self, P=None):
        """The flexible chain as formulation elements, with the payload as its last rigid body;
        with P (the runtime vector, CasADi SX) the runtime values are its entries."""
        entries = self.runtime_entries(P)
        out, k = [], 0
        for entry in self.spec.chain:
            if isinstance(entry, Joint):
                out.append(fm.JointElement(k, entry.rotor_inertia) if self.planar else
                           sp_fm.SpatialJoint(k, entry.unit_axis, entry.rotor_inertia))
                k += 1
            elif isinstance(entry, RigidBody):
                m, s, inertia = self._mass_properties(entry.name, entry, entries)
                out.append(fm.RigidElement(m, *s, inertia, entry.attachment) if self.planar else
                           sp_fm.SpatialRigid(m, s, inertia, entry.attachment3,
                                              sp_fm.rotation_numeric(rpy_matrix(entry.rotation3))))
            else:
                mass = entries.get(f"{entry.name}.mass")
                scale = mass[0] / entry.mass if mass else 1.0
                element = fm.BeamElement if self.planar else sp_fm.SpatialBeam
                out.append(element(self.integrals[entry.name], self.beam_coords[entry.name], scale))
        m, s, inertia = self._mass_properties("payload", self.spec.payload, entries)
        out.append(fm.RigidElement(m, *s, inertia, (0.0, 0.0)) if self.planar else
                   sp_fm.SpatialRigid(m, s, inertia))
        if self.planar:
            return fm.merged(out, fm.RigidElement, fm.merge_rigid)
        return fm.merged(out, sp_fm.SpatialRigid, sp_fm.merge_rigid)

    def stiffness_damping(self, P=None):
        """(K, D): numpy arrays for P None, else CasADi SX of the runtime vector P. With the
        shapes fixed each family's blocks scale exactly with its runtime values: K with its EI
        (or GJ), and D = M Phi diag(2 zeta w) Phi^T M with zeta sqrt(EI m), as M grows with the
        beam's mass m, Phi with 1 / sqrt(m) and w with sqrt(EI / m) (the torsion family's
        inertia rhoJ_p is not the beam's mass: its D scales with zeta sqrt(GJ))."""
        entries = self.runtime_entries(P)
        if not entries:
            return self.K.copy(), self.D.copy()
        K, D = ca.SX(ca.DM(self.K)), ca.SX(ca.DM(self.D))
        for b in self.family_blocks:
            stiffness = entries.get(b.stiffness_key)
            mass = entries.get(f"{b.beam}.mass") if b.mass is not None else None
            zeta = entries.get(f"{b.beam}.damping_ratio")
            if not (stiffness or mass or zeta):
                continue
            ks = stiffness[0] / b.stiffness if stiffness else 1.0
            ms = mass[0] / b.mass if mass else 1.0
            z = zeta[0] if zeta else b.zeta
            sl = slice(b.start, b.stop)
            K[sl, sl] = ks * ca.sparsify(ca.DM(b.K0))
            D[sl, sl] = z * ca.sqrt(ks * ms) * ca.sparsify(ca.DM(modal_damping(b.M0, b.K0, 1.0)))
        return K, D

    @cached_property
    def rigid_parameter_map(self):
        """(alpha_fixed, A) with alpha(p) = alpha_fixed + A p for the runtime vector p: the
        rigid-robot parameters are linear in every mass property (lumping.py sums them with
        parallel-axis shifts of fixed geometry), so the columns are exact differences."""
        zero = {r.key: (0.0,) * r.size for r in self.runtime}
        fixed = parameter_values(with_values(self.spec, zero))
        columns = []
        for r in self.runtime:
            for i in range(r.size):
                unit = dict(zero)
                unit[r.key] = tuple(1.0 if j == i else 0.0 for j in range(r.size))
                columns.append(parameter_values(with_values(self.spec, unit)) - fixed)
        A = np.column_stack(columns) if columns else np.zeros((len(fixed), 0))
        return fixed, A

    def rigid_parameters(self, p=None):
        """alpha at the runtime values p (numpy; default the spec's values), or as CasADi SX of a
        symbolic p."""
        fixed, A = self.rigid_parameter_map
        if p is None:
            return self.parameter_values.copy()
        if isinstance(p, (ca.SX, ca.MX)):
            return ca.DM(fixed) + ca.mtimes(ca.sparsify(ca.DM(A)), p)
        return fixed + A @ np.asarray(p, dtype=float)

    @cached_property
    def sx_runtime(self):
        """The CasADi model with the runtime values as the symbols `sx.P`: what the emitter
        lowers (the spec's model itself when nothing is runtime)."""
        if not self.runtime:
            return self.sx
        return build_sx(self, ca.SX.sym("p", len(self.runtime_defaults)))

    def rigid_elements(self, alpha):
        """The corresponding rigid robot, its link parameters given by `alpha` (numbers or
        symbols, in parameter_names order)."""
        if not self.planar:
            base, links = rigid_links3(self.spec)
            out = [sp_fm.SpatialRigid(0.0, (0.0, 0.0, 0.0), ((0.0,) * 3,) * 3, base.reach,
                                      base.rotation)]
            for i, (link, joint) in enumerate(zip(links, self.spec.joints)):
                m, s, inertia, rotor = link_values(alpha, i, planar=False)
                out += [sp_fm.SpatialJoint(i, joint.unit_axis, rotor),
                        sp_fm.SpatialRigid(m, s, inertia, link.reach, link.rotation)]
            return out
        base_reach, links = rigid_links(self.spec)
        out = [fm.RigidElement(0.0, 0.0, 0.0, 0.0, base_reach)]
        for i, link in enumerate(links):
            m, mx, my, izz, rotor = link_values(alpha, i, planar=True)
            out += [fm.JointElement(i, rotor), fm.RigidElement(m, mx, my, izz, link.reach)]
        return out

    @property
    def ee_offset(self):
        return tuple(self.spec.end_effector.offset) if self.planar else self.spec.end_effector.offset3

    # -- what the later stages read instead of the spec -----------------------------------
    @cached_property
    def arm_data(self) -> ArmData:
        """Sizes, names, parameters, K and D, the task, the inverse kinematics and the gauges."""
        if self.planar:
            base_reach, links = rigid_links(self.spec)
            gauges = tuple(gauge_beam(b.name, b.length, self.beam_coords[b.name],
                                      self.shapes[b.name]) for b in self.spec.beams)
            ik = inverse_kinematics(self.nj, base_reach, [link.reach for link in links],
                                    self.ee_offset)
            if self.task.rows != task_rows(self.nj):     # the closed forms solve the default task
                ik = InverseKinematics("newton", "damped least squares from the warm start "
                                       "(the spec's own task)")
        else:
            gauges = tuple(spatial_gauge_beam(b.name, b.length, self.beam_coords[b.name],
                                              self.shapes[b.name]) for b in self.spec.beams)
            ik = InverseKinematics("newton", "damped least squares from the warm start")
        start = example_start(self.nj, self.planar)
        fastest = max(arm_frequencies(self, start)["joints_free"], default=0.0)
        example = example_loop(self.numeric(), self.nj, self.ne, self.task.rows, fastest, self.planar)
        return ArmData(
            planar=self.planar,
            name=self.name, source=source_name(self.spec.source), spec_sha256=self.spec.sha256,
            nq=self.n, nj=self.nj, ne=self.ne, np=len(self.parameter_names),
            joint_names=tuple(self.joint_names), beam_names=tuple(self.beam_names),
            coordinate_names=tuple(self.coordinate_names),
            beam_coords=tuple((b, self.beam_coords[b]) for b in self.beam_names),
            parameter_names=tuple(self.parameter_names),
            parameter_values=tuple(float(v) for v in self.parameter_values),
            K=tuple(tuple(float(v) for v in row) for row in self.K),
            D=tuple(tuple(float(v) for v in row) for row in self.D),
            task=self.task, ik=ik, gauges=gauges, example=example, runtime=self.runtime,
            gravity=self.spec.has_gravity)

    @cached_property
    def payload_dominated(self):
        """The payload-dominated model and Theorem 1's storage (payload_dominated.py), or None
        (a rigid arm, or a task Jacobian that is not square), planar or spatial."""
        return payload_dominated(self)

    # -- base parameters ------------------------------------------------------------------
    @property
    def base_parameter_names(self):
        return list(self.base.names)

    @property
    def base_parameter_values(self):
        return self.base.base_map @ self.parameter_values

    # -- numeric evaluators ---------------------------------------------------------------
    def numeric(self):
        """Fast numpy-in, numpy-out evaluators (flexarm.model.numeric.NumericModel)."""
        from .numeric import NumericModel
        return NumericModel(self)

    # -- the symbolic (sympy) model, built on first use -----------------------------------
    @cached_property
    def symbols(self):
        """(q, qd) as sympy column matrices, named after the coordinates."""
        q = sp.Matrix(sp.symbols(self.coordinate_names, real=True))
        qd = sp.Matrix(sp.symbols([f"{c}_dot" for c in self.coordinate_names], real=True))
        return q, qd

    @cached_property
    def _sympy_chain(self):
        t = time.perf_counter()
        q, _ = self.symbols
        kin = self.formulation.chain_kinematics(fm.SympyOps, self.elements(), q, self.n,
                                                self.ee_offset)
        M = _assemble_mass_matrix(_sympy_body_inertias(self, kin, q), kin.rotors, self.n)
        self.timings["sympy_mass_matrix"] = time.perf_counter() - t
        return kin, M

    @property
    def M(self):
        """M(q), n x n."""
        return self._sympy_chain[1]

    @cached_property
    def T(self):
        """Kinetic energy 1/2 qd^T M qd."""
        _, qd = self.symbols
        return (qd.T * self.M * qd)[0, 0] / 2

    @cached_property
    def V(self):
        """Elastic plus gravity potential energy."""
        q, _ = self.symbols
        qe = q[self.nj:, :]
        elastic = (qe.T * sp.Matrix(self.K[self.nj:, self.nj:]) * qe)[0, 0] / 2 if self.ne else 0
        kin, _ = self._sympy_chain
        return elastic + self.formulation.gravity_potential(fm.SympyOps, kin, q, self.gravity_vector)

    @cached_property
    def _sympy_dynamics(self):
        t = time.perf_counter()
        q, qd = self.symbols
        kin, M = self._sympy_chain
        C, h = _sympy_coriolis_and_bias(_sympy_body_inertias(self, kin, q), q, qd, self.n)
        self.timings["sympy_coriolis"] = time.perf_counter() - t
        return C, h

    @property
    def C(self):
        """Coriolis/centrifugal matrix from the Christoffel symbols of M; Mdot - 2C is skew."""
        return self._sympy_dynamics[0]

    @property
    def h(self):
        """Bias vector h(q, qd) = C(q, qd) qd."""
        return self._sympy_dynamics[1]

    @cached_property
    def g(self):
        """Gravity vector dV_g/dq (zero without gravity)."""
        q, _ = self.symbols
        kin, _ = self._sympy_chain
        Vg = self.formulation.gravity_potential(fm.SympyOps, kin, q, self.gravity_vector)
        return sp.Matrix([Vg]).jacobian(q).T if Vg != 0 else sp.zeros(self.n, 1)

    @property
    def gravity_vector(self):
        """The spec's gravity as its formulation takes it: (gx, gy) planar, (gx, gy, gz) spatial."""
        return self.spec.gravity3[:2] if self.planar else self.spec.gravity3

    @cached_property
    def rho(self):
        """End-effector pose (x, y, phi)(q) of a planar arm (a spatial arm's is tip_transform)."""
        kin, _ = self._sympy_chain
        if not self.planar:
            raise AttributeError("a spatial arm's end-effector pose is model.tip_transform")
        return fm.rigid_forward_kinematics(fm.SympyOps, kin)

    @cached_property
    def tip_transform(self):
        """The end effector's 4 x 4 homogeneous transform in the base frame, T(q)."""
        kin, _ = self._sympy_chain
        if self.planar:
            x, y, phi = self.rho
            return sp.Matrix([[sp.cos(phi), -sp.sin(phi), 0, x], [sp.sin(phi), sp.cos(phi), 0, y],
                              [0, 0, 1, 0], [0, 0, 0, 1]])
        p, R = sp_fm.forward_kinematics(fm.SympyOps, kin)
        return sp.Matrix.vstack(sp.Matrix.hstack(R, p), sp.Matrix([[0, 0, 0, 1]]))

    @cached_property
    def _sympy_jacobians(self):
        kin, _ = self._sympy_chain
        return kin.ee_jacobian[:, :self.nj], kin.ee_jacobian[:, self.nj:]

    @property
    def J_theta(self):
        """Rigid Jacobian (eq. 3), a function of (theta, q_e): 3 x nj d(x, y, phi)/d theta planar,
        6 x nj (linear; angular velocity) spatial."""
        return self._sympy_jacobians[0]

    @property
    def J_e(self):
        """Elastic Jacobian (eq. 3), 3 or 6 x ne."""
        return self._sympy_jacobians[1]

    @cached_property
    def Jdot_theta(self):
        """d/dt J_theta(q) = sum_k dJ_theta/dq_k qd_k."""
        q, qd = self.symbols
        out = sp.zeros(self.J_theta.shape[0], self.nj)
        for k in range(self.n):
            out += self.J_theta.diff(q[k]) * qd[k]
        return out

    @cached_property
    def F_r(self):
        """Rigid forward kinematics: rho(theta, 0) planar, T(theta, 0) spatial."""
        q, _ = self.symbols
        pose = self.rho if self.planar else self.tip_transform
        return pose.subs({q[k]: 0 for k in range(self.nj, self.n)})

    @cached_property
    def rigid_symbols(self):
        """(theta, thetadot, v, a, alpha) of the rigid robot as sympy column matrices."""
        names = self.coordinate_names[:self.nj]
        theta = sp.Matrix(sp.symbols(names, real=True))
        thetadot = sp.Matrix(sp.symbols([f"{c}_dot" for c in names], real=True))
        v = sp.Matrix(sp.symbols([f"v_{j}" for j in self.joint_names], real=True))
        a = sp.Matrix(sp.symbols([f"a_{j}" for j in self.joint_names], real=True))
        alpha = sp.Matrix(sp.symbols([n.replace(".", "_") for n in self.parameter_names], real=True))
        return theta, thetadot, v, a, alpha

    @cached_property
    def _sympy_rigid(self):
        theta, thetadot, v, a, alpha = self.rigid_symbols
        kin = self.formulation.chain_kinematics(fm.SympyOps, self.rigid_elements(list(alpha)), theta,
                                                self.nj, self.ee_offset)
        inertias = _sympy_body_inertias(self, kin, theta)
        Mr = _assemble_mass_matrix(inertias, kin.rotors, self.nj)
        Cr, _ = _sympy_coriolis_and_bias(inertias, theta, thetadot, self.nj)
        gr = sp.zeros(self.nj, 1)
        if self.spec.has_gravity:
            Vg = self.formulation.gravity_potential(fm.SympyOps, kin, theta, self.gravity_vector)
            gr = sp.Matrix([sp.diff(Vg, t) for t in theta])
        Y = (Mr * a + Cr * v + gr).jacobian(alpha)
        return Mr, Cr, Y

    @property
    def M_rigid(self):
        """M_thetatheta(theta; alpha) of the corresponding rigid robot, linear in alpha."""
        return self._sympy_rigid[0]

    @property
    def C_rigid(self):
        """C_theta(theta, thetadot; alpha) of the rigid robot (Christoffel)."""
        return self._sympy_rigid[1]

    @property
    def Y(self):
        """Regressor Y(theta, thetadot, v, a): M_thetatheta a + C_theta v + g_theta(theta) = Y alpha
        (eq. 47; the gravity term where the spec has gravity)."""
        return self._sympy_rigid[2]


def _beam_coordinate_names(beam, planar) -> list:
    """q_b5_1, ... for a planar beam; q_upper_y1, q_upper_z1, q_upper_t1, ... for a spatial one."""
    if planar:
        return [f"q_{beam.name}_{k + 1}" for k in range(beam.modes)]
    return [f"q_{beam.name}_{family}{k + 1}" for family, _, modes, _ in beam.families
            for k in range(modes)]


@dataclass(frozen=True)
class FamilyBlock:
    """One deformation family's block of K and D, for runtime values: q[start:stop], its mass
    and stiffness matrices M0, K0 at the spec's values (D at zeta = 1 is modal_damping(M0, K0,
    1), formed only where a runtime value needs it); `stiffness_key` (NAME.EI, NAME.GJ, ...)
    with its spec value, the beam's mass (None where rhoA does not weight the family: torsion)
    and damping ratio."""
    beam: str
    start: int
    stop: int
    M0: np.ndarray
    K0: np.ndarray
    stiffness_key: str
    stiffness: float
    mass: Optional[float]
    zeta: float


def _spatial_family_blocks(beam, bi) -> list:
    """(start, stop, M0, K0, stiffness key, stiffness, mass-weighted) per family of a spatial
    beam, in coordinate order."""
    out, k = [], 0
    families = [(bi.M_yy, bi.K_y, "EI", beam.flexible.EI, True)]
    if beam.bending_z is not None:
        families.append((bi.M_zz, bi.K_z, "bending_z.EI", beam.bending_z.EI, True))
    if beam.torsion is not None:
        families.append((bi.M_tt, bi.K_t, "GJ", beam.torsion.GJ, False))
    for M, K, key, stiffness, mass_scaled in families:
        m = M.shape[0]
        out.append((k, k + m, M, K, key, stiffness, mass_scaled))
        k += m
    return out


def spatial_beam_shapes(beam, load) -> dict:
    """Each family's shapes; a clamped_mass family takes the outboard mass and the outboard
    inertia about the tip axis it turns the tip about: z for bending along y, y for bending along
    z, x for torsion (docs/physics.md)."""
    inertia = np.array(load.inertia)
    shapes = {"y": mode_shapes(beam.flexible.shape, beam.length, beam.flexible.modes,
                               tip_mass=load.m, tip_inertia=inertia[2, 2], beam_mass=beam.mass)}
    if beam.bending_z is not None:
        shapes["z"] = mode_shapes(beam.bending_z.shape, beam.length, beam.bending_z.modes,
                                  tip_mass=load.m, tip_inertia=inertia[1, 1], beam_mass=beam.mass)
    if beam.torsion is not None:
        shapes["t"] = torsion_shapes(beam.torsion.shape, beam.length, beam.torsion.modes,
                                     beam.torsion.polar_inertia, inertia[0, 0])
    return shapes


def _sympy_body_inertias(model, kin, q) -> list:
    """[(J_i, M_i)] per body: w_i = J_i qd and T_i = 1/2 w_i^T M_i w_i."""
    if model.planar:
        return [fm.body_mass_matrix(fm.SympyOps, body, q) for body in kin.bodies]
    return [sp_fm.body_velocity_inertia(fm.SympyOps, body, q, _placeholders) for body in kin.bodies]


def _placeholders(name, count):
    return sp.symbols(f"{name}0:{count}", real=True)


def _assemble_mass_matrix(inertias, rotors, n):
    """M(q) = sum_i J_i^T M_i J_i + diag(rotor inertias)."""
    M = sp.zeros(n, n)
    for J, Mi in inertias:
        M += J.T * Mi * J
    for index, inertia in rotors:
        M[index, index] += inertia
    return M


def _sympy_coriolis_and_bias(inertias, q, qd, n):
    """C and h of the module docstring, assembled body by body: with w_i = J_i qd, z_i = M_i w_i,
        Mdot  = sum J_i'^T M_i J_i + J_i^T M_i J_i' + J_i^T M_i' J_i        (' = d/dt),
        dp/dq = sum [ (dJ_i/dq_k)^T z_i ]_k + J_i^T [ (dM_i/dq_k) w_i ]_k + J_i^T M_i dw_i/dq,
        dT/dq = sum (dw_i/dq)^T z_i + 1/2 [ w_i^T (dM_i/dq_k) w_i ]_k.
    Only the small per-body J_i and M_i are differentiated, never the assembled M: for the
    paper's arm this is ~20x faster than differentiating M itself."""
    Mdot, dp_dq, dT_dq = sp.zeros(n, n), sp.zeros(n, n), sp.zeros(n, 1)
    for J, Mi in inertias:
        w = J * qd
        z = Mi * w
        Jdot = sp.zeros(*J.shape)
        Mi_dot = sp.zeros(*Mi.shape)
        Z = sp.zeros(n, n)
        DMW = sp.zeros(Mi.shape[0], n)
        W = sp.zeros(Mi.shape[0], n)      # dw/dq
        depends = J.free_symbols | Mi.free_symbols
        for k in range(n):
            if q[k] not in depends:
                continue
            dJ, dMi = J.diff(q[k]), Mi.diff(q[k])
            Jdot += dJ * qd[k]
            Mi_dot += dMi * qd[k]
            Z[:, k] = dJ.T * z
            DMW[:, k] = dMi * w
            W[:, k] = dJ * qd
        JtM = J.T * Mi
        Mdot += Jdot.T * Mi * J + JtM * Jdot + J.T * Mi_dot * J
        dp_dq += Z + J.T * DMW + JtM * W
        dT_dq += W.T * z + (w.T * DMW).T / 2
    C = (Mdot + dp_dq - dp_dq.T) / 2
    h = dp_dq * qd - dT_dq
    return C, h


# What numpy, scipy and the math module raise where an arm's numbers leave double precision
NUMERIC_FAILURES = (ArithmeticError, ValueError, np.linalg.LinAlgError)


def derive(spec: Spec, shapes_from: Optional[Spec] = None) -> Model:
    """The equations of motion, kinematics and rigid-robot regressor of the arm `spec`. Values
    inside the spec's bounds whose combination still leaves double precision (a 1e6 kg payload
    on a 1 mg beam, say) are a SpecError naming the file, not a traceback. `shapes_from`: a spec
    of the same chain whose values set the clamped_mass shapes (the arm a runtime build was
    generated for), else `spec` itself."""
    try:
        with np.errstate(all="ignore"):
            return Model(spec, shapes_from)
    except NUMERIC_FAILURES as exc:
        raise SpecError([numeric_failure(spec.source, exc)]) from None


def numeric_failure(source, exc) -> str:
    return (f"{source}: the arm's values put its model beyond double precision ({type(exc).__name__}: "
            f"{str(exc).splitlines()[0] if str(exc) else 'no detail'}); check their units and "
            "magnitudes (the plausibility warnings say what real arms have)")


def _identify_base(model: Model):
    rng = np.random.default_rng(20000517)  # fixed: the same spec gives the same base set
    f = model.sx.functions["rigid_regressor"]
    nj = model.nj
    rows = [f(*(rng.uniform(-np.pi, np.pi, nj) for _ in range(4))).full()
            for _ in range(BASE_PARAMETER_SAMPLES)]
    return base_parameters(model.parameter_names, np.vstack(rows))
