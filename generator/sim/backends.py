"""The two closed-loop backends over the emitted code. Both log the same rows (emit/simulate.py's
log_columns) and, operation for operation, do the same thing:
* c: the emitted C with the simulation driver, compiled once per content hash into a cache
  directory ($FLEXARM_CACHE, default ~/.cache/flexarm) and called through ctypes, a chunk of
  control periods per call (NAME_simulate_chunk over a caller-owned NAME_sim_state), so that
  Ctrl-C is answered between chunks; the result is bit-identical to one call of NAME_simulate.
* python: the emitted NAME_control.py / NAME_model.py with the same RK4 and sensing in Python.

The cache is not trusted: each library's sha256, recorded when it was built (LIBRARY_DIGEST,
written after the library), is checked before it is loaded, and an entry that does not match (or
is missing, or cannot be loaded) is built again, in a temporary directory renamed into place.
"""
from __future__ import annotations

import ctypes
import hashlib
import importlib.util
import os
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from .. import controller as flexarm_controller
from ..cache import cache_root, file_sha256, in_fallback, use_fallback, write_file_atomically
from ..emit.simulate import SIMULATOR_RUNTIME, log_columns, log_width, simulator_sources
from ..errors import FlexarmError
from ..filters import butter2_design
from ..model.arm_data import GAUGES_PER_BEAM, SPATIAL_FAMILIES
from .cstructs import control_structs, fill, model_params_struct, set_model_params
from .setup import shaper_arrays
from .integrators import CODES as INTEGRATOR_CODES
from .integrators import STEPS

CC = os.environ.get("CC", "cc")
C_FLAGS = ["-std=c99", "-O2", "-shared", "-fPIC"]
LIBRARY = "libsimulate.so"
# the library's sha256 at build time, in `sha256sum` format ("HEX  libsimulate.so")
LIBRARY_DIGEST = LIBRARY + ".sha256"
# Wall time aimed at per C call of a chunked run: long enough that the calls cost nothing
# (a call is a few microseconds), short enough that Ctrl-C is answered at once.
CHUNK_SECONDS = 0.02
FIRST_CHUNK_PLANT_STEPS = 2000    # the first call's size, in RK4 steps, before any is timed


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during a run. A KeyboardInterrupt, so it stops whatever called the run, carrying
    what ran: status, done (control periods completed) and their log rows; flexarm.sim.run's
    simulate() adds .run, the partial Run."""

    def __init__(self, status, done, log):
        super().__init__()
        self.status, self.done, self.log = status, done, log
        self.run = None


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


def _discard(root: Path, entry: Path):
    """Remove a bad cache entry: renamed aside first (one atomic step, so no reader sees it half
    removed), then deleted. Someone else may have moved it already."""
    aside = Path(tempfile.mkdtemp(prefix=".stale-", dir=root))
    try:
        os.rename(entry, aside / "entry")
    except FileNotFoundError:
        pass
    finally:
        shutil.rmtree(aside, ignore_errors=True)


def _install(root: Path, name: str, make, valid) -> Path:
    target = root / name
    if valid(target):
        return target
    root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=".build-", dir=root))
    try:
        make(tmp)
        for _ in range(5):
            try:
                os.rename(tmp, target)      # atomic; fails if target exists and is not empty
                return target
            except OSError:
                pass
            if valid(target):               # built meanwhile by another process: use that one
                shutil.rmtree(tmp, ignore_errors=True)
                return target
            _discard(root, target)          # a bad entry (corrupt, partial, a stray file)
        raise FlexarmError(f"cannot install the cache entry {target}: it keeps being replaced")
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def cache_entry(name: str, make, valid) -> Path:
    """The cache directory `name`, when valid(path) accepts it; else made anew: make(tmp) fills a
    temporary directory beside it, which is then renamed into place (a concurrent builder's
    valid entry wins). If the cache cannot be written, the private temporary cache is used."""
    root = cache_root()
    try:
        return _install(root, name, make, valid)
    except OSError as exc:
        if in_fallback(root):
            raise
        return _install(use_fallback(root, exc.strerror or exc), name, make, valid)


def library_valid(entry: Path) -> bool:
    """True if entry's library is there and its sha256 is the one recorded when it was built."""
    try:
        recorded = (entry / LIBRARY_DIGEST).read_text().split()
        return len(recorded) == 2 and recorded[1] == LIBRARY and \
            recorded[0] == file_sha256(entry / LIBRARY)
    except (OSError, UnicodeDecodeError):
        return False


