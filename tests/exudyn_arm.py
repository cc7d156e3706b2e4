"""An independent flexible multibody reference for flexarm arms, built with Exudyn (1.12.258 or
later: its current parameter names) from the spec alone, never from flexarm's model: the test
suite's check of the assumed-mode model against finite elements (tests/test_exudyn.py,
bench/exudyn_transient.py).

`frequencies(spec, theta, joints)` and `transient(spec, torques, t_end, theta0)` for a planar
spec, `spatial_frequencies(spec, theta, joints)` for a spatial one; `flexarm_transient` and
`transient_comparison` run flexarm's side of the transient comparison, `convergence_table` the
table of docs/basis.md.

The Exudyn model of a planar chain (docs/physics.md, "The chain"):

* every run of rigid bodies between two joints (or between a joint and a beam, or a beam's tip and
  the next joint or beam) is ONE ObjectRigidBody2D on a NodeRigidBody2D whose reference point is
  the run's first frame: mass, centre of mass and inertia about that point summed from the spec's
  bodies by the parallel-axis theorem (first moments and inertias in a spec are about each body
  frame's origin, as Exudyn's rigid-body inertia is about the reference point); the payload joins
  the last run; bodies before the first joint are the ground;
* every beam is `elements` ObjectANCFCable2D elements (NodePoint2DSlope1 nodes: position and slope),
  mass per length m / L, bending stiffness EI, and an axial stiffness EA = axial_ratio EI / L^2
  (flexarm's beam is inextensible: the default ratio 1e7 puts the axial modes some 3000 times the
  bending ones); the cable is geometrically exact, so a beam foreshortens by itself;
* a beam's root node is clamped to the run before it by an ObjectJointGeneric (MarkerBodyRigid on
  the rigid body, MarkerNodeRigid on the node, constrained axes x, y and the rotation about z:
  position and slope direction), to the ground the same way, and to a beam before it by sharing
  that beam's tip node (the next frame sits at the deflected tip, turned by the tip slope); a run
  after a beam is clamped to the beam's tip node the same way;
* a joint is an ObjectJointRevolute2D between the two runs (MarkerBodyPosition on each); locked, an
  ObjectConnectorCoordinate also holds the two rotation coordinates together (a joint at the base:
  the outboard rotation to a ground node);
* a joint's rotor inertia I_r has the kinetic energy 1/2 I_r (phidot_out - phidot_in)^2 on the
  joint's relative rate, as flexarm defines it: an ObjectGenericODE2 on the two runs' nodes with
  the constant mass matrix I_r [[1, -1], [-1, 1]] on their rotation coordinates (a joint at the
  base: I_r on the outboard rotation alone);
* a joint torque is a LoadCoordinate of +tau on the outboard run's rotation coordinate and one of
  -tau on the inboard run's (equal and opposite torques on the two bodies the joint connects).

A spatial chain (ExudynSpatialArm) is the same walk in 3-D on ObjectBeamGeometricallyExact beams
and ObjectRigidBody runs, all on NodeRigidBodyEP nodes.

The beams carry no structural damping: the frequencies are undamped, and the transient is compared
with the spec's damping_ratio set to 0 (flexarm's damping is modal on each isolated clamped beam,
which the cable's curvature-rate damping, stiffness-proportional, matches for one mode only).
Gravity is left out of both.

Exudyn is imported inside the functions, never at module level, so that importing this helper does
not need it; a missing Exudyn makes every test that calls it fail (not skip).
"""
from __future__ import annotations

import contextlib
import ctypes
import dataclasses
import math

import numpy as np

TWO_PI = 2.0 * math.pi
AXIAL_RATIO = 1e7          # EA L^2 / EI of the cable elements (inextensible in flexarm)


# --------------------------------------------------------------------------------------------
# the chain, read from the spec: runs of rigid bodies, beams, joints
# --------------------------------------------------------------------------------------------

@dataclasses.dataclass
class _Run:
    """A run of rigidly connected bodies: its reference frame (world origin and angle at the
    reference pose) and its mass properties in that frame (first moment s, inertia about the
    origin)."""
    origin: np.ndarray
    angle: float
    mass: float = 0.0
    s: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    inertia: float = 0.0
    clamped_to_tip: int | None = None     # the beam whose tip node the run is clamped to

    def add(self, local, mass, s_local, inertia):
        """A body whose frame is at `local` (in the run's frame, same orientation) with mass,
        first moment s_local and inertia about its own frame origin."""
        local = np.asarray(local, float)
        s_local = np.asarray(s_local, float)
        self.mass += mass
        self.s = self.s + mass * local + s_local
        self.inertia += inertia + mass * float(local @ local) + 2.0 * float(local @ s_local)


@dataclasses.dataclass
class _Beam:
    name: str
    length: float
    rhoA: float
    EI: float
    origin: np.ndarray            # root, world, at the reference pose
    angle: float
    root: tuple                   # ("ground",) | ("run", index, local) | ("tip", beam index)


@dataclasses.dataclass
class _Joint:
    name: str
    inboard: tuple                # ("ground", world position) | ("run", index, local)
    outboard: int                 # run index
    rotor_inertia: float
    theta: float


def _rot(a):
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s], [s, c]])


