"""Rotations of the spec language in numpy (docs/physics.md): a joint turns its frame by
Rodrigues' formula about its unit axis, an offset's `rotation` [roll, pitch, yaw] is URDF's
R = Rz(yaw) Ry(pitch) Rx(roll)."""
from __future__ import annotations

import numpy as np


def skew(v) -> np.ndarray:
    """[v]x, with [v]x w = v x w."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def axis_rotation(axis, angle) -> np.ndarray:
    """Rot(axis, angle) = I + sin K + (1 - cos) K^2 for a unit axis, K = [axis]x."""
    K = skew(axis)
    return np.eye(3) + np.sin(angle) * K + (1.0 - np.cos(angle)) * K @ K


def rpy_matrix(rpy) -> np.ndarray:
    """Rz(yaw) Ry(pitch) Rx(roll), in MP and rounded once: it reaches the emitted code, and
    numpy's products and sines differ by CPU in the last bit (flexarm.reproducible)."""
    from ..reproducible import rpy_matrix as exact
    return exact(rpy)


def rigid_view(body):
    """(m, s, I_o, offset, R_offset) of a body held straight, in its frame: a uniform beam has
    s = (mL/2, 0, 0) and I_o = diag(rhoJ_p L, mL^2/3, mL^2/3) (its polar inertia only when it
    twists), its next frame at (L, 0, 0) unrotated."""
    if hasattr(body, "flexible"):
        L, m = body.length, body.mass
        polar = body.torsion.polar_inertia * L if body.torsion is not None else 0.0
        return (m, np.array([m * L / 2.0, 0.0, 0.0]), np.diag([polar, m * L * L / 3.0, m * L * L / 3.0]),
                np.array([L, 0.0, 0.0]), np.eye(3))
    return (body.mass, np.array(body.moment3, dtype=float), np.array(body.tensor, dtype=float),
            np.array(body.attachment3, dtype=float), rpy_matrix(body.rotation3))


def spatial_inertia(m, s, I_o) -> np.ndarray:
    """The 6 x 6 inertia of a body in (v, omega) of its frame origin: T = 1/2 w^T M w."""
    S = skew(s)
    return np.block([[m * np.eye(3), -S], [S, I_o]])
