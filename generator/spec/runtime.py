"""Runtime parameters: the spec values that stay symbolic in the emitted code, so that one build
serves every payload the arm picks up (docs/spec.md, "Runtime parameters").

A spec's `runtime:` lists them by key path: `payload.mass`, `payload.first_moment`,
`payload.inertia` (`payload` alone is all three), a body's `NAME.mass`, `NAME.first_moment`,
`NAME.inertia` (rigid) or `NAME.mass`, `NAME.EI`, `NAME.bending_z.EI`, `NAME.GJ`,
`NAME.damping_ratio` (flexible). Left out, the payload's values are runtime; `runtime: []` folds
every value into the emitted constants. Shapes stay those of the spec's values: a clamped_mass
family keeps the modes of the payload it was written with.
"""
from __future__ import annotations

import dataclasses
import difflib
from dataclasses import dataclass

import numpy as np

from .types import FlexibleBody, RigidBody

DEFAULT_RUNTIME = ("payload",)
MASS_FIELDS = ("mass", "first_moment", "inertia")
PLANAR_MOMENT, SPATIAL_MOMENT = ("x", "y"), ("x", "y", "z")
SPATIAL_INERTIA = ("xx", "yy", "zz", "xy", "xz", "yz")
UNITS = {"mass": "kg", "first_moment": "kg m", "inertia": "kg m^2", "EI": "N m^2",
         "bending_z.EI": "N m^2", "GJ": "N m^2", "damping_ratio": "1"}
MEANING = {"mass": "mass", "first_moment": "first moment about the body frame's origin",
           "inertia": "inertia about the body frame's origin",
           "EI": "bending stiffness (deflection along y)",
           "bending_z.EI": "bending stiffness (deflection along z)",
           "GJ": "torsional stiffness", "damping_ratio": "modal damping ratio"}


@dataclass(frozen=True)
class RuntimeValue:
    """One runtime value: its key path, its field in the emitted NAME_params / Params, its
    components (() for a number) and the spec's values, one per component."""
    key: str
    owner: str            # "payload" or the body's name
    quantity: str         # "mass", "first_moment", "inertia", "EI", "bending_z.EI", "GJ", ...
    components: tuple
    values: tuple

    @property
    def field(self) -> str:
        return self.key.replace(".", "_")

    @property
    def size(self) -> int:
        return len(self.values)

    def to_json(self) -> dict:
        """What the manifest and `flexarm check --json` say of it: its key, its NAME_params
        member, its components, the spec's values and their unit."""
        return {"key": self.key, "field": self.field, "components": list(self.components),
                "default": list(self.values), "unit": self.unit}

    @property
    def names(self) -> tuple:
        """Each component's name, `payload.first_moment.x`, ...; the key alone for a number."""
        return tuple(f"{self.key}.{c}" for c in self.components) or (self.key,)

    @property
    def unit(self) -> str:
        return UNITS[self.quantity]

    @property
    def doc(self) -> str:
        what = "the payload's" if self.owner == "payload" else f"{self.owner}'s"
        parts = f" [{', '.join(self.components)}]" if self.components else ""
        return f"{what} {MEANING[self.quantity]}{parts} ({self.unit})"


def mass_values(body, quantity: str, planar: bool) -> tuple:
    """(components, values) of a rigid body's or the payload's mass property."""
    if quantity == "mass":
        return (), (float(body.mass),)
    if quantity == "first_moment":
        moment = body.moment3
        return (PLANAR_MOMENT, tuple(moment[:2])) if planar else (SPATIAL_MOMENT, tuple(moment))
    if planar:
        return (), (float(body.inertia),)
    (xx, xy, xz), (_, yy, yz), (_, _, zz) = body.tensor
    return SPATIAL_INERTIA, (xx, yy, zz, xy, xz, yz)


def available(spec) -> dict:
    """{key: RuntimeValue} of every value `spec` can make runtime, in spec order."""
    planar = spec.is_planar
    out = {}
    for entry in spec.chain:
        if isinstance(entry, RigidBody):
            for quantity in MASS_FIELDS:
                components, values = mass_values(entry, quantity, planar)
                key = f"{entry.name}.{quantity}"
                out[key] = RuntimeValue(key, entry.name, quantity, components, values)
        elif isinstance(entry, FlexibleBody):
            beam = [("mass", entry.mass), ("EI", entry.flexible.EI)]
            if entry.bending_z is not None:
                beam.append(("bending_z.EI", entry.bending_z.EI))
            if entry.torsion is not None:
                beam.append(("GJ", entry.torsion.GJ))
            beam.append(("damping_ratio", entry.flexible.damping_ratio))
            for quantity, value in beam:
                key = f"{entry.name}.{quantity}"
                out[key] = RuntimeValue(key, entry.name, quantity, (), (float(value),))
    for quantity in MASS_FIELDS:
        components, values = mass_values(spec.payload, quantity, planar)
        key = f"payload.{quantity}"
        out[key] = RuntimeValue(key, "payload", quantity, components, values)
    return out


def _expand(key: str) -> tuple:
    return tuple(f"payload.{q}" for q in MASS_FIELDS) if key == "payload" else (key,)