def _chain(spec, theta):
    """Walk the planar chain from the base at the pose theta (beams straight): runs, beams,
    joints. The carrier of the current frame is the ground, a run (with the frame's position in
    it) or a beam's tip."""
    from flexarm.spec.types import FlexibleBody, Joint, RigidBody
    if not spec.is_planar:
        raise ValueError("exudyn_arm: a planar spec is needed")
    theta = np.asarray(theta, float).reshape(-1)
    if theta.size != len(spec.joints):
        raise ValueError(f"exudyn_arm: {len(spec.joints)} joint angles expected")
    runs, beams, joints = [], [], []
    pos, ang = np.zeros(2), 0.0
    carrier = ("ground",)
    k = 0

    def run_here():
        """The carrier as a run (a beam's tip gets a new run clamped to its tip node)."""
        nonlocal carrier
        if carrier[0] == "tip":
            runs.append(_Run(pos.copy(), ang, clamped_to_tip=carrier[1]))
            carrier = ("run", len(runs) - 1, np.zeros(2))
        return carrier

    for entry in spec.chain:
        if isinstance(entry, Joint):
            if carrier[0] == "ground":
                inboard = ("ground", pos.copy())
            else:
                c = run_here()
                inboard = ("run", c[1], c[2].copy())
            ang = ang + theta[k]
            runs.append(_Run(pos.copy(), ang))
            joints.append(_Joint(entry.name, inboard, len(runs) - 1, entry.rotor_inertia, theta[k]))
            carrier = ("run", len(runs) - 1, np.zeros(2))
            k += 1
        elif isinstance(entry, FlexibleBody):
            if carrier[0] == "ground":
                root = ("ground",)
            elif carrier[0] == "run":
                root = ("run", carrier[1], carrier[2].copy())
            else:
                root = ("tip", carrier[1])
            beams.append(_Beam(entry.name, entry.length, entry.mass / entry.length,
                               entry.flexible.EI, pos.copy(), ang, root))
            pos = pos + entry.length * np.array([math.cos(ang), math.sin(ang)])
            carrier = ("tip", len(beams) - 1)
        elif isinstance(entry, RigidBody):
            offset = np.asarray(entry.attachment, float)
            if carrier[0] != "ground":          # bodies before the first joint are the ground
                c = run_here()
                runs[c[1]].add(c[2], entry.mass, (entry.first_moment, entry.first_moment_y),
                               entry.inertia)
                carrier = ("run", c[1], c[2] + offset)
            pos = pos + _rot(ang) @ offset
        else:
            raise TypeError(f"exudyn_arm: unknown chain entry {entry!r}")
    p = spec.payload
    if carrier[0] != "ground" and (p.mass or p.first_moment or p.first_moment_y or p.inertia):
        c = run_here()
        runs[c[1]].add(c[2], p.mass, (p.first_moment, p.first_moment_y), p.inertia)
    return runs, beams, joints


# --------------------------------------------------------------------------------------------
# the Exudyn model
# --------------------------------------------------------------------------------------------

