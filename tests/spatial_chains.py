"""Random spatial chains with their Pinocchio models, for the tests of the spatial model and its
reference: axes off z, rotated offsets, full physical inertia tensors, gravity, optionally beams
(which Pinocchio gets as the rigid rods they are when straight)."""
from __future__ import annotations

import numpy as np
import pinocchio as pin


def _vec(v):
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def _random_inertia(rng, m):
    """(c, I_c about the centre of mass, I_o about the frame origin): I_c = tr(S) 1 - S of a
    random positive second-moment tensor S (so physical: PSD and the triangle inequalities)."""
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    S = Q @ np.diag(m * rng.uniform(0.001, 0.02, 3)) @ Q.T
    I_c = np.trace(S) * np.eye(3) - S
    c = rng.uniform(-0.15, 0.15, 3)
    I_o = I_c + m * (c @ c * np.eye(3) - np.outer(c, c))
    return c, I_c, I_o


def _inertia_yaml(I):
    I = [[float(v) for v in row] for row in I]
    return (f"{{xx: {I[0][0]!r}, yy: {I[1][1]!r}, zz: {I[2][2]!r}, xy: {I[0][1]!r}, "
            f"xz: {I[0][2]!r}, yz: {I[1][2]!r}}}")


def _random_axis(rng):
    pick = rng.integers(4)
    if pick < 3:
        a = np.zeros(3)
        a[pick] = rng.choice([-1.0, 1.0])
        return a
    a = rng.standard_normal(3)
    return a / np.linalg.norm(a)


def random_chain(seed, flexible=False):
    """(YAML text, pinocchio model, ee frame id) of a random spatial chain; with `flexible`
    some bodies are beams (bending in y, optionally z, torsion, foreshortening), which Pinocchio
    gets as rigid rods (m, c = (L/2, 0, 0), I_o = diag(rhoJ_p L or 0, mL^2/3, mL^2/3))."""
    rng = np.random.default_rng(seed)
    lines = [f"name: chain{seed}", "chain:"]
    model = pin.Model()
    parent, placement = 0, pin.SE3.Identity()     # current frame in the parent joint's frame
    armature = []
    nj = int(rng.integers(2, 5))
    count = 0

    def rigid_body():
        nonlocal placement, count
        count += 1
        m = float(rng.uniform(0.2, 3.0))
        c, I_c, I_o = _random_inertia(rng, m)
        off, rot = rng.uniform(-0.3, 0.3, 3), rng.uniform(-np.pi, np.pi, 3)
        lines.append(f"  - body: {{name: b{count}, length: 0.3, mass: {m!r}, first_moment: "
                     f"{_vec(m * c)}, inertia: {_inertia_yaml(I_o)}, offset: {_vec(off)}, "
                     f"rotation: {_vec(rot)}}}")
        if parent > 0:
            model.appendBodyToJoint(parent, pin.Inertia(m, c, I_c), placement)
        placement = placement * pin.SE3(pin.rpy.rpyToMatrix(*rot), off)

    def beam():
        nonlocal placement, count
        count += 1
        m, L = float(rng.uniform(0.1, 1.0)), float(rng.uniform(0.2, 0.8))
        shape = ["polynomial", "clamped_free", "clamped_mass"][rng.integers(3)]
        lines.extend(["  - body:", f"      name: b{count}", f"      length: {L!r}",
                  f"      mass: {m!r}",
                  f"      flexible: {{EI: 40.0, modes: {rng.integers(1, 4)}, shape: {shape}}}"])
        jx = 0.0
        if rng.random() < 0.7:
            lines.append(f"      bending_z: {{EI: 70.0, modes: {rng.integers(1, 3)}, "
                         f"shape: {shape}}}")
        if rng.random() < 0.7:
            rho_j = float(rng.uniform(1e-4, 1e-3))
            jx = rho_j * L
            lines.append(f"      torsion: {{GJ: 20.0, polar_inertia: {rho_j!r}, "
                         f"modes: {rng.integers(1, 3)}, shape: {shape}}}")
        if rng.random() < 0.5:
            lines.append("      foreshortening: true")
        if parent > 0:
            # about the centre (L/2, 0, 0): diag(jx, mL^2/12, mL^2/12)
            model.appendBodyToJoint(parent, pin.Inertia(m, np.array([L / 2, 0, 0]),
                                                        np.diag([jx, m * L * L / 12,
                                                                 m * L * L / 12])), placement)
        placement = placement * pin.SE3(np.eye(3), np.array([L, 0.0, 0.0]))

    if rng.random() < 0.5:
        rigid_body()                    # a fixed base body before the first joint
    for j in range(nj):
        axis, rotor = _random_axis(rng), float(rng.uniform(0.0, 0.5))
        lines.append(f"  - joint: {{name: j{j + 1}, axis: {_vec(axis)}, rotor_inertia: {rotor!r}}}")
        parent = model.addJoint(parent, pin.JointModelRevoluteUnaligned(axis), placement, f"j{j}")
        placement = pin.SE3.Identity()
        armature.append(rotor)
        for _ in range(int(rng.integers(1, 3))):
            if flexible and rng.random() < 0.6:
                beam()
            else:
                rigid_body()
    m = float(rng.uniform(0.1, 4.0))
    c, I_c, I_o = _random_inertia(rng, m)
    lines.append(f"payload: {{mass: {m!r}, first_moment: {_vec(m * c)}, "
                 f"inertia: {_inertia_yaml(I_o)}}}")
    model.appendBodyToJoint(parent, pin.Inertia(m, c, I_c), placement)
    ee = rng.uniform(-0.2, 0.2, 3)
    lines.append(f"end_effector: {{offset: {_vec(ee)}}}")
    lines.append("gravity: [0.0, 0.0, -9.81]")
    frame = model.addFrame(pin.Frame("ee", parent, placement * pin.SE3(np.eye(3), ee),
                                     pin.FrameType.OP_FRAME))
    model.armature = np.array(armature)
    model.gravity.linear = np.array([0.0, 0.0, -9.81])
    return "\n".join(lines) + "\n", model, frame
