"""Rigid lumping of consecutive bodies in the straight pose (every beam undeflected, every joint
angle zero), for the corresponding rigid robot (docs/physics.md) and for the tip load of
the clamped_mass shapes (docs/physics.md). Reproducible on every machine: the planar sums are
IEEE operations on Python floats, the spatial ones MP's rounded once (flexarm.reproducible)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..reproducible import MP, matrix, mpf, to_array, to_float
from ..spec import FlexibleBody, Joint, Spec
from ..spec.geometry import rigid_view


@dataclass(frozen=True)
class Lumped:
    """Mass m, first moment (mx, my) and inertia Izz about a frame's origin, and `reach`: where
    the lumped stretch ends (the next joint or the end of the chain) in that frame."""
    m: float = 0.0
    mx: float = 0.0
    my: float = 0.0
    Izz: float = 0.0
    reach: tuple = (0.0, 0.0)


def _rigid_view(body):
    """(m, cx, cy, I, attachment) of a body held straight: a uniform beam has c = mL/2, I = mL^2/3."""
    if isinstance(body, FlexibleBody):
        L, m = body.length, body.mass
        return m, m * L / 2.0, 0.0, m * L * L / 3.0, (L, 0.0)
    return body.mass, body.first_moment, body.first_moment_y, body.inertia, body.attachment


def lump(items, payload=None, cross_joints=False) -> Lumped:
    """Lump the bodies of `items` (chain entries in order) into one rigid body about the frame of
    the first; stop at a joint unless cross_joints (joints then count at angle zero)."""
    m = mx = my = inertia = 0.0
    ox = oy = 0.0
    for item in items:
        if isinstance(item, Joint):
            if not cross_joints:
                break
            continue
        bm, cx, cy, bi, (ax, ay) = _rigid_view(item)
        # parallel-axis shift of a body whose frame sits at (ox, oy), same orientation
        m += bm
        mx += bm * ox + cx
        my += bm * oy + cy
        inertia += bi + 2.0 * (ox * cx + oy * cy) + bm * (ox * ox + oy * oy)
        ox, oy = ox + ax, oy + ay
    else:
        if payload is not None:
            pm = payload.mass
            m += pm
            mx += pm * ox + payload.first_moment
            my += pm * oy + payload.first_moment_y
            inertia += (payload.inertia + 2.0 * (ox * payload.first_moment + oy * payload.first_moment_y)
                        + pm * (ox * ox + oy * oy))
    return Lumped(m, mx, my, inertia, (ox, oy))


def rigid_links(spec: Spec):
    """(base_reach, [Lumped per joint]): the position of joint 1 in the base frame, and each
    rigid link i about joint i's frame (the last link holds the payload)."""
    chain = list(spec.chain)
    joint_positions = [k for k, e in enumerate(chain) if isinstance(e, Joint)]
    base = lump(chain[:joint_positions[0]])
    links = []
    for i, k in enumerate(joint_positions):
        last = i == len(joint_positions) - 1
        links.append(lump(chain[k + 1:], payload=spec.payload if last else None))
    return base.reach, links


def beam_tip_load(spec: Spec, beam: FlexibleBody) -> Lumped:
    """Everything outboard of `beam` lumped rigidly about its tip, joints at zero: its mass and
    its inertia about the tip (rotor inertias are not included)."""
    chain = list(spec.chain)
    k = next(i for i, e in enumerate(chain) if e is beam)
    return lump(chain[k + 1:], payload=spec.payload, cross_joints=True)


@dataclass(frozen=True)
class Lumped3:
    """The spatial lump: mass m, first moment s (3) and inertia I (3 x 3) about a frame's origin in
    its axes, and where the lumped stretch ends in that frame: `reach` (3) and `rotation` (3 x 3)."""
    m: float
    s: tuple
    inertia: tuple
    reach: tuple
    rotation: tuple


def lump3(items, payload=None, cross_joints=False) -> Lumped3:
    """`lump` for a spatial chain: bodies (beams straight, joints at zero) in the first frame; in
    MP and rounded once (flexarm.reproducible: numpy's 3 x 3 products are the BLAS's)."""
    m, s, inertia = MP.mpf(0), MP.matrix(3, 1), MP.matrix(3, 3)
    R, o = MP.eye(3), MP.matrix(3, 1)

    def add(bm, bs, bI):
        nonlocal m, s, inertia
        # a body whose frame sits at o with axes R: s' = m o + R s, and the parallel-axis shift
        # I' = R I R^T + m (|o|^2 1 - o o^T) + ([o]x [R s]x)^sym terms, written out:
        bm = mpf(bm)
        ws = R * matrix(bs)
        oo, ows = (o.T * o)[0], (o.T * ws)[0]
        inertia = inertia + R * matrix(bI) * R.T + bm * (oo * MP.eye(3) - o * o.T) \
            + (2 * ows * MP.eye(3) - o * ws.T - ws * o.T)
        m += bm
        s = s + bm * o + ws

    for item in items:
        if isinstance(item, Joint):
            if not cross_joints:
                break
            continue
        bm, bs, bI, offset, R_offset = rigid_view(item)
        add(bm, bs, bI)
        o, R = o + R * matrix(offset), R * matrix(R_offset)
    else:
        if payload is not None:
            add(payload.mass, np.array(payload.moment3, dtype=float),
                np.array(payload.tensor, dtype=float))
    return Lumped3(to_float(m), tuple(to_array(s)[:, 0]), tuple(map(tuple, to_array(inertia))),
                   tuple(to_array(o)[:, 0]), tuple(map(tuple, to_array(R))))


def rigid_links3(spec: Spec):
    """(base, [Lumped3 per joint]) of a spatial chain, as rigid_links."""
    chain = list(spec.chain)
    joint_positions = [k for k, e in enumerate(chain) if isinstance(e, Joint)]
    base = lump3(chain[:joint_positions[0]])
    links = []
    for i, k in enumerate(joint_positions):
        last = i == len(joint_positions) - 1
        links.append(lump3(chain[k + 1:], payload=spec.payload if last else None))
    return base, links


def beam_tip_load3(spec: Spec, beam: FlexibleBody) -> Lumped3:
    """Everything outboard of `beam` lumped rigidly about its tip in the tip's axes."""
    chain = list(spec.chain)
    k = next(i for i, e in enumerate(chain) if e is beam)
    return lump3(chain[k + 1:], payload=spec.payload, cross_joints=True)