class ExudynArm:
    """The Exudyn system of a planar spec at the pose theta (beams straight), assembled.

    locked: hold every joint at theta (ObjectConnectorCoordinate on the rotation coordinates).
    torques: None or a function t -> array of the nj joint torques (N m).
    """

    def __init__(self, spec, theta, elements=16, locked=False, torques=None,
                 axial_ratio=AXIAL_RATIO):
        import exudyn as exu
        from exudyn import itemInterface as ii

        self.exu = exu
        self.spec = spec
        self.runs, self.beams, self.joints = _chain(spec, theta)
        self.SC = exu.SystemContainer()
        mbs = self.mbs = self.SC.AddSystem()
        self.ground = mbs.AddObject(ii.ObjectGround(referencePosition=[0, 0, 0]))
        self.ground_node = mbs.AddNode(ii.NodePointGround(referenceCoordinates=[0, 0, 0]))

        # the runs
        self.run_nodes, self.run_bodies = [], []
        for r in self.runs:
            n = mbs.AddNode(ii.NodeRigidBody2D(referenceCoordinates=[r.origin[0], r.origin[1], r.angle]))
            com = (r.s / r.mass) if r.mass > 0 else np.zeros(2)
            b = mbs.AddObject(ii.ObjectRigidBody2D(nodeNumber=n, mass=r.mass, inertia=r.inertia,
                                                   centerOfMass=[float(com[0]), float(com[1])]))
            self.run_nodes.append(n)
            self.run_bodies.append(b)

        def rz(a):
            c, s = math.cos(a), math.sin(a)
            return [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]

        def clamp(body, local, node, relative_angle):
            """Clamp a cable node (position and slope direction) to the rigid body `body` at
            `local` (its frame), the clamp's frame turned by relative_angle from the body's (the
            node's slope direction at the reference; 0 in a planar chain)."""
            m_body = mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=body, localHT=exu.HT(
                rotation=rz(relative_angle), translation=[float(local[0]), float(local[1]), 0.0])))
            m_node = mbs.AddMarker(ii.MarkerNodeRigid(nodeNumber=node))
            mbs.AddObject(ii.ObjectJointGeneric(markerNumbers=[m_body, m_node],
                                                constrainedAxes=[1, 1, 0, 0, 0, 1]))

        # the beams
        self.beam_nodes = []
        for bm in self.beams:
            d = np.array([math.cos(bm.angle), math.sin(bm.angle)])
            nodes = []
            if bm.root[0] == "tip":
                nodes.append(self.beam_nodes[bm.root[1]][-1])
            for i in range(0 if bm.root[0] != "tip" else 1, elements + 1):
                p = bm.origin + bm.length * i / elements * d
                nodes.append(mbs.AddNode(ii.NodePoint2DSlope1(
                    referenceCoordinates=[float(p[0]), float(p[1]), float(d[0]), float(d[1])])))
            for i in range(elements):
                mbs.AddObject(ii.ObjectANCFCable2D(
                    nodeNumbers=[nodes[i], nodes[i + 1]], length=bm.length / elements,
                    massPerLength=bm.rhoA, bendingStiffness=bm.EI,
                    axialStiffness=axial_ratio * bm.EI / bm.length**2))
            if bm.root[0] == "ground":
                clamp(self.ground, bm.origin, nodes[0], bm.angle)
            elif bm.root[0] == "run":
                r = self.runs[bm.root[1]]
                clamp(self.run_bodies[bm.root[1]], bm.root[2], nodes[0], bm.angle - r.angle)
            self.beam_nodes.append(nodes)

        # runs clamped to a beam's tip
        for i, r in enumerate(self.runs):
            if r.clamped_to_tip is not None:
                tip = self.beam_nodes[r.clamped_to_tip][-1]
                clamp(self.run_bodies[i], (0.0, 0.0), tip, self.beams[r.clamped_to_tip].angle - r.angle)

        # the joints, rotors, locks and torques
        self._tau_cache = [None, None]

        def tau_of(t):
            if self._tau_cache[0] != t:
                self._tau_cache[0] = t
                self._tau_cache[1] = np.asarray(torques(t), float).reshape(-1)
            return self._tau_cache[1]

        for j, jt in enumerate(self.joints):
            out_body, out_node = self.run_bodies[jt.outboard], self.run_nodes[jt.outboard]
            m_out = mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=out_body, localPosition=[0, 0, 0]))
            if jt.inboard[0] == "ground":
                p = jt.inboard[1]
                m_in = mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=self.ground,
                                                           localPosition=[float(p[0]), float(p[1]), 0]))
                in_node = None
            else:
                p = jt.inboard[2]
                m_in = mbs.AddMarker(ii.MarkerBodyPosition(bodyNumber=self.run_bodies[jt.inboard[1]],
                                                           localPosition=[float(p[0]), float(p[1]), 0]))
                in_node = self.run_nodes[jt.inboard[1]]
            mbs.AddObject(ii.ObjectJointRevolute2D(markerNumbers=[m_in, m_out]))
            c_out = mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=out_node, coordinate=2))
            c_in = (mbs.AddMarker(ii.MarkerNodeCoordinate(nodeNumber=in_node, coordinate=2))
                    if in_node is not None else None)
            if jt.rotor_inertia > 0.0:
                Ir = jt.rotor_inertia
                if in_node is None:
                    M = np.zeros((3, 3))
                    M[2, 2] = Ir
                    mbs.AddObject(ii.ObjectGenericODE2(nodeNumbers=[out_node], massMatrix=M))
                else:
                    M = np.zeros((6, 6))
                    M[2, 2] = M[5, 5] = Ir
                    M[2, 5] = M[5, 2] = -Ir
                    mbs.AddObject(ii.ObjectGenericODE2(nodeNumbers=[in_node, out_node], massMatrix=M))
            if locked:
                c0 = c_in if c_in is not None else mbs.AddMarker(
                    ii.MarkerNodeCoordinate(nodeNumber=self.ground_node, coordinate=0))
                mbs.AddObject(ii.ObjectConnectorCoordinate(markerNumbers=[c0, c_out]))
            if torques is not None:
                def plus(mbs, t, load, j=j):
                    return float(tau_of(t)[j])

                def minus(mbs, t, load, j=j):
                    return -float(tau_of(t)[j])
                mbs.AddLoad(ii.LoadCoordinate(markerNumber=c_out, loadUserFunction=plus))
                if c_in is not None:
                    mbs.AddLoad(ii.LoadCoordinate(markerNumber=c_in, loadUserFunction=minus))
        mbs.Assemble()


def _linearisation(mbs):
    """Exudyn's mass matrix M, stiffness K (the Jacobian of the ODE2 residual at the initial,
    undeformed state: no preload, so no constraint-force terms) and constraint Jacobian C (rows:
    the algebraic equations), as ComputeODE2Eigenvalues reads them."""
    import exudyn as exu
    settings = exu.SimulationSettings()
    settings.staticSolver.verboseMode = 0
    settings.solution.file.write = False
    settings.solution.sensors.active = False
    solver = exu.MainSolverStatic()
    solver.InitializeSolver(mbs, settings)
    n2, n1, nae = solver.GetODE2size(), solver.GetODE1size(), solver.GetAEsize()
    solver.ComputeMassMatrix(mbs)
    M = np.array(solver.GetSystemMassMatrix())
    solver.ComputeJacobianODE2RHS(mbs, scalarFactor_ODE2=-1, scalarFactor_ODE2_t=0, scalarFactor_ODE1=0)
    if nae:
        solver.ComputeJacobianAE(mbs, scalarFactor_ODE2=1., scalarFactor_ODE2_t=0.,
                                 scalarFactor_ODE1=0., velocityLevel=False)
    J = np.array(solver.GetSystemJacobian())
    solver.FinalizeSolver(mbs, settings)
    K = J[:n2, :n2]
    C = J[:n2, n2 + n1:].T if nae else np.zeros((0, n2))
    return M, K, C


# (get, set) of the thread count of the OpenBLAS builds numpy and scipy load
_BLAS_THREADS = [("scipy_openblas_get_num_threads64_", "scipy_openblas_set_num_threads64_"),
                 ("scipy_openblas_get_num_threads", "scipy_openblas_set_num_threads"),
                 ("openblas_get_num_threads64_", "openblas_set_num_threads64_"),
                 ("openblas_get_num_threads", "openblas_set_num_threads")]


