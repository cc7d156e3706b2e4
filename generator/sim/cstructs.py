"""ctypes mirrors of the emitted NAME_control.h structures (same field order and sizes)."""
from __future__ import annotations

import ctypes


def control_structs(ks, real="double"):
    """(Params, State, Measurement, Desired, Trajectory) ctypes Structure classes for `ks`."""
    R = ctypes.c_double if real == "double" else ctypes.c_float
    nt, nj, ne1, np_, nj3 = len(ks.arm.task.rows), ks.nj, max(ks.ne, 1), ks.np, max(ks.nj, 3)

    class Params(ctypes.Structure):
        _fields_ = [("mode", ctypes.c_int), ("Kp", R * (nt * nt)), ("Kd", R * (nt * nt)),
                    ("Lambda", R * (nt * nt)), ("mu", R), ("Gamma", R * np_),
                    ("adapt", ctypes.c_int * np_), ("alpha0", R * np_), ("dt", R),
                    ("ik_tolerance", R), ("ik_max_iterations", ctypes.c_int),
                    ("ik_damping", R), ("rcond_min", R)]

    class State(ctypes.Structure):
        _fields_ = [("alpha_hat", R * np_), ("theta_warm", R * nj), ("q_ed", R * ne1),
                    ("q_ed_dot", R * ne1), ("tau_ff", R * nj), ("tau_fb", R * nj),
                    ("s_mu", R * nt), ("error_mu", R * nt), ("steps", ctypes.c_long)]

    class Measurement(ctypes.Structure):
        _fields_ = [("theta", R * nj), ("thetadot", R * nj), ("rho", R * 3), ("rhodot", R * 3),
                    ("q_e", R * ne1), ("q_edot", R * ne1)]

    class Desired(ctypes.Structure):
        _fields_ = [("rho", R * 3), ("rhodot", R * 3), ("rhoddot", R * 3)]

    class Trajectory(ctypes.Structure):
        _fields_ = [("kind", ctypes.c_int), ("start", R * nj3), ("end", R * nj3),
                    ("move_time", R), ("rest_time", R), ("moves", ctypes.c_int)]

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
