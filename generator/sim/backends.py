"""The two closed-loop backends over the emitted code. Both log the same rows (emit/simulate.py's
log_columns) and, operation for operation, do the same thing:
* c: the emitted C with the simulation driver, compiled once per content hash into a cache
  directory ($FLEXARM_CACHE, default ~/.cache/flexarm) and called through ctypes: the whole run is
  one C call.
* python: the emitted NAME_control.py / NAME_model.py with the same RK4 and sensing in Python.
"""
from __future__ import annotations

import ctypes
import hashlib
import importlib.util
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from .. import controller as flexarm_controller
from ..cache import cache_root
from ..emit.simulate import SIMULATOR_RUNTIME, log_columns, log_width, simulator_sources
from ..errors import FlexarmError
from ..model.arm_data import GAUGES_PER_BEAM
from .cstructs import control_structs, fill

CC = os.environ.get("CC", "cc")
C_FLAGS = ["-std=c99", "-O2", "-shared", "-fPIC"]


def sources(controller, plant) -> dict:
    """Every file of the simulation library, from the pipeline's output (flexarm.pipeline.render)
    of the controller's arm and the plant's: the emitted code of the controller's arm, the
    plant's model (when it is another arm) and the driver."""
    files = dict(controller.files)
    if plant.kernels.name != controller.kernels.name:
        for name, data in plant.files.items():
            if name.startswith(plant.kernels.name + "_model."):
                files[name] = data
    for name, data in simulator_sources(controller.kernels, plant.kernels).items():
        files[name] = data
    return files


def build_c(controller, plant) -> Path:
    """The compiled simulation library, from the cache when its content hash is already there."""
    files = sources(controller, plant)
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name] + b"\0")
    digest.update(" ".join([CC] + C_FLAGS).encode())
    target = cache_root() / digest.hexdigest()[:32]
    library = target / "libsimulate.so"
    if library.is_file():
        return library
    cache_root().mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=cache_root()))
    try:
        for name, data in files.items():
            (tmp / name).write_bytes(data)
        c_files = [str(tmp / n) for n in sorted(files) if n.endswith(".c") and n != SIMULATOR_RUNTIME]
        result = subprocess.run([CC, *C_FLAGS, "-I", str(tmp), *c_files, "-o",
                                 str(tmp / "libsimulate.so"), "-lm"], capture_output=True, text=True)
        if result.returncode != 0:
            raise FlexarmError(f"compiling the simulation failed:\n{result.stderr[-4000:]}")
        try:
            os.rename(tmp, target)
        except OSError:           # built meanwhile by another process: use that one
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return library


def run_c(controller, plant, setup, x0, timer=None):
    """(status, steps done, log) of the whole run in one call of NAME_simulate; timer, if given,
    is a list that receives the wall time of that call alone (not of building the library).
    controller and plant are the pipeline's output (flexarm.pipeline.Generated) of each arm."""
    controller_ks = controller.kernels
    lib = ctypes.CDLL(str(build_c(controller, plant)))
    Params, _, _, _, Trajectory, Sensing = control_structs(controller_ks)
    p = Params()
    getattr(lib, f"{controller_ks.name}_control_default_params")(ctypes.byref(p))
    fill(p, mode=setup.mode, Kp=setup.Kp, Kd=setup.Kd, Lambda=setup.Lambda, mu=setup.mu,
         Gamma=setup.Gamma, adapt=setup.adapt, alpha0=setup.alpha0, dt=setup.dt)
    tr = fill(Trajectory(), kind=setup.trajectory_kind, start=setup.trajectory_start,
              end=setup.trajectory_end, move_time=setup.move_time, rest_time=setup.rest_time,
              moves=setup.moves)
    sensing = fill(Sensing(), realistic=int(setup.realistic), encoder_step=setup.encoder_step,
                   cutoff_hz=setup.cutoff_hz)
    width = log_width(controller_ks.nq, controller_ks.nj, controller_ks.np)
    log = np.zeros((setup.n_steps, width))
    x = np.ascontiguousarray(x0, dtype=float).copy()
    noise = np.ascontiguousarray(setup.noise, dtype=float)
    done = ctypes.c_int(0)
    D = ctypes.POINTER(ctypes.c_double)
    fn = getattr(lib, f"{controller_ks.name}_simulate")
    fn.restype = ctypes.c_int
    start = time.perf_counter()
    status = fn(ctypes.byref(p), ctypes.byref(tr), ctypes.byref(sensing), setup.n_steps,
                setup.substeps, x.ctypes.data_as(D), noise.ctypes.data_as(D),
                log.ctypes.data_as(D), ctypes.byref(done))
    if timer is not None:
        timer.append(time.perf_counter() - start)
    return status, done.value, log[:done.value]