@contextlib.contextmanager
def one_blas_thread():
    """Run the block with every loaded OpenBLAS on one thread, then restore its count. The
    eigenproblems here are a few hundred coordinates, milliseconds on one core; on a machine whose
    cores are busy OpenBLAS's threads wait for one another and take a thousand times that. Does
    nothing where it finds no OpenBLAS."""
    restore = []
    try:
        with open("/proc/self/maps") as maps:
            paths = {line.split()[-1] for line in maps if "openblas" in line and "/" in line}
    except OSError:
        paths = set()
    for path in sorted(paths):
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for get, put in _BLAS_THREADS:
            if hasattr(lib, get) and hasattr(lib, put):
                getter, setter = getattr(lib, get), getattr(lib, put)
                getter.restype, setter.argtypes = ctypes.c_int, [ctypes.c_int]
                restore.append((setter, getter()))
                setter(1)
                break
    try:
        yield
    finally:
        for setter, count in restore:
            setter(count)


def constrained_eigenvalues(M, K, C, shift=1.0):
    """omega^2 (ascending) of M x'' + K x = 0 on the null space of C (C x = 0). Solved as the
    inverse problem (M_n y = mu (K_n + shift M_n) y, omega^2 = 1/mu - shift) so that the low modes
    are accurate to rounding relative to themselves, not to the cable's axial modes some 1e7
    times stiffer (the direct problem's error is eps times the largest eigenvalue)."""
    from scipy.linalg import eigh, null_space
    with one_blas_thread():
        N = null_space(C) if C.shape[0] else np.eye(M.shape[0])
        Mn, Kn = N.T @ M @ N, N.T @ K @ N
        Mn, Kn = 0.5 * (Mn + Mn.T), 0.5 * (Kn + Kn.T)
        mu = eigh(Mn, Kn + shift * Mn, eigvals_only=True)
    mu = mu[mu > 0]
    return np.sort(1.0 / mu - shift)


def frequencies(spec, theta, joints="locked", elements=16, axial_ratio=AXIAL_RATIO, count=None):
    """The undamped natural frequencies (Hz, ascending) of the Exudyn arm linearised at the pose
    theta, beams straight, no gravity: joints "locked" (held at theta by constraints) or "free"
    (torque-free; the nj rigid-body modes at zero frequency left out). Exudyn's mass matrix,
    stiffness and constraint Jacobian (as its ComputeODE2Eigenvalues reads them), projected on the
    constraints' null space (constrained_eigenvalues)."""
    if joints not in ("locked", "free"):
        raise ValueError("joints: 'locked' or 'free'")
    arm = ExudynArm(spec, theta, elements=elements, locked=(joints == "locked"),
                    axial_ratio=axial_ratio)
    values = constrained_eigenvalues(*_linearisation(arm.mbs))
    if joints == "free":
        values = values[len(arm.joints):]
    hz = np.sqrt(np.maximum(values, 0.0)) / TWO_PI
    return hz if count is None else hz[:count]


def transient(spec, torques, t_end, theta0, elements=16, step=1e-4, sample=1e-3,
              spectral_radius=0.9, axial_ratio=1e6):
    """An open-loop run of the Exudyn arm from rest at theta0 (beams straight), the joint torques
    torques(t) (N m) applied, no gravity, no structural damping: Exudyn's implicit generalized-alpha
    integrator (index 3 constraints, fixed step `step`, full Newton to the residual's rounding
    floor), the state sampled every `sample` s.

    Returns {"t": times (s), "theta": joint angles (rad, samples x nj), "tip": {beam: v(L) (m)}}:
    each joint angle the outboard run's rotation minus the inboard one's, each beam's tip
    deflection as flexarm defines it, the y component of the tip node's position in the beam's
    clamped root frame (the run it is clamped to, or the previous beam's tip node and its slope
    direction)."""
    exu = __import__("exudyn")
    from exudyn import itemInterface as ii
    if spec.has_gravity:
        raise ValueError("exudyn_arm.transient: gravity is outside the comparison")
    arm = ExudynArm(spec, theta0, elements=elements, torques=torques, axial_ratio=axial_ratio)
    mbs = arm.mbs
    # a sensor on every node read out: the runs' nodes and every beam's first and last node
    watched = list({int(n): n for n in [*arm.run_nodes, *(m for nodes in arm.beam_nodes
                                                           for m in (nodes[0], nodes[-1]))]}.values())
    sensors = {}
    for n in watched:
        sensors[int(n)] = mbs.AddSensor(ii.SensorNode(nodeNumber=n, storeInternal=True, writeToFile=False,
                                                 outputVariableType=exu.OutputVariableType.Coordinates))
    mbs.Assemble()
    settings = exu.SimulationSettings()
    ti = settings.timeIntegration
    ti.numberOfSteps = int(round(t_end / step))
    ti.endTime = t_end
    ti.verboseMode = 0
    ti.reuseConstantMassMatrix = False      # a run with its centre of mass off its node: M(phi)
    ti.generalizedAlpha.spectralRadius = spectral_radius
    ti.generalizedAlpha.computeInitialAccelerations = True
    # the residual's rounding floor is some 1e-13 of the cable's axial stiffness EA (N): the
    # Newton iteration stops there (the error it leaves in a joint angle is below 1e-9 rad)
    ti.newton.relativeTolerance = 1e-10
    ti.newton.absoluteTolerance = 1e-12 * max(axial_ratio * b.EI / b.length**2 for b in arm.beams)
    ti.newton.useModifiedNewton = False
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = sample
    settings.linearSolver.solverType = exu.LinearSolverType.EigenSparse
    settings.show.computationTime = False
    settings.show.statistics = False
    if not mbs.SolveDynamic(settings):
        raise RuntimeError("exudyn_arm.transient: Exudyn's solver failed")

    data = {n: np.asarray(mbs.GetSensorStoredData(s)) for n, s in sensors.items()}
    t = data[int(watched[0])][:, 0]

    def total(n):
        return data[int(n)][:, 1:] + np.asarray(mbs.GetNodeParameter(n, "referenceCoordinates"), float)

    theta = np.zeros((t.size, len(arm.joints)))
    for j, jt in enumerate(arm.joints):
        out = total(arm.run_nodes[jt.outboard])[:, 2]
        inn = 0.0 if jt.inboard[0] == "ground" else total(arm.run_nodes[jt.inboard[1]])[:, 2]
        theta[:, j] = out - inn
    tips = {}
    for k, bm in enumerate(arm.beams):
        tip = total(arm.beam_nodes[k][-1])[:, :2]
        if bm.root[0] == "ground":
            origin = np.broadcast_to(bm.origin, tip.shape)
            angle = np.full(t.size, bm.angle)
        elif bm.root[0] == "run":
            node = total(arm.run_nodes[bm.root[1]])
            angle = node[:, 2] + (bm.angle - arm.runs[bm.root[1]].angle)
            c, s = np.cos(node[:, 2]), np.sin(node[:, 2])
            local = bm.root[2]
            origin = node[:, :2] + np.stack([c * local[0] - s * local[1], s * local[0] + c * local[1]], 1)
        else:                                   # clamped to the previous beam's tip node
            node = total(arm.beam_nodes[bm.root[1]][-1])
            origin, angle = node[:, :2], np.arctan2(node[:, 3], node[:, 2])
        d = tip - origin
        tips[bm.name] = -np.sin(angle) * d[:, 0] + np.cos(angle) * d[:, 1]
    return {"t": t, "theta": theta, "tip": tips}


