"""The test suite's shared helpers, in one module: the bundled specs and their models (each built
once per session), seeded random states, relative errors, generating and compiling emitted code
(strict flags, ctypes), and a fast numeric evaluation of sympy expressions."""
from __future__ import annotations

import ctypes
import importlib.util
import sys
from functools import lru_cache
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp

import flexarm
from flexarm.sim.cstructs import control_structs as _structs
from flexarm.sim.cstructs import control_work_struct
from flexarm.sim.cstructs import fill
from flexarm.verify.clib import STRICT, CModel, compile_shared  # noqa: F401  (for the tests)

ROOT = Path(__file__).resolve().parents[1]
SPEC_DIR = ROOT / "robot_specs"
SPECS = sorted(SPEC_DIR.glob("*.yaml"))
ALL_SPEC_IDS = [p.stem for p in SPECS]
# the planar arms (controllers, the planar reference model) and the spatial ones
_PLANAR = {p.stem: flexarm.spec.load_spec(p).is_planar for p in SPECS}
SPEC_IDS = [name for name in ALL_SPEC_IDS if _PLANAR[name]]
SPATIAL_SPEC_IDS = [name for name in ALL_SPEC_IDS if not _PLANAR[name]]


# a hub and a flexible beam on one joint, the spec tests' reference; its lines: 1 name, 3 the joint,
# 4 the hub (mass: 1.0), 5-9 the beam (8 its mass), 10 the payload
SMALL_ARM = """\
name: arm
chain:
  - joint: {name: j1, rotor_inertia: 0.1}
  - body: {name: hub, length: 0.1, mass: 1.0, first_moment: 0.05, inertia: 0.01}
  - body:
      name: beam
      length: 0.5
      mass: 0.2
      flexible: {EI: 40.0, modes: 2, shape: clamped_free, damping_ratio: 0.01}
payload: {mass: 2.0, first_moment: 0.1, inertia: 0.05}
"""


# the new user's arm of the hardening and tuning issues: two 0.5 m flexible links of 0.1 kg,
# EI 1 N m^2, a 1 kg rigid elbow body between them, a 0.1 kg payload; its second joint is light
# (a high-frequency inertia of 0.00023 kg m^2): no gains certify at 200 Hz. Its shapes are the
# clamped-free ones the user got by default when those issues were filed (the default is now
# clamped_mass), so that the cases found on it stay the same arm
NEW_USER_ARM = """\
name: new_user
chain:
  - joint: {name: j1}
  - body:
      name: link1
      length: 0.5
      mass: 0.1
      flexible: {EI: 1.0, modes: 2, shape: clamped_free}
  - body: {name: elbow, length: 0.0, mass: 1.0}
  - joint: {name: j2}
  - body:
      name: link2
      length: 0.5
      mass: 0.1
      flexible: {EI: 1.0, modes: 2, shape: clamped_free}
payload: {mass: 0.1}
"""


# the paper's scenarios as they were before they took DOP853: RK4 at 1 kHz (5 substeps), for the
# tests of RK4's own behaviour (its stability bound, the rule of 10 steps a period)
PAPER_RK4 = (("integrator: dop853", "integrator: rk4"), ("substeps: 1 ", "substeps: 5 "))


@lru_cache(maxsize=None)
def model_of(name: str):
    return flexarm.derive(flexarm.load_spec(SPEC_DIR / f"{name}.yaml"))


@lru_cache(maxsize=None)
def reference_of(name: str):
    from flexarm.verify.reference import ReferenceModel
    return ReferenceModel(model_of(name).spec)