def _import(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def python_modules(controller, plant):
    """(Controller of the package's flexarm.controller on the controller arm's emitted model,
    the plant's emitted model module), the emitted .py files written into the cache."""
    files = sources(controller, plant)
    digest = hashlib.sha256(b"".join(files[n] for n in sorted(files) if n.endswith(".py")))
    target = cache_root() / ("py-" + digest.hexdigest()[:32])
    if not target.is_dir():
        cache_root().mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=".py-", dir=cache_root()))
        for name, data in files.items():
            if name.endswith(".py"):
                (tmp / name).write_bytes(data)
        try:
            os.rename(tmp, target)
        except OSError:
            shutil.rmtree(tmp, ignore_errors=True)
    name, plant_name = controller.kernels.name, plant.kernels.name
    model = _import(target / f"{name}_model.py", f"{name}_model")
    plant_model = _import(target / f"{plant_name}_model.py", f"{plant_name}_model_plant")
    return controller_for(model, controller.kernels.arm), plant_model


def controller_for(model_module, arm):
    """The package's Python controllers (flexarm.controller) on an emitted model module, with the
    model's ArmData."""
    data = flexarm_controller.Arm(
        model_module, task_rows=arm.task.rows, K_ee=arm.K_ee, D_ee=arm.D_ee, ik_kind=arm.ik.kind,
        ik_geometry=arm.ik.planar_values(), gauge_fits={b.name: b.fit for b in arm.gauges},
        gauge_positions=[b.positions for b in arm.gauges] or [[0.0] * GAUGES_PER_BEAM])
    return flexarm_controller.Controller(data)


class _RateFilter:
    """flexarm_butter2 + flexarm_rate_step, the same operations in Python."""

    def __init__(self, cutoff_hz, sample_hz):
        k = np.tan(np.pi * cutoff_hz / sample_hz)
        r2 = np.sqrt(2.0)
        k2 = k * k
        norm = 1 / (1 + r2 * k + k2)
        self.b0 = k2 * norm
        self.b1 = 2 * self.b0
        self.b2 = self.b0
        self.a1 = 2 * (k2 - 1) * norm
        self.a2 = (1 - r2 * k + k2) * norm

    def channel(self):
        return [0.0, 0.0, 0.0, False]   # z1, z2, previous, primed

    def rate(self, s, x, dt):
        raw = (x - s[2]) / dt if s[3] else 0.0
        s[2], s[3] = x, True
        y = self.b0 * raw + s[0]
        s[0] = self.b1 * raw - self.a1 * y + s[1]
        s[1] = self.b2 * raw - self.a2 * y
        return y


def run_python(controller, plant, setup, x0, timer=None):
    ctl, plant_model = python_modules(controller, plant)
    start = time.perf_counter()
    try:
        return _python_loop(ctl, plant_model, controller.kernels, setup, x0)
    finally:
        if timer is not None:
            timer.append(time.perf_counter() - start)