# --------------------------------------------------------------------------------------------
# spatial arms: 3-D geometrically exact beams
# --------------------------------------------------------------------------------------------

def _rot_axis(axis, angle):
    """Rodrigues: the rotation by angle about the unit axis."""
    a = np.asarray(axis, float)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * K @ K


def _rpy(roll, pitch, yaw):
    """Rz(yaw) Ry(pitch) Rx(roll), URDF's origin rpy."""
    return (_rot_axis((0, 0, 1), yaw) @ _rot_axis((0, 1, 0), pitch) @ _rot_axis((1, 0, 0), roll))


def _z_to(axis):
    """A rotation whose third column is the unit axis (the joint frame of a revolute joint)."""
    z = np.asarray(axis, float)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


@dataclasses.dataclass
class _Run3:
    origin: np.ndarray
    R: np.ndarray                  # world orientation of the run's frame at the reference pose
    mass: float = 0.0
    s: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((3, 3)))
    on_tip: int | None = None      # the beam whose tip node carries the run

    def add(self, p, Rb, mass, s_b, I_b):
        """A body whose frame sits at p turned by Rb (in the run's frame): mass, first moment s_b
        and inertia tensor I_b about its own origin, in its own axes (lumping.lump3's shift)."""
        p, ws = np.asarray(p, float), Rb @ np.asarray(s_b, float)
        self.inertia = (self.inertia + Rb @ np.asarray(I_b, float) @ Rb.T
                        + mass * (float(p @ p) * np.eye(3) - np.outer(p, p))
                        + 2.0 * float(p @ ws) * np.eye(3) - np.outer(p, ws) - np.outer(ws, p))
        self.mass += mass
        self.s = self.s + mass * p + ws


def _chain3(spec, theta):
    """The spatial chain at the pose theta, beams straight: runs (3-D), beams, joints; the
    current frame is carried as (run, position and rotation in the run) as in _chain."""
    from flexarm.spec.types import FlexibleBody, Joint, RigidBody
    theta = np.asarray(theta, float).reshape(-1)
    if theta.size != len(spec.joints):
        raise ValueError(f"exudyn_arm: {len(spec.joints)} joint angles expected")
    runs, beams, joints = [], [], []
    pos, R = np.zeros(3), np.eye(3)
    carrier = ("ground",)
    k = 0

    def run_here():
        nonlocal carrier
        if carrier[0] == "tip":
            runs.append(_Run3(pos.copy(), R.copy(), on_tip=carrier[1]))
            carrier = ("run", len(runs) - 1, np.zeros(3), np.eye(3))
        return carrier

    for entry in spec.chain:
        if isinstance(entry, Joint):
            if carrier[0] == "ground":
                inboard = ("ground", pos.copy(), R.copy())
            else:
                c = run_here()
                inboard = ("run", c[1], c[2].copy(), c[3].copy())
            turn = _rot_axis(entry.unit_axis, theta[k])
            R = R @ turn
            runs.append(_Run3(pos.copy(), R.copy()))
            joints.append(dict(name=entry.name, inboard=inboard, outboard=len(runs) - 1,
                               axis=np.asarray(entry.unit_axis, float), turn=turn,
                               rotor_inertia=entry.rotor_inertia))
            carrier = ("run", len(runs) - 1, np.zeros(3), np.eye(3))
            k += 1
        elif isinstance(entry, FlexibleBody):
            if carrier[0] == "ground":
                root = ("ground",)
            elif carrier[0] == "run":
                root = ("run", carrier[1], carrier[2].copy(), carrier[3].copy())
            else:
                root = ("tip", carrier[1])
            beams.append(dict(name=entry.name, length=entry.length, rhoA=entry.mass / entry.length,
                              EI_y=entry.flexible.EI,
                              EI_z=entry.bending_z.EI if entry.bending_z is not None else None,
                              GJ=entry.torsion.GJ if entry.torsion is not None else None,
                              rhoJ=entry.torsion.polar_inertia if entry.torsion is not None else None,
                              origin=pos.copy(), R=R.copy(), root=root))
            pos = pos + entry.length * R[:, 0]
            carrier = ("tip", len(beams) - 1)
        elif isinstance(entry, RigidBody):
            offset = np.asarray(entry.attachment3, float)
            turn = _rpy(*entry.rotation3)
            if carrier[0] != "ground":
                c = run_here()
                runs[c[1]].add(c[2], c[3], entry.mass, entry.moment3, entry.tensor)
                carrier = ("run", c[1], c[2] + c[3] @ offset, c[3] @ turn)
            pos = pos + R @ offset
            R = R @ turn
        else:
            raise TypeError(f"exudyn_arm: unknown chain entry {entry!r}")
    p = spec.payload
    if carrier[0] != "ground" and (p.mass or any(p.moment3) or np.any(np.asarray(p.tensor))):
        c = run_here()
        runs[c[1]].add(c[2], c[3], p.mass, p.moment3, p.tensor)
    return runs, beams, joints