def _c_key(files) -> str:
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name] + b"\0")
    digest.update(" ".join([CC] + C_FLAGS).encode())
    return digest.hexdigest()[:32]


# simulation libraries this process compiled (a sweep over runtime values compiles one)
COMPILE_COUNT = [0]


def _compile(files, directory: Path):
    COMPILE_COUNT[0] += 1
    for name, data in files.items():
        (directory / name).write_bytes(data)
    c_files = [str(directory / n) for n in sorted(files) if n.endswith(".c") and n != SIMULATOR_RUNTIME]
    try:
        result = subprocess.run([CC, *C_FLAGS, "-I", str(directory), *c_files, "-o",
                                 str(directory / LIBRARY), "-lm"], capture_output=True, text=True)
    except OSError as exc:    # not a cache problem: no compiler
        raise FlexarmError(f"cannot run the C compiler {CC!r} ({exc.strerror or exc}): install "
                           "one, set CC, or use --backend python") from None
    if result.returncode != 0:
        raise FlexarmError(f"compiling the simulation failed:\n{result.stderr[-4000:]}")
    library = directory / LIBRARY
    os.chmod(library, 0o555)           # nothing writes into a built library
    write_file_atomically(directory / LIBRARY_DIGEST, f"{file_sha256(library)}  {LIBRARY}\n".encode())


def build_c(controller, plant) -> Path:
    """The compiled simulation library: from the cache when its content hash is there and the
    library is intact (its recorded sha256), else compiled."""
    files = sources(controller, plant)
    return cache_entry(_c_key(files), lambda d: _compile(files, d), library_valid) / LIBRARY


def load_library(controller, plant) -> ctypes.CDLL:
    """build_c's library, loaded. One that verifies yet cannot be loaded (removed by a concurrent
    rebuild between the check and the load) is built again once."""
    library = build_c(controller, plant)
    try:
        return ctypes.CDLL(str(library))
    except OSError:
        _discard(library.parent.parent, library.parent)
    library = build_c(controller, plant)
    try:
        return ctypes.CDLL(str(library))
    except OSError as exc:
        raise FlexarmError(f"cannot load the simulation library {library}: {exc}") from None


class _InterruptFlag:
    """While active (in the main thread, with Python's default SIGINT handler), Ctrl-C sets .set
    instead of raising KeyboardInterrupt somewhere in the middle of the chunk loop."""

    def __init__(self):
        self.set = False
        self.previous = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread() and \
                signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self.previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def _handler(self, signum, frame):
        self.set = True

    def __exit__(self, *exc):
        if self.previous is not None:
            signal.signal(signal.SIGINT, self.previous)
        return False


def _next_chunk(periods, elapsed):
    scale = CHUNK_SECONDS / max(elapsed, 1e-6)
    return int(min(max(periods * min(max(scale, 0.25), 4.0), 1), 1_000_000))


