"""Plausibility warnings: values a spec may hold but a real arm does not (a mass written in grams,
a length in millimetres, a stiffness in N mm^2). Warnings, not errors: an unusual arm stays
possible; each says what it expected. The command line prints them (`--quiet` silences them).
"""
from __future__ import annotations

import math

from .types import FlexibleBody, RigidBody

# Ranges of real arms, generous on purpose: a warning should mean "check the units".
MAX_LENGTH_M = 30.0               # the longest space manipulators are about 17 m
MIN_BEAM_DENSITY, MAX_BEAM_DENSITY = 0.01, 200.0   # kg/m: a thin carbon tube to a steel boom
MAX_RIGID_DENSITY = 1000.0        # kg/m of a rigid link: motors and gearboxes included
MAX_MODE_HZ = 10_000.0            # a structural mode above this is a unit mistake, and needs a
                                  # plant step far finer than any control loop's
MIN_MODE_HZ = 0.01
MAX_PAYLOAD_RATIO = 1000.0        # payload / arm mass: the paper's arm carries 0.6 times its own
FIRST_ROOT = 1.8751040687119611   # the clamped-free beam's first root, b_1 L


def first_cantilever_hz(beam: FlexibleBody, EI=None) -> float:
    """The first clamped-free frequency of the beam alone (its flexible.EI, or the EI given): the
    scale of its stiffness."""
    EI = beam.flexible.EI if EI is None else EI
    rho_a = beam.mass / beam.length
    return FIRST_ROOT ** 2 / (2 * math.pi) * math.sqrt(EI / (rho_a * beam.length ** 4))


def spec_warnings(spec) -> list:
    """[(key path, message)] for the spec's implausible values."""
    out = []
    for i, entry in enumerate(spec.chain):
        if isinstance(entry, (RigidBody, FlexibleBody)):
            path = f"chain[{i}].body"
            if entry.length > MAX_LENGTH_M:
                out.append((f"{path}.length", f"a {entry.length:g} m link is longer than any real "
                            f"arm's (expected at most {MAX_LENGTH_M:g} m; lengths are in metres)"))
        if isinstance(entry, FlexibleBody):
            density = entry.mass / entry.length
            if not MIN_BEAM_DENSITY <= density <= MAX_BEAM_DENSITY:
                out.append((f"chain[{i}].body.mass", f"the beam's mass per length is {density:.3g} "
                            f"kg/m (expected {MIN_BEAM_DENSITY:g} to {MAX_BEAM_DENSITY:g} kg/m; masses "
                            "are in kg, lengths in m)"))
            for key, EI in (("flexible", entry.flexible.EI),
                            ("bending_z", entry.bending_z.EI if entry.bending_z else None)):
                f1 = first_cantilever_hz(entry, EI) if EI is not None else None
                if f1 is not None and not MIN_MODE_HZ <= f1 <= MAX_MODE_HZ:
                    out.append((f"chain[{i}].body.{key}.EI", f"EI = {EI:g} N m^2 with this mass and "
                                f"length puts the beam's first clamped mode at {f1:.3g} Hz (expected "
                                f"{MIN_MODE_HZ:g} Hz to {MAX_MODE_HZ:g} Hz; EI is in N m^2)"))
            if entry.torsion is not None:
                t = entry.torsion
                f1 = math.sqrt(t.GJ / t.polar_inertia) / (4 * entry.length)   # (pi / 2L) c / 2 pi
                if not MIN_MODE_HZ <= f1 <= MAX_MODE_HZ:
                    out.append((f"chain[{i}].body.torsion.GJ", f"GJ = {t.GJ:g} N m^2 and "
                                f"polar_inertia = {t.polar_inertia:g} kg m put the shaft's first "
                                f"clamped mode at {f1:.3g} Hz (expected {MIN_MODE_HZ:g} Hz to "
                                f"{MAX_MODE_HZ:g} Hz; GJ is in N m^2, polar_inertia in kg m)"))
        elif isinstance(entry, RigidBody) and entry.length > 0:
            density = entry.mass / entry.length
            if density > MAX_RIGID_DENSITY:
                out.append((f"chain[{i}].body.mass", f"the link's mass per length is {density:.3g} "
                            f"kg/m (expected at most {MAX_RIGID_DENSITY:g} kg/m; masses are in kg, "
                            "lengths in m)"))
    arm_mass = sum(e.mass for e in spec.chain if isinstance(e, (RigidBody, FlexibleBody)))
    if arm_mass > 0 and spec.payload.mass > MAX_PAYLOAD_RATIO * arm_mass:
        out.append(("payload.mass", f"the payload is {spec.payload.mass / arm_mass:.3g} times the "
                    f"arm's mass (expected at most {MAX_PAYLOAD_RATIO:g} times, though the paper's "
                    "method is for large payloads; masses are in kg)"))
    return out


def mode_warnings(beam_frequencies) -> list:
    """[(key, message)] for assumed modes above MAX_MODE_HZ (from flexarm check's beam table)."""
    out = []
    for beam in beam_frequencies:
        high = [f for f in beam["frequencies_hz"] if f > MAX_MODE_HZ]
        if high:
            out.append((beam["name"], f"beam {beam['name']} has a mode at {high[0]:.3g} Hz (expected "
                        f"below {MAX_MODE_HZ:g} Hz: check EI's units, or use fewer modes)"))
    return out


def pose_warnings(pose) -> list:
    """An angle above 2 pi is most likely degrees read as radians."""
    return [("--pose", f"angle {k + 1} is {v:g} rad ({math.degrees(v):.4g} degrees): angles are in "
             f"radians (for degrees write e.g. {v:g}*pi/180)")
            for k, v in enumerate(pose) if abs(v) > 2 * math.pi]