class ExudynSpatialArm:
    """The Exudyn system of a spatial spec at the pose theta (beams straight), assembled, for its
    linearisation: every beam `elements` ObjectBeamGeometricallyExact elements on
    NodeRigidBodyEP nodes (section: EA, GA_y, GA_z = axial_ratio EI / L^2, GJ, EI about the
    section's y = bending_z.EI, about z = flexible.EI; inertia per length: rhoJ_p about the axis,
    a negligible rotary inertia of the section for bending, which flexarm neglects); a beam
    without torsion or bending_z is made rigid in it (axial_ratio times its EI, no polar
    inertia). Runs are ObjectRigidBody (mass, centre of mass, inertia tensor about the reference
    point) on a NodeRigidBodyEP at the run's frame (a run after a beam on the beam's tip node
    itself), beams clamped to runs by an ObjectJointGeneric on all six axes, revolute joints an
    ObjectJointGeneric free about the joint axis (locked: all six), and a rotor an
    ObjectGenericODE2 whose constant mass matrix I_r b b^T (b: the joint's relative rate about its
    axis per Euler-parameter rate, from the G matrices at the reference pose) is the rotor's
    kinetic energy 1/2 I_r thetadot^2 to second order about the pose, which is all a
    linearisation at rest needs.
    """

    def __init__(self, spec, theta, elements=16, locked=False, axial_ratio=AXIAL_RATIO):
        import exudyn as exu
        from exudyn import itemInterface as ii
        from exudyn.rigidBodyUtilities import EulerParameters2G, RotationMatrix2EulerParameters

        self.runs, self.beams, self.joints = _chain3(spec, theta)
        self.SC = exu.SystemContainer()
        mbs = self.mbs = self.SC.AddSystem()
        ground = mbs.AddObject(ii.ObjectGround(referencePosition=[0, 0, 0]))

        def ep(R):
            return [float(v) for v in RotationMatrix2EulerParameters(R)]

        def node(p, R):
            return mbs.AddNode(ii.NodeRigidBodyEP(referenceCoordinates=[*map(float, p), *ep(R)]))

        def rigid_marker(body, p=(0.0, 0.0, 0.0), R=np.eye(3)):
            """A rigid marker on `body` at p, its frame turned by R from the body's."""
            return mbs.AddMarker(ii.MarkerBodyRigid(bodyNumber=body, localHT=exu.HT(
                rotation=np.asarray(R, float).tolist(), translation=[float(x) for x in p])))

        # the beams' nodes first (a run on a beam's tip sits on its last node)
        self.beam_nodes = []
        for bm in self.beams:
            nodes = [self.beam_nodes[bm["root"][1]][-1]] if bm["root"][0] == "tip" else []
            for i in range(len(nodes), elements + 1):
                nodes.append(node(bm["origin"] + bm["length"] * i / elements * bm["R"][:, 0], bm["R"]))
            self.beam_nodes.append(nodes)
            big = axial_ratio * bm["EI_y"] / bm["length"] ** 2
            section = exu.BeamSection()
            section.stiffnessMatrix = np.diag([
                big, big, big,
                bm["GJ"] if bm["GJ"] is not None else axial_ratio * bm["EI_y"],
                bm["EI_z"] if bm["EI_z"] is not None else axial_ratio * bm["EI_y"],
                bm["EI_y"]])
            rotary = 1e-9 * bm["rhoA"] * bm["length"] ** 2
            section.inertia = np.diag([bm["rhoJ"] if bm["rhoJ"] is not None else rotary, rotary, rotary])
            section.massPerLength = bm["rhoA"]
            for i in range(elements):
                mbs.AddObject(ii.ObjectBeamGeometricallyExact(
                    nodeNumbers=[nodes[i], nodes[i + 1]], length=bm["length"] / elements,
                    sectionData=section))

        # the runs
        self.run_nodes, self.run_bodies = [], []
        for r in self.runs:
            n = self.beam_nodes[r.on_tip][-1] if r.on_tip is not None else node(r.origin, r.R)
            com = r.s / r.mass if r.mass > 0 else np.zeros(3)
            J = r.inertia
            b = mbs.AddObject(ii.ObjectRigidBody(
                nodeNumber=n, mass=r.mass,
                inertia=[J[0, 0], J[1, 1], J[2, 2], J[1, 2], J[0, 2], J[0, 1]],
                centerOfMass=[float(x) for x in com]))
            self.run_nodes.append(n)
            self.run_bodies.append(b)

        # beams clamped at their roots (a beam after a beam shares its tip node)
        for bm, nodes in zip(self.beams, self.beam_nodes):
            if bm["root"][0] == "tip":
                continue
            if bm["root"][0] == "ground":
                m0 = rigid_marker(ground, bm["origin"], bm["R"])
            else:
                _, i, p, Rl = bm["root"]
                m0 = rigid_marker(self.run_bodies[i], p, Rl)
            m1 = mbs.AddMarker(ii.MarkerNodeRigid(nodeNumber=nodes[0]))
            mbs.AddObject(ii.ObjectJointGeneric(markerNumbers=[m0, m1], constrainedAxes=[1] * 6))

        # joints and rotors
        for jt in self.joints:
            inboard = jt["inboard"]
            A = _z_to(jt["axis"])       # the joint frame: z along the axis, in the joint's frame
            if inboard[0] == "ground":
                _, p, Rl = inboard
                m0, R_in_world, in_node = rigid_marker(ground, p, Rl @ A), np.eye(3), None
            else:
                _, i, p, Rl = inboard
                m0 = rigid_marker(self.run_bodies[i], p, Rl @ A)
                R_in_world, in_node = self.runs[i].R, self.run_nodes[i]
            out = jt["outboard"]
            m1 = rigid_marker(self.run_bodies[out], R=jt["turn"].T @ A)
            mbs.AddObject(ii.ObjectJointGeneric(
                markerNumbers=[m0, m1], constrainedAxes=[1, 1, 1, 1, 1, 1 if locked else 0]))
            Ir = jt["rotor_inertia"]
            if Ir > 0.0:
                axis_world = R_in_world @ Rl @ jt["axis"]
                out_ep = ep(self.runs[out].R)
                b_out = axis_world @ EulerParameters2G(out_ep)
                if in_node is None:
                    b = np.concatenate([np.zeros(3), b_out])
                    nodes_ = [self.run_nodes[out]]
                else:
                    b_in = axis_world @ EulerParameters2G(ep(R_in_world))
                    b = np.concatenate([np.zeros(3), -b_in, np.zeros(3), b_out])
                    nodes_ = [in_node, self.run_nodes[out]]
                mbs.AddObject(ii.ObjectGenericODE2(nodeNumbers=nodes_, massMatrix=Ir * np.outer(b, b)))
        mbs.Assemble()