def run_c(controller, plant, setup, x0, timer=None, chunk=None):
    """(status, steps done, log) of the run, a chunk of control periods per C call
    (NAME_simulate_chunk): `chunk` periods per call, or by default as many as take about
    CHUNK_SECONDS; chunk=0 runs it in one call of NAME_simulate. Ctrl-C is answered between
    chunks by raising Interrupted with what ran. timer, if given, is a list that receives the
    wall time of the run alone (not of building the library). controller and plant are the
    pipeline's output (flexarm.pipeline.Generated) of each arm."""
    controller_ks = controller.kernels
    name = controller_ks.name
    lib = load_library(controller, plant)
    Params, _, _, _, Trajectory, Sensing = control_structs(controller_ks)
    p = Params()
    getattr(lib, f"{name}_control_default_params")(ctypes.byref(p))
    fill(p, mode=setup.mode, Kp=setup.Kp, Kd=setup.Kd, Lambda=setup.Lambda, Kn=setup.Kn, mu=setup.mu,
         Gamma=setup.Gamma, adapt=setup.adapt, alpha0=setup.alpha0, dt=setup.dt, **(setup.lqg or {}))
    set_model_params(p.model, controller_ks.arm.runtime, setup.model_params)
    plant_arm = plant.kernels.arm
    plant_params = set_model_params(model_params_struct(plant_arm)(), plant_arm.runtime,
                                    setup.plant_params)
    events = list(setup.events)

    def apply_events(done):
        """The payload events due before control period `done`, applied in place."""
        while events and events[0].step <= done:
            event = events.pop(0)
            set_model_params(plant_params, plant_arm.runtime, event.plant_params)
            if event.model_params is not None:
                set_model_params(p.model, controller_ks.arm.runtime, event.model_params)
                fill(p, alpha0=event.alpha0)
            if event.mu is not None:
                p.mu = event.mu
    amplitudes, times = shaper_arrays(setup)
    tr = fill(Trajectory(), kind=setup.trajectory_kind, start=setup.trajectory_start,
              end=setup.trajectory_end, move_time=setup.move_time, rest_time=setup.rest_time,
              moves=setup.moves, shaper_impulses=len(amplitudes), shaper_amplitude=amplitudes,
              shaper_time=times)
    sensing = fill(Sensing(), realistic=int(setup.realistic), encoder_step=setup.encoder_step,
                   cutoff_hz=setup.cutoff_hz)
    width = log_width(controller_ks.nq, controller_ks.nj, controller_ks.np, controller_ks.arm.task_dimension)
    n = setup.n_steps
    log = np.zeros((n, width))
    x = np.ascontiguousarray(x0, dtype=float).copy()
    D = ctypes.POINTER(ctypes.c_double)
    noise = None if setup.noise is None else np.ascontiguousarray(setup.noise, dtype=float)
    noise_p = None if noise is None else noise.ctypes.data_as(D)
    x_p, log_p = x.ctypes.data_as(D), log.ctypes.data_as(D)
    start = time.perf_counter()
    if chunk == 0 and not events:
        done = ctypes.c_int(0)
        fn = getattr(lib, f"{name}_simulate")
        fn.restype = ctypes.c_int
        status = fn(ctypes.byref(p), ctypes.byref(plant_params), ctypes.byref(tr),
                    ctypes.byref(sensing), n, setup.substeps, INTEGRATOR_CODES[setup.integrator], x_p,
                    noise_p, log_p,
                    ctypes.byref(done))
        if timer is not None:
            timer.append(time.perf_counter() - start)
        return status, done.value, log[:done.value]
    size_of = getattr(lib, f"{name}_sim_state_size")
    size_of.restype = ctypes.c_long
    state = (ctypes.c_double * ((size_of() + 7) // 8))()    # 8-byte aligned, as its members
    init = getattr(lib, f"{name}_simulate_init")
    init.restype = ctypes.c_int
    step = getattr(lib, f"{name}_simulate_chunk")
    step.restype = ctypes.c_int
    step.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                     ctypes.c_void_p, ctypes.c_long, ctypes.c_int, ctypes.c_int, D, D, D,
                     ctypes.POINTER(ctypes.c_long)]
    done = ctypes.c_long(0)
    periods = chunk or max(1, FIRST_CHUNK_PLANT_STEPS // setup.substeps)
    with _InterruptFlag() as interrupt:
        try:
            apply_events(0)
            status = init(ctypes.byref(p), ctypes.byref(sensing), x_p, ctypes.byref(state))
            while status == 0 and done.value < n and not interrupt.set:
                began = time.perf_counter()
                apply_events(done.value)
                until = min(n, done.value + periods, events[0].step if events else n)
                status = step(ctypes.byref(p), ctypes.byref(plant_params), ctypes.byref(tr),
                              ctypes.byref(sensing), ctypes.byref(state), until, setup.substeps,
                              INTEGRATOR_CODES[setup.integrator], x_p, noise_p, log_p, ctypes.byref(done))
                if not chunk:
                    periods = _next_chunk(periods, time.perf_counter() - began)
        except KeyboardInterrupt:       # no flag (not the main thread, a custom handler)
            interrupt.set = True
            status = 0
    if timer is not None:
        timer.append(time.perf_counter() - start)
    if interrupt.set and status == 0 and done.value < n:     # a stop of its own comes first
        raise Interrupted(status, done.value, log[:done.value])
    return status, done.value, log[:done.value]


def _import(path, name):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _python_entry(py: dict) -> Path:
    """The cache entry holding the .py files `py` (name -> bytes), by their content hash (an
    entry whose files differ from them is written again)."""
    digest = hashlib.sha256(b"".join(py[n] for n in sorted(py)))

    def valid(entry):
        try:
            return all((entry / n).read_bytes() == data for n, data in py.items())
        except OSError:
            return False

    def make(directory):
        for n, data in py.items():
            (directory / n).write_bytes(data)

    return cache_entry("py-" + digest.hexdigest()[:32], make, valid)


def python_modules(controller, plant):
    """(Controller of the package's flexarm.controller on the controller arm's emitted model,
    the plant's emitted model module), the emitted .py files written into the cache."""
    files = sources(controller, plant)
    target = _python_entry({n: data for n, data in files.items() if n.endswith(".py")})
    name, plant_name = controller.kernels.name, plant.kernels.name
    model = _import(target / f"{name}_model.py", f"{name}_model")
    plant_model = _import(target / f"{plant_name}_model.py", f"{plant_name}_model_plant")
    return controller_for(model, controller.kernels.arm), plant_model


def model_module(made):
    """The emitted NAME_model.py of `made` (pipeline output) alone, written into the cache and
    imported: what needs the model's functions and no controller (a spatial arm has none yet)."""
    name = f"{made.kernels.name}_model.py"
    target = _python_entry({name: made.files[name]})
    return _import(target / name, f"{made.kernels.name}_model_only")


def controller_for(model_module, arm):
    """The package's Python controllers (flexarm.controller) on an emitted model module, with the
    model's ArmData."""
    data = flexarm_controller.Arm(
        model_module, task_rows=arm.task.rows, K_ee=arm.K_ee, D_ee=arm.D_ee, ik_kind=arm.ik.kind,
        ik_geometry=arm.ik.planar_values(), gauge_fits={b.name: b.fit for b in arm.gauges},
        gauge_positions=[b.positions for b in arm.gauges] or [[0.0] * GAUGES_PER_BEAM],
        spatial=not arm.planar, gravity=arm.gravity,
        gauge_twist_fits=None if arm.planar else {b.name: b.twist_fit for b in arm.gauges},
        gauge_families=None if arm.planar else {
            b.name: tuple(f in b.families for f in SPATIAL_FAMILIES) for b in arm.gauges})
    return flexarm_controller.Controller(data)


def params_of(model_module, values):
    """The emitted Python module's Params holding the flat runtime vector `values`."""
    out, k = {}, 0
    for name, size, vector in model_module.PARAM_FIELDS:
        out[name] = tuple(float(v) for v in values[k:k + size]) if vector else float(values[k])
        k += size
    return model_module.Params(**out)


class _RateFilter:
    """flexarm_butter2 + flexarm_rate_step, the same operations in Python."""

    def __init__(self, cutoff_hz, sample_hz):
        self.b0, self.b1, self.b2, self.a1, self.a2 = butter2_design(cutoff_hz, sample_hz)

    def channel(self):
        return [0.0, 0.0, 0.0, False]   # z1, z2, previous, primed

    def rate(self, s, x, dt):
        raw = (x - s[2]) / dt if s[3] else 0.0
        s[2], s[3] = x, True
        return self.filter(s, raw)

    def filter(self, s, raw):
        """flexarm_butter2_step"""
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
    p.Kn = setup.Kn
    p.Gamma, p.adapt, p.alpha0, p.dt = setup.Gamma, setup.adapt, setup.alpha0, setup.dt
    for name, value in (setup.lqg or {}).items():
        setattr(p, name, value)
    p.model = params_of(ctl.model, setup.model_params)
    plant_params = params_of(plant, setup.plant_params)
    events = list(setup.events)

    def apply_events(k):
        nonlocal plant_params
        while events and events[0].step <= k:
            event = events.pop(0)
            plant_params = params_of(plant, event.plant_params)
            if event.model_params is not None:
                p.model, p.alpha0 = params_of(ctl.model, event.model_params), event.alpha0
            if event.mu is not None:
                p.mu = event.mu

    apply_events(0)
    tr = ctl.Trajectory(setup.trajectory_kind, setup.trajectory_start, setup.trajectory_end,
                        setup.move_time, setup.rest_time, setup.moves, *shaper_arrays(setup))
    s = ctl.ControlState()
    status = ctl.control_init(p, s, x0[:nj])
    nv = ks.arm.task_dimension
    cols = log_columns(nq, nj, np_, nv)
    log = np.zeros((setup.n_steps, log_width(nq, nj, np_, nv)))
    if status:
        return status, 0, log[:0]
    x = np.array(x0, dtype=float)
    filt = _RateFilter(setup.cutoff_hz, 1 / setup.dt)
    spatial = not ks.arm.planar
    channels = {"joints": [filt.channel() for _ in range(nj)],
                "tip": [filt.channel() for _ in range(6 if spatial else 3)],
                "modes": [filt.channel() for _ in range(max(ne, 1))]}
    beams = [(b.name, np.array(b.curvature_from_modes), np.array(b.modes_from_curvature), b.coords)
             for b in ks.arm.gauges]
    previous_rotation = []      # the measured tip's last rotation (spatial), none yet

    def true_tip(x):
        """The plant's tip pose (a spatial arm's as its 16-value transform) and its rate."""
        q, qd = x[:nq], x[nq:]
        Jt, Je = plant.jacobians(plant_params, q)
        rhodot = Jt @ qd[:nj] + (Je @ qd[nj:] if ne else 0.0)
        pose = np.ravel(plant.tip_transform(plant_params, q)) if spatial else plant.tip_pose(plant_params, q)
        return pose, rhodot

    def coordinates(pose):
        """A pose as the log's task coordinates."""
        return flexarm_controller.transform_coordinates(pose) if spatial else pose

    def twist_step(T):
        """flexarm_simulate.c's sim_twist_step: the position differenced, the angular velocity
        log(R_k R_{k-1}^T) / dt, each through the rate filter."""
        R, pos = flexarm_controller._split(T)
        w = flexarm_controller._so3_log(flexarm_controller._mul_t(R, previous_rotation[0])) \
            if previous_rotation else [0.0, 0.0, 0.0]
        previous_rotation[:] = [R]
        out = [filt.rate(channels["tip"][i], pos[i], setup.dt) for i in range(3)]
        return np.array(out + [filt.filter(channels["tip"][3 + i], w[i] / setup.dt) for i in range(3)])

    def sense(x, noise):
        rho, rhodot = true_tip(x)
        if not setup.realistic:
            pad = np.zeros(max(ne, 1) - ne)
            return ctl.Measurement(x[:nj], x[nq:nq + nj], rho, rhodot,
                                   np.concatenate([x[nj:nq], pad]), np.concatenate([x[nq + nj:], pad]))
        step = setup.encoder_step
        theta = np.array([step * np.floor(v / step + 0.5) for v in x[:nj]])
        thetadot = np.array([filt.rate(channels["joints"][i], theta[i], setup.dt) for i in range(nj)])
        tips, qe, at = [], np.zeros(max(ne, 1)), 0
        for name, psi2, from_curvature, coords in beams:
            readings = psi2.shape[0]   # a spatial beam's: GAUGES per family it has
            kappa = psi2 @ x[coords[0]:coords[-1] + 1] + noise[at:at + readings]
            at += readings
            tips += list(ctl.gauges(name, kappa))
            qe[coords[0] - nj:coords[-1] + 1 - nj] = from_curvature @ kappa
        if spatial:
            rho_m = np.ravel(ctl.model.tip_transform_from_beam_tips(p.model, theta, np.array(tips)))
            rhodot_m = twist_step(rho_m)
        else:
            rho_m = ctl.model.tip_pose_from_beam_tips(p.model, theta, np.array(tips))
            rhodot_m = np.array([filt.rate(channels["tip"][i], rho_m[i], setup.dt) for i in range(3)])
        qedot = np.array([filt.rate(channels["modes"][i], qe[i], setup.dt) for i in range(len(qe))])
        return ctl.Measurement(theta, thetadot, rho_m, rhodot_m, qe, qedot)

    def f(x, u):
        return np.concatenate([x[nq:], plant.forward_dynamics(plant_params, x[:nq], x[nq:], u)])

    h = setup.dt / setup.substeps
    advance = STEPS[setup.integrator]
    no_noise = np.zeros(sum(b.readings for b in ks.arm.gauges))
    k = 0
    try:
        for k in range(setup.n_steps):
            t = k * setup.dt
            apply_events(k)
            m = sense(x, no_noise if setup.noise is None else setup.noise[k])
            status, d = ctl.trajectory_point(tr, t)
            if status:
                return status, k, log[:k]
            status, tau = ctl.control_step(p, s, t, m, d)
            if status:
                return status, k, log[:k]
            rho, rhodot = true_tip(x)
            row = log[k]
            row[0] = t
            for name, value in (("x", x), ("rho", coordinates(rho)), ("rhodot", rhodot),
                                ("rho_measured", coordinates(m.rho)), ("rho_d", coordinates(d.rho)),
                                ("rhodot_d", d.rhodot), ("tau", tau),
                                ("tau_ff", s.tau_ff), ("tau_fb", s.tau_fb),
                                ("alpha_hat", s.alpha_hat)):
                start, width = cols[name]
                row[start:start + width] = value
            try:
                for _ in range(setup.substeps):     # the C runtime's step, same operation order
                    x = advance(lambda y: f(y, tau), x, h)
            except plant.ModelError:
                return ctl.ERR_PLANT, k, log[:k]
    except KeyboardInterrupt:       # periods 0 .. k-1 completed
        raise Interrupted(0, k, log[:k]) from None
    return 0, setup.n_steps, log