def runtime_problems(spec) -> list:
    """[(index into spec.runtime or None, message)]: keys that name nothing, a value listed twice,
    two keys whose emitted field names collide."""
    listed = DEFAULT_RUNTIME if spec.runtime is None else spec.runtime
    valid = available(spec)
    choices = ["payload", *valid]
    out, seen, fields = [], {}, {}
    if any(getattr(e, "name", "").lower() == "payload" for e in spec.chain) \
            and any(k.split(".")[0] == "payload" for k in listed):
        out.append((None, "a body is named 'payload', so 'payload.*' would name two things: "
                    "rename the body"))
    for i, key in enumerate(listed):
        if key != "payload" and key not in valid:
            hint = difflib.get_close_matches(key, choices, n=1, cutoff=0.6)
            extra = f"did you mean '{hint[0]}'? " if hint else ""
            out.append((i, f"unknown runtime value {key!r}: {extra}valid: {', '.join(choices)}"))
            continue
        for k in _expand(key):
            if k in seen:
                out.append((i, f"{k!r} is listed twice (also runtime[{seen[k]}])"))
                continue
            seen[k] = i
            field = valid[k].field
            if field in fields and fields[field] != k:
                out.append((i, f"{k!r} and {fields[field]!r} would both be the emitted field "
                            f"{field!r}: rename one of the bodies"))
            fields[field] = k
    return out


def runtime_values(spec) -> tuple:
    """The spec's runtime values (RuntimeValue), in the order listed (`payload` expanded in
    place). The loader has refused every key that names nothing."""
    listed = DEFAULT_RUNTIME if spec.runtime is None else spec.runtime
    valid = available(spec)
    out, seen = [], set()
    for key in listed:
        for k in _expand(key):
            if k in valid and k not in seen:
                seen.add(k)
                out.append(valid[k])
    return tuple(out)


def _replace_mass(body, quantity, values, planar):
    if quantity == "mass":
        return dataclasses.replace(body, mass=float(values[0]))
    if quantity == "first_moment":
        x, y, *z = [float(v) for v in values]
        return dataclasses.replace(body, first_moment=x, first_moment_y=y,
                                   first_moment_z=z[0] if z else body.first_moment_z)
    if planar:
        return dataclasses.replace(body, inertia=float(values[0]))
    xx, yy, zz, xy, xz, yz = [float(v) for v in values]
    return dataclasses.replace(body, inertia=zz, inertia_products=(xx, yy, xy, xz, yz))


def _replace_beam(beam, quantity, value):
    value = float(value)
    if quantity == "mass":
        return dataclasses.replace(beam, mass=value)
    if quantity == "EI":
        return dataclasses.replace(beam, flexible=dataclasses.replace(beam.flexible, EI=value))
    if quantity == "bending_z.EI":
        return dataclasses.replace(beam, bending_z=dataclasses.replace(beam.bending_z, EI=value))
    if quantity == "GJ":
        return dataclasses.replace(beam, torsion=dataclasses.replace(beam.torsion, GJ=value))
    return dataclasses.replace(beam, flexible=dataclasses.replace(beam.flexible,
                                                                  damping_ratio=value))


def with_values(spec, values: dict, runtime=None):
    """`spec` with the values {key: sequence of components (or a number)} written in, unchecked
    (the caller's values); `runtime`, if given, replaces its runtime list (() folds them all)."""
    planar = spec.is_planar
    valid = available(spec)
    by_owner = {}
    for key, v in values.items():
        if key not in valid:
            raise KeyError(f"{key!r} is not a value of {spec.name} (valid: {', '.join(valid)})")
        v = tuple(v) if isinstance(v, (list, tuple)) else (v,)
        if len(v) != valid[key].size:
            raise ValueError(f"{key}: expected {valid[key].size} values, got {len(v)}")
        by_owner.setdefault(valid[key].owner, []).append((valid[key].quantity, v))
    chain = []
    for entry in spec.chain:
        for quantity, v in by_owner.get(getattr(entry, "name", None), ()):
            if isinstance(entry, RigidBody):
                entry = _replace_mass(entry, quantity, v, planar)
            else:
                entry = _replace_beam(entry, quantity, v[0])
        chain.append(entry)
    payload = spec.payload
    for quantity, v in by_owner.get("payload", ()):
        payload = _replace_mass(payload, quantity, v, planar)
    changes = dict(chain=tuple(chain), payload=payload)
    if runtime is not None:
        changes["runtime"] = tuple(runtime)
    return dataclasses.replace(spec, **changes)


def runtime_slices(runtime):
    """(RuntimeValue, slice) of each runtime value: where its components sit in the flat
    runtime vector (Model.runtime order)."""
    k = 0
    for r in runtime:
        yield r, slice(k, k + r.size)
        k += r.size


def with_payload(runtime, vector, payload, planar: bool):
    """The flat runtime vector `vector` with the payload's entries those of `payload` (a spec
    Payload; None: no payload, every value 0)."""
    out = np.array(vector, dtype=float)
    for r, at in runtime_slices(runtime):
        if r.owner == "payload":
            out[at] = (0.0,) * r.size if payload is None else \
                mass_values(payload, r.quantity, planar)[1]
    return out


def scaled_payload(runtime, vector, k: float):
    """The flat runtime vector with the payload's entries times k."""
    out = np.array(vector, dtype=float)
    for r, at in runtime_slices(runtime):
        if r.owner == "payload":
            out[at] *= k
    return out


def split_vector(values: tuple, vector) -> dict:
    """{key: tuple of components} from one flat vector in the order of `values`."""
    return {r.key: tuple(float(x) for x in vector[at]) for r, at in runtime_slices(values)}