def spatial_frequencies(spec, theta, joints="locked", elements=16, axial_ratio=AXIAL_RATIO,
                        extrapolate=True):
    """As `frequencies`, for a spatial spec on 3-D geometrically exact beams. Their two-node
    elements converge as h^2 (h the element length), so by default the result is Richardson's
    extrapolation (4 f(h/2) - f(h)) / 3 from `elements` and 2 `elements` a beam (the modes of
    both paired in ascending order)."""
    if joints not in ("locked", "free"):
        raise ValueError("joints: 'locked' or 'free'")

    def solve(n):
        arm = ExudynSpatialArm(spec, theta, elements=n, locked=(joints == "locked"),
                               axial_ratio=axial_ratio)
        values = constrained_eigenvalues(*_linearisation(arm.mbs))
        if joints == "free":
            values = values[len(arm.joints):]
        return np.sqrt(np.maximum(values, 0.0)) / TWO_PI

    coarse = solve(elements)
    if not extrapolate:
        return coarse
    fine = solve(2 * elements)
    n = min(coarse.size, fine.size)
    return (4.0 * fine[:n] - coarse[:n]) / 3.0


# --------------------------------------------------------------------------------------------
# flexarm's side of the comparisons (shared by tests/test_exudyn.py and bench/exudyn_transient.py)
# --------------------------------------------------------------------------------------------

BUNDLED = "canterbury_arm"
TRANSIENT_AMPLITUDE = (3.0, 2.0, 0.5)    # N m
TRANSIENT_PULSE = 0.5                    # s: tau = A sin(pi t / 0.5) for 0.5 s, then zero
TRANSIENT_END = 2.0                      # s
TRANSIENT_MODES = 4                      # clamped_mass modes a link of flexarm's converged basis


def _root():
    from pathlib import Path
    return Path(__file__).resolve().parents[1]


def transient_torques(t):
    """The open-loop torques of the transient comparison (N m)."""
    if t < TRANSIENT_PULSE:
        return np.asarray(TRANSIENT_AMPLITUDE) * math.sin(math.pi * t / TRANSIENT_PULSE)
    return np.zeros(len(TRANSIENT_AMPLITUDE))


def with_basis(spec, shape, modes):
    """The spec with every beam's bending family (and bending_z, torsion of a spatial beam: two
    torsion modes fewer, at least one) replaced by `modes` modes of `shape`."""
    from flexarm.spec.types import FlexibleBody
    chain = []
    for e in spec.chain:
        if isinstance(e, FlexibleBody):
            e = dataclasses.replace(
                e, flexible=dataclasses.replace(e.flexible, shape=shape, modes=modes),
                bending_z=(dataclasses.replace(e.bending_z, shape=shape, modes=modes)
                           if e.bending_z is not None else None),
                torsion=(dataclasses.replace(e.torsion, shape=shape, modes=max(1, modes - 2))
                         if e.torsion is not None else None))
        chain.append(e)
    return dataclasses.replace(spec, chain=tuple(chain))


