"""ctypes mirrors of the emitted NAME_control.h structures (same field order and sizes)."""
from __future__ import annotations

import ctypes

from ..emit.api import LQG_ENTRIES, STRUCTS, WORK_STRUCTS, work_conditions
from ..shapers import MAX_IMPULSES


def model_params_struct(arm, real="double"):
    """The ctypes class of the emitted NAME_params (the runtime parameters) of an ArmData."""
    R = ctypes.c_double if real == "double" else ctypes.c_float
    fields = [(r.field, R * r.size if r.components else R) for r in arm.runtime]
    return type("params", (ctypes.Structure,), {"_fields_": fields or [("unused", ctypes.c_char)]})


def set_model_params(struct, runtime, values):
    """Write the flat runtime vector `values` (Model.runtime order) into a NAME_params mirror."""
    from ..spec.runtime import runtime_slices
    for r, at in runtime_slices(runtime):
        if r.components:
            field = getattr(struct, r.field)
            for i, value in enumerate(values[at]):
                field[i] = float(value)
        else:
            setattr(struct, r.field, float(values[at.start]))
    return struct


def _mirror(struct, sizes, types, has=None):
    """The ctypes class of NAME_<struct.name> from its table (api.STRUCTS or WORK_STRUCTS); `has`:
    work_conditions, for the fields an arm has."""
    fields = []
    for f in struct.fields:
        if has is not None and not has[f.when]:
            continue
        count = 1
        for factor in filter(None, f.size.split("*")):
            count *= sizes.get(factor) or int(factor)
        fields.append((f.name, types[f.ctype] * count if f.size else types[f.ctype]))
    return type(struct.name, (ctypes.Structure,), {"_fields_": fields})


def _sizes(ks):
    return {"NQ": ks.nq, "NT": len(ks.arm.task.rows), "NJ": ks.nj, "NE1": max(ks.ne, 1),
            "NP": ks.np, "NJ3": ks.arm.trajectory_size, "NV": ks.arm.task_dimension,
            "NPOSE": ks.arm.pose_size, "SHAPER": MAX_IMPULSES, "LQG": LQG_ENTRIES}


def control_structs(ks, real="double"):
    """(Params, State, Measurement, Desired, Trajectory, Sensing) ctypes Structure classes for `ks`."""
    R = ctypes.c_double if real == "double" else ctypes.c_float
    sizes = _sizes(ks)
    types = {"real": R, "int": ctypes.c_int, "long": ctypes.c_long,
             "params": model_params_struct(ks.arm, real)}
    Params, State, Measurement, Desired, Trajectory = (
        _mirror(next(s for s in STRUCTS if s.name == n), sizes, types)
        for n in ("control_params", "control_state", "measurement", "desired", "trajectory"))

    class Sensing(ctypes.Structure):
        _fields_ = [("realistic", ctypes.c_int), ("encoder_step", R), ("cutoff_hz", R)]

    return Params, State, Measurement, Desired, Trajectory, Sensing


def control_work_struct(ks, real="double"):
    """The ctypes class of NAME_control_work (the controller's workspace) for `ks`."""
    R = ctypes.c_double if real == "double" else ctypes.c_float
    sizes, has = _sizes(ks), work_conditions(ks.arm)
    types = {"real": R, "int": ctypes.c_int}
    for struct in WORK_STRUCTS:      # each refers only to those before it
        types[struct.name] = _mirror(struct, sizes, types, has)
    return types["control_work"]


def fill(struct, **values):
    """Set scalar fields and array fields (from any array-like) of a ctypes Structure."""
    import numpy as np
    for name, value in values.items():
        field = getattr(struct, name)
        if hasattr(field, "__len__"):
            for i, v in enumerate(np.asarray(value).reshape(-1)):
                field[i] = int(v) if isinstance(field[0], int) else float(v)
        else:
            setattr(struct, name, value)
    return struct
