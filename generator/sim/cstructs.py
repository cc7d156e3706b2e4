"""ctypes mirrors of the emitted NAME_control.h structures (same field order and sizes)."""
from __future__ import annotations

import ctypes

from ..emit.api import STRUCTS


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


def control_structs(ks, real="double"):
    """(Params, State, Measurement, Desired, Trajectory) ctypes Structure classes for `ks`."""
    R = ctypes.c_double if real == "double" else ctypes.c_float
    nt, nj, ne1, np_, nj3 = len(ks.arm.task.rows), ks.nj, max(ks.ne, 1), ks.np, ks.arm.trajectory_size

    sizes = {"NT": nt, "NJ": nj, "NE1": ne1, "NP": np_, "NJ3": nj3, "NV": ks.arm.task_dimension,
             "NPOSE": ks.arm.pose_size}
    types = {"real": R, "int": ctypes.c_int, "long": ctypes.c_long,
             "params": model_params_struct(ks.arm, real)}

    def mirror(struct_name):
        """The ctypes class of NAME_<struct_name>, from the API table the header is rendered from."""
        struct = next(s for s in STRUCTS if s.name == struct_name)
        fields = []
        for f in struct.fields:
            count = 1
            for factor in filter(None, f.size.split("*")):
                count *= sizes.get(factor) or int(factor)
            fields.append((f.name, types[f.ctype] * count if f.size else types[f.ctype]))
        return type(struct_name, (ctypes.Structure,), {"_fields_": fields})

    Params, State, Measurement, Desired, Trajectory = (
        mirror(n) for n in ("control_params", "control_state", "measurement", "desired", "trajectory"))

    class Sensing(ctypes.Structure):
        _fields_ = [("realistic", ctypes.c_int), ("encoder_step", R), ("cutoff_hz", R)]

    return Params, State, Measurement, Desired, Trajectory, Sensing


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