def transient_spec_text(modes=TRANSIENT_MODES, shape="clamped_mass"):
    """The bundled arm's YAML with each beam's `flexible` written as `modes` modes of `shape`,
    undamped, and `foreshortening: true` (the planar spec of the transient comparison)."""
    import re
    text = (_root() / "robot_specs" / f"{BUNDLED}.yaml").read_text()
    text, count = re.subn(
        r"^(\s*)flexible: \{EI: ([0-9.eE+-]+),[^}]*\}",
        lambda m: (f"{m.group(1)}flexible: {{EI: {m.group(2)}, modes: {modes}, shape: {shape}, "
                   f"damping_ratio: 0.0}}\n{m.group(1)}foreshortening: true"),
        text, flags=re.M)
    if count != 2:
        raise ValueError(f"{BUNDLED}.yaml: expected two beams written as 'flexible: {{EI: ...}}'")
    return text


def flexarm_transient(model, torques, t_end, theta0, t_eval):
    """flexarm's open-loop run from rest at theta0: M(q) qdd = [tau; 0] - h(q, qd) - K q - D qd
    (no gravity term: the comparison's arms have none) by scipy's solve_ivp (DOP853, rtol 1e-10,
    atol 1e-12) on model.numeric(). Returns the samples at t_eval as transient() does."""
    from scipy.integrate import solve_ivp
    if model.spec.has_gravity:
        raise ValueError("flexarm_transient: gravity is outside the comparison")
    num = model.numeric()
    n, nj = model.n, model.nj
    K, D = model.K, model.D

    def rhs(t, x):
        q, qd = x[:n], x[n:]
        f = -num.bias(q, qd) - K @ q - D @ qd
        f[:nj] += torques(t)
        return np.concatenate([qd, np.linalg.solve(num.mass_matrix(q), f)])

    x0 = np.zeros(2 * n)
    x0[:nj] = theta0
    sol = solve_ivp(rhs, (0.0, t_end), x0, method="DOP853", rtol=1e-10, atol=1e-12,
                    t_eval=np.clip(t_eval, 0.0, t_end))
    if not sol.success:
        raise RuntimeError(f"flexarm_transient: {sol.message}")
    q = sol.y[:n].T
    tips = {name: q[:, list(idx)] @ np.asarray(model.integrals[name].psi_tip, float)
            for name, idx in model.beam_coords.items()}
    return {"t": sol.t, "theta": q[:, :nj], "tip": tips}


def transient_comparison(elements=16, step=5e-4, modes=TRANSIENT_MODES, shape="clamped_mass"):
    """Both codes' runs of the transient comparison: (flexarm's, Exudyn's, the spec)."""
    import flexarm
    spec = flexarm.spec.load_spec_text(transient_spec_text(modes, shape), f"{BUNDLED}_transient.yaml")
    theta0 = np.zeros(len(spec.joints))
    exu_run = transient(spec, transient_torques, TRANSIENT_END, theta0, elements=elements, step=step)
    fa_run = flexarm_transient(flexarm.derive(spec), transient_torques, TRANSIENT_END, theta0,
                               exu_run["t"])
    return fa_run, exu_run, spec


def flexarm_transient_of(modes, shape, t_eval):
    """flexarm's run of the transient comparison in another basis (Exudyn's does not depend on
    it): the arm of transient_spec_text(modes, shape)."""
    import flexarm
    spec = flexarm.spec.load_spec_text(transient_spec_text(modes, shape), f"{BUNDLED}_transient.yaml")
    return flexarm_transient(flexarm.derive(spec), transient_torques, TRANSIENT_END,
                             np.zeros(len(spec.joints)), t_eval)


# --------------------------------------------------------------------------------------------
# the convergence table of docs/basis.md
# --------------------------------------------------------------------------------------------

TABLE_MODES = {"polynomial": (2, 4, 6, 7), "clamped_free": (2, 4, 6, 8), "clamped_mass": (2, 4, 6, 8)}


def _percent(err):
    """A relative error in %, two significant digits; below 0.001 % (the cable model's own
    discretisation error is some 1e-6 to 1e-5 relative) "< 0.001"."""
    value = 100.0 * err
    if abs(value) < 0.001:
        return "< 0.001"
    digits = max(0, 1 - math.floor(math.log10(abs(value))))
    return f"{value:+.{digits}f}"


def convergence_table(elements=16):
    """The bundled arm at theta = 0: its first three natural frequencies, joints locked and free,
    from Exudyn (`elements` cable elements a beam) and from flexarm for each shape family and
    number of modes a link (TABLE_MODES), each with its error relative to Exudyn's in %, as a
    Markdown table."""
    import flexarm
    from flexarm.model.analysis import arm_frequencies
    spec = flexarm.load_spec(_root() / "robot_specs" / f"{BUNDLED}.yaml")
    theta = np.zeros(len(spec.joints))
    ref = {j: frequencies(spec, theta, j, elements=elements)[:3] for j in ("locked", "free")}
    lines = ["| model | modes a link | joints locked: f1, Hz (error, %) | f2 | f3 "
             "| joints free: f1, Hz (error, %) | f2 | f3 |",
             "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
             f"| Exudyn, {elements} cable elements a beam | | "
             + " | ".join(f"{f:#.4g}" for j in ("locked", "free") for f in ref[j]) + " |"]
    for shape, counts in TABLE_MODES.items():
        for modes in counts:
            got = arm_frequencies(flexarm.derive(with_basis(spec, shape, modes)), theta)
            cells = [f"{got[f'joints_{j}'][k]:#.4g} ({_percent(got[f'joints_{j}'][k] / ref[j][k] - 1.0)})"
                     for j in ("locked", "free") for k in range(3)]
            lines.append(f"| flexarm, {shape} | {modes} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