def _python_loop(ctl, plant, controller_ks, setup, x0):
    ks = controller_ks
    nq, nj, ne, np_ = ks.nq, ks.nj, ks.ne, ks.np
    p = ctl.ControlParams()
    p.mode, p.Kp, p.Kd, p.Lambda, p.mu = setup.mode, setup.Kp, setup.Kd, setup.Lambda, setup.mu
    p.Gamma, p.adapt, p.alpha0, p.dt = setup.Gamma, setup.adapt, setup.alpha0, setup.dt
    tr = ctl.Trajectory(setup.trajectory_kind, setup.trajectory_start, setup.trajectory_end,
                        setup.move_time, setup.rest_time, setup.moves)
    s = ctl.ControlState()
    status = ctl.control_init(p, s, x0[:nj])
    cols = log_columns(nq, nj, np_)
    log = np.zeros((setup.n_steps, log_width(nq, nj, np_)))
    if status:
        return status, 0, log[:0]
    x = np.array(x0, dtype=float)
    filt = _RateFilter(setup.cutoff_hz, 1 / setup.dt)
    channels = {"joints": [filt.channel() for _ in range(nj)], "tip": [filt.channel() for _ in range(3)],
                "modes": [filt.channel() for _ in range(max(ne, 1))]}
    beams = [(b.name, np.array(b.curvature_from_modes), np.array(b.modes_from_curvature), b.coords)
             for b in ks.arm.gauges]

    def true_tip(x):
        q, qd = x[:nq], x[nq:]
        Jt, Je = plant.jacobians(q)
        rhodot = Jt @ qd[:nj] + (Je @ qd[nj:] if ne else 0.0)
        return plant.tip_pose(q), rhodot

    def sense(x, noise):
        rho, rhodot = true_tip(x)
        if not setup.realistic:
            pad = np.zeros(max(ne, 1) - ne)
            return ctl.Measurement(x[:nj], x[nq:nq + nj], rho, rhodot,
                                   np.concatenate([x[nj:nq], pad]), np.concatenate([x[nq + nj:], pad]))
        step = setup.encoder_step
        theta = np.array([step * np.floor(v / step + 0.5) for v in x[:nj]])
        thetadot = np.array([filt.rate(channels["joints"][i], theta[i], setup.dt) for i in range(nj)])
        tips, qe = [], np.zeros(max(ne, 1))
        for b, (name, psi2, from_curvature, coords) in enumerate(beams):
            kappa = psi2 @ x[coords[0]:coords[-1] + 1] + noise[b * GAUGES_PER_BEAM:(b + 1) * GAUGES_PER_BEAM]
            tips += list(ctl.gauges(name, kappa))
            qe[coords[0] - nj:coords[-1] + 1 - nj] = from_curvature @ kappa
        rho_m = ctl.model.tip_pose_from_beam_tips(theta, np.array(tips))
        rhodot_m = np.array([filt.rate(channels["tip"][i], rho_m[i], setup.dt) for i in range(3)])
        qedot = np.array([filt.rate(channels["modes"][i], qe[i], setup.dt) for i in range(len(qe))])
        return ctl.Measurement(theta, thetadot, rho_m, rhodot_m, qe, qedot)

    def f(x, u):
        return np.concatenate([x[nq:], plant.forward_dynamics(x[:nq], x[nq:], u)])

    h = setup.dt / setup.substeps
    for k in range(setup.n_steps):
        t = k * setup.dt
        m = sense(x, setup.noise[k])
        status, d = ctl.trajectory_point(tr, t)
        if status:
            return status, k, log[:k]
        status, tau = ctl.control_step(p, s, t, m, d)
        if status:
            return status, k, log[:k]
        rho, rhodot = true_tip(x)
        row = log[k]
        row[0] = t
        for name, value in (("x", x), ("rho", rho), ("rhodot", rhodot), ("rho_measured", m.rho),
                            ("rho_d", d.rho), ("rhodot_d", d.rhodot), ("tau", tau), ("tau_ff", s.tau_ff),
                            ("tau_fb", s.tau_fb), ("alpha_hat", s.alpha_hat)):
            start, width = cols[name]
            row[start:start + width] = value
        try:
            for _ in range(setup.substeps):     # flexarm_rk4_step, same operation order
                k1 = f(x, tau)
                k2 = f(x + h / 2 * k1, tau)
                k3 = f(x + h / 2 * k2, tau)
                k4 = f(x + h * k3, tau)
                x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        except plant.ModelError:
            return ctl.ERR_PLANT, k, log[:k]
    return 0, setup.n_steps, log
