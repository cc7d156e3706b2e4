"""Test helpers for emitted code: generate, compile with strict flags, load with ctypes or import."""
from __future__ import annotations

import ctypes
import importlib.util
import sys
from pathlib import Path

import numpy as np

from flexarm.emit import emit
from flexarm.sim.cstructs import control_structs as _structs
from flexarm.sim.cstructs import fill
from flexarm.lower import lower
from flexarm.verify.clib import STRICT, CModel, compile_shared  # noqa: F401  (for the tests)


def eigen_include() -> str:
    """Eigen headers from the pip cmeel-eigen wheel (or Debian's libeigen3-dev)."""
    for candidate in [Path(sys.prefix) / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
                      / "site-packages" / "cmeel.prefix" / "include" / "eigen3",
                      Path("/usr/include/eigen3")]:
        if (candidate / "Eigen" / "Core").is_file():
            return str(candidate)
    import cmeel  # noqa: F401  (installed with cmeel-eigen)
    root = Path(cmeel.__file__).resolve().parents[1] / "cmeel.prefix" / "include" / "eigen3"
    return str(root)


def generate(model, outdir, real="double"):
    emit(lower(model), outdir, real=real)
    return Path(outdir)


def import_module(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def control_structs(ks, real="double"):
    return _structs(ks, real)[:5]


def set_fields(struct, **values):
    return fill(struct, **values)


def get(field):
    return np.array(list(field), dtype=float)


class CControl:
    """ctypes access to NAME_control.c (compiled with NAME_model.c and the runtime)."""

    def __init__(self, lib_path, ks, real="double"):
        self.lib = ctypes.CDLL(str(lib_path))
        self.ks, self.p = ks, ks.name
        (self.Params, self.State, self.Measurement, self.Desired,
         self.Trajectory) = control_structs(ks, real)
        self.R = ctypes.c_double if real == "double" else ctypes.c_float
        self.dtype = np.float64 if real == "double" else np.float32
        for name in ("control_init", "control_step", "inverse_kinematics", "trajectory_point",
                     "plant_dynamics"):
            getattr(self.lib, f"{self.p}_{name}").restype = ctypes.c_int
        getattr(self.lib, f"{self.p}_control_step").argtypes = [
            ctypes.POINTER(self.Params), ctypes.POINTER(self.State), self.R,
            ctypes.POINTER(self.Measurement), ctypes.POINTER(self.Desired),
            ctypes.POINTER(self.R)]
        getattr(self.lib, f"{self.p}_trajectory_point").argtypes = [
            ctypes.POINTER(self.Trajectory), self.R, ctypes.POINTER(self.Desired)]

    def array(self, values, n=None):
        values = np.asarray(values, dtype=float).reshape(-1)
        arr = (self.R * (n or max(values.size, 1)))()
        for i, v in enumerate(values):
            arr[i] = v
        return arr

    def default_params(self):
        p = self.Params()
        getattr(self.lib, f"{self.p}_control_default_params")(ctypes.byref(p))
        return p

    def init(self, params, theta0):
        state = self.State()
        status = getattr(self.lib, f"{self.p}_control_init")(
            ctypes.byref(params), ctypes.byref(state), self.array(theta0))
        return status, state

    def step(self, params, state, t, meas, des):
        tau = (self.R * self.ks.nj)()
        status = getattr(self.lib, f"{self.p}_control_step")(
            ctypes.byref(params), ctypes.byref(state), t, ctypes.byref(meas), ctypes.byref(des), tau)
        return status, get(tau)

    def inverse_kinematics(self, params, rho, warm):
        theta = (self.R * self.ks.nj)()
        status = getattr(self.lib, f"{self.p}_inverse_kinematics")(
            ctypes.byref(params), self.array(rho), self.array(warm), theta)
        return status, get(theta)

    def trajectory_point(self, traj, t):
        d = self.Desired()
        status = getattr(self.lib, f"{self.p}_trajectory_point")(ctypes.byref(traj), t, ctypes.byref(d))
        return status, d

    def gauges(self, beam, curvature):
        tip = (self.R * 2)()
        getattr(self.lib, f"{self.p}_gauges_{beam}")(self.array(curvature), tip)
        return get(tip)


CLOSED_LOOP_DRIVER = r"""
/* closed-loop test driver: the paper's experiments through the runtime's flexarm_closed_loop */
#include <stdio.h>
#include <stdlib.h>
#include "{p}_control.h"
#include "flexarm_rk4.h"

int main(int argc, char **argv)
{{
    int mode, i, k, steps;
    double duration;
    {p}_control_params par;
    {p}_control_state st;
    {p}_trajectory tr;
    {p}_loop loop;
    {R} x[2 * {P}_NQ], u[{P}_NJ], work[10 * {P}_NQ];
    static const {R} gamma[{P}_NP] = {{ {gamma} }};
    static const int adapt[{P}_NP] = {{ {adapt} }};
    if (argc != 3) {{
        return 3;
    }}
    mode = atoi(argv[1]);
    duration = atof(argv[2]);
    {p}_control_default_params(&par);
    par.mode = mode;
    par.mu = ({R})0.92;
    for (i = 0; i < 9; ++i) {{
        par.Kp[i] = 0;
        par.Kd[i] = 0;
    }}
    tr.kind = {P}_TRAJ_JOINT_QUINTIC;
    tr.move_time = 3;
    if (mode == {P}_MODE_ADAPTIVE) {{
        static const {R} kd[3] = {{ ({R})22.7, ({R})35.2, ({R})0.97 }};
        static const {R} a[3] = {{ ({R})0.785398163397448, ({R})0.785398163397448, 0 }};
        static const {R} b[3] = {{ ({R})1.37444678594553, ({R})1.37444678594553, ({R})1.0471975511966 }};
        for (i = 0; i < 3; ++i) {{
            par.Kd[4 * i] = kd[i];
            tr.start[i] = a[i];
            tr.end[i] = b[i];
        }}
        for (i = 0; i < {P}_NP; ++i) {{
            par.Gamma[i] = gamma[i];
            par.adapt[i] = adapt[i];
            par.alpha0[i] = adapt[i] ? 0 : {p}_param_values[i];
        }}
        tr.rest_time = 3;
        tr.moves = 8;
    }} else {{
        static const {R} kp[3] = {{ 420, 560, ({R})16.8 }}, kd[3] = {{ 12, 16, ({R})0.48 }};
        static const {R} a[3] = {{ ({R})-0.392699081698724, ({R})0.785398163397448, 0 }};
        static const {R} b[3] = {{ ({R})0.392699081698724, ({R})1.37444678594553, ({R})1.0471975511966 }};
        for (i = 0; i < 3; ++i) {{
            par.Kp[4 * i] = kp[i];
            par.Kd[4 * i] = kd[i];
            tr.start[i] = a[i];
            tr.end[i] = b[i];
        }}
        tr.rest_time = 0;
        tr.moves = 1;
    }}
    for (i = 0; i < 2 * {P}_NQ; ++i) {{
        x[i] = 0;
    }}
    for (i = 0; i < {P}_NJ; ++i) {{
        x[i] = tr.start[i];
        u[i] = 0;
    }}
    if ({p}_control_init(&par, &st, tr.start) != 0) {{
        return 2;
    }}
    loop.params = &par;
    loop.state = &st;
    loop.trajectory = &tr;
    steps = (int)(duration / (double)par.dt + 0.5);
    for (k = 0; k < steps; ++k) {{
        {R} t = ({R})k * par.dt;
        int status = flexarm_closed_loop({p}_plant_dynamics, NULL, {p}_loop_controller, &loop,
                                         2 * {P}_NQ, t, par.dt, 10, 1, x, u, work);
        if (status != 0) {{
            printf("status %d at step %d\n", status, k);
            return 1;
        }}
        printf("%.9e", (double)t);
        for (i = 0; i < {P}_NJ; ++i) {{
            printf(" %.9e", (double)u[i]);
        }}
        for (i = 0; i < 2 * {P}_NQ; ++i) {{
            printf(" %.9e", (double)x[i]);
        }}
        printf("\n");
    }}
    return 0;
}}
"""


def closed_loop_driver(ks, real, adapted_names=(), gammas=()):
    gamma = [0.0] * ks.np
    adapt = [0] * ks.np
    for name, g in zip(adapted_names, gammas):
        k = ks.parameter_names.index(name)
        gamma[k], adapt[k] = g, 1
    return CLOSED_LOOP_DRIVER.format(p=ks.name, P=ks.name.upper(), R=real,
                                     gamma=", ".join(repr(float(g)) for g in gamma),
                                     adapt=", ".join(map(str, adapt)))