def random_states(model, count=50, seed=0):
    """Seeded (q, qd) pairs: joint angles over the whole circle, elastic coordinates scaled so
    tip deflections stay a few per cent of the beam length, rates of order one."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = np.concatenate([rng.uniform(-np.pi, np.pi, model.nj), 0.02 * rng.standard_normal(model.ne)])
        qd = rng.standard_normal(model.n)
        yield q, qd


def relative_error(actual, expected):
    """||actual - expected|| / ||expected|| (Frobenius); absolute where expected is zero."""
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    scale = np.linalg.norm(expected)
    return np.linalg.norm(actual - expected) / (scale if scale > 0 else 1.0)


def generate(model, outdir, real="double", **options):
    """The pipeline (flexarm.generate) into outdir: returns what it made (.outdir, .kernels)."""
    return flexarm.generate(model, outdir, real=real, **options)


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
        self.Work = control_work_struct(ks, real)
        self.work = self.Work()     # the workspace of step() without one (the calls never overlap)
        self.R = ctypes.c_double if real == "double" else ctypes.c_float
        self.dtype = np.float64 if real == "double" else np.float32
        for name in ("control_init", "control_step", "inverse_kinematics", "trajectory_point",
                     "plant_dynamics"):
            getattr(self.lib, f"{self.p}_{name}").restype = ctypes.c_int
        getattr(self.lib, f"{self.p}_control_step").argtypes = [
            ctypes.POINTER(self.Params), ctypes.POINTER(self.State), ctypes.POINTER(self.Work), self.R,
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

    def step(self, params, state, t, meas, des, work=None):
        tau = (self.R * self.ks.nj)()
        status = getattr(self.lib, f"{self.p}_control_step")(
            ctypes.byref(params), ctypes.byref(state), ctypes.byref(self.work if work is None else work),
            t, ctypes.byref(meas), ctypes.byref(des), tau)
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
    static {p}_control_work work_c;
    {p}_trajectory tr = {{0}};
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
            par.alpha0[i] = adapt[i] ? 0 : par.alpha0[i];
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
    loop.work = &work_c;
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


def to_casadi(exprs, symbols, inputs):
    """SX expressions for the sympy `exprs` (a list), with `symbols[i]` -> `inputs[i]`."""
    memo = {s: x for s, x in zip(symbols, inputs)}

    def conv(e):
        hit = memo.get(e)
        if hit is not None:
            return hit
        if e.is_Number:
            out = float(e)
        elif e.is_Add:
            out = 0
            for a in e.args:
                out = out + conv(a)
        elif e.is_Mul:
            out = 1
            for a in e.args:
                out = out * conv(a)
        elif e.is_Pow:
            base, exp = e.args
            out = conv(base) ** (int(exp) if exp.is_Integer else conv(exp))
        elif isinstance(e, sp.sin):
            out = ca.sin(conv(e.args[0]))
        elif isinstance(e, sp.cos):
            out = ca.cos(conv(e.args[0]))
        else:
            raise TypeError(f"cannot translate {type(e).__name__}")
        memo[e] = out
        return out

    return [conv(sp.sympify(e)) for e in exprs]


def evaluator(matrices, symbol_groups):
    """f(*arrays) -> list of numpy arrays shaped like `matrices`, the arguments bound to the
    sympy symbols of each group (lists of symbols)."""
    inputs = [ca.SX.sym(f"x{i}", len(g)) for i, g in enumerate(symbol_groups)]
    flat_symbols = [s for g in symbol_groups for s in g]
    flat_inputs = [x[k] for x in inputs for k in range(x.numel())]
    outs = []
    for m in matrices:
        m = sp.Matrix(m)
        entries = to_casadi(list(m), flat_symbols, flat_inputs)
        rows = [ca.horzcat(*entries[r * m.cols:(r + 1) * m.cols]) for r in range(m.rows)]
        outs.append(ca.vertcat(*rows))
    f = ca.Function("sympy_eval", inputs, outs)
    shapes = [sp.Matrix(m).shape for m in matrices]

    def call(*args):
        values = f(*args)
        values = values if isinstance(values, (list, tuple)) else [values]
        return [np.array(v).reshape(s) for v, s in zip(values, shapes)]
    return call
