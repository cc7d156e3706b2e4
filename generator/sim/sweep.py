"""`flexarm sweep`: one scenario over a grid or a Monte Carlo sample of
* mu            the mu of the mu-tip output,
* payload_scale the arm's payload (mass, first moment, inertia) times this, known to the
                controller: the range of payloads of the paper's section 8,
* parameter_error  every mass property of the controller's model (bodies, payload, rotors)
                times (1 + this) while the plant keeps the true values: a wrong model,
* gain_scale    Kp and Kd times this,
run in parallel on the local cores, or on a Dask cluster (dask.distributed) given its address.

Every point runs isolated (run_point_isolated): whatever goes wrong inside it becomes its row,
with completed false, the C status (or null) and the reason in `error`; a point never stops the
sweep. Rows reach the disk as their points finish (RowLog: sweep.jsonl, one JSON object a line,
flushed and fsync'd, and sweep.csv), so a killed sweep keeps every finished row and a rerun with
the same arguments can skip them (read_done, checked against sweep_meta.json's fingerprint).
The local process pool never outlives the sweep: on any exception or interrupt in this process
its pending points are cancelled and its workers terminated, and on Linux the workers die with
this process even when it is killed outright.
"""
from __future__ import annotations

import csv
import dataclasses
import functools
import hashlib
import io
import json
import math
import multiprocessing
import os
import signal
import sys
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import numpy as np

from ..cache import write_file_atomically
from ..errors import SpecError, capped
from ..spec import FlexibleBody, Joint, RigidBody
from ..spec.types import MAX_EI, MAX_FIRST_MOMENT, MAX_INERTIA, MAX_MASS, MIN_EI

DIMENSIONS = {"mu": None, "payload_scale": 1.0, "parameter_error": 0.0, "gain_scale": 1.0}
COLUMNS = list(DIMENSIONS) + ["completed", "status", "verdict", "residual_position_error",
                              "max_tracking_position_error", "max_tip_deflection", "max_torque",
                              "realtime_factor", "error"]
# name: (the values that make sense, in words; the test); every value must also be finite. The
# upper bounds are far past any real sweep (the paper's payloads are 0.5 to 10 times its own, and
# gains 1000 times a scenario's already diverge) and keep a typo such as 1e308 from reaching the
# runs and the figure's axes.
DOMAINS = {"mu": ("in [-10, 10]", lambda v: -10 <= v <= 10),
           "payload_scale": ("> 0 and <= 1000", lambda v: 0 < v <= 1e3),
           "parameter_error": ("> -1 and <= 1000", lambda v: -1 < v <= 1e3),
           "gain_scale": (">= 0 and <= 1e6", lambda v: 0 <= v <= 1e6)}
# the spec's own bounds of each runtime quantity (spec.types), for a sweep's runtime values
RUNTIME_DOMAINS = {
    "mass": (f">= 0 and <= {MAX_MASS:g}", lambda v: 0 <= v <= MAX_MASS),
    "first_moment": (f"in [{-MAX_FIRST_MOMENT:g}, {MAX_FIRST_MOMENT:g}]",
                     lambda v: abs(v) <= MAX_FIRST_MOMENT),
    "inertia": (f"in [0, {MAX_INERTIA:g}]", lambda v: 0 <= v <= MAX_INERTIA),
    "EI": (f"in [{MIN_EI:g}, {MAX_EI:g}]", lambda v: MIN_EI <= v <= MAX_EI),
    "bending_z.EI": (f"in [{MIN_EI:g}, {MAX_EI:g}]", lambda v: MIN_EI <= v <= MAX_EI),
    "GJ": (f"in [{MIN_EI:g}, {MAX_EI:g}]", lambda v: MIN_EI <= v <= MAX_EI),
    "damping_ratio": ("in [0, 1)", lambda v: 0 <= v < 1)}
# a spatial inertia tensor's components (its products of inertia may be negative)
TENSOR_DOMAIN = (f"in [{-MAX_INERTIA:g}, {MAX_INERTIA:g}]", lambda v: abs(v) <= MAX_INERTIA)
MAX_POINTS = 100_000    # a sweep's points, grid or Monte Carlo: days of runs on a cluster; more
                        # is a typo (and a grid's list of points would not fit the memory)
MAX_PROBLEMS = 20       # problems of a --grid or --ranges reported at once
MAX_SEED = 2 ** 32 - 1  # --seed: a 32-bit seed (numpy's SeedSequence takes any integer >= 0,
                        # but a larger one is a typo and a negative one its traceback)
# the status codes of the runtime and of NAME_control.h, in words (for a run whose metrics
# carry no verdict of their own)
JSONL, CSV, JSON, PNG = "sweep.jsonl", "sweep.csv", "sweep.json", "sweep.png"
META = "sweep_meta.json"
FORMAT = 1                      # of sweep.jsonl and sweep_meta.json
WORKER_DIED = ("the worker process died while running this point (a crash in the simulation, "
               "or it was killed)")


def runtime_dimensions(spec) -> dict:
    """{name: (the values that make sense, in words; the test)} of the spec's runtime values a
    sweep can set without a new build: `payload.mass`, a vector's component
    `payload.first_moment.x`, a beam's `b2.EI`, ..."""
    from ..spec.runtime import runtime_values
    return {name: _runtime_domain(r) for r in runtime_values(spec) for name in r.names}


def _runtime_domain(value):
    """(words, test) of a RuntimeValue's components: the spec's bounds of its quantity."""
    if value.quantity == "inertia" and value.components:
        return TENSOR_DOMAIN
    return RUNTIME_DOMAINS.get(value.quantity, (None, None))


def runtime_point_values(model, values, base):
    """The flat runtime vector `base` (Model.runtime order) with the point's runtime values
    (names of runtime_dimensions) written in."""
    from ..spec.runtime import runtime_slices
    out = np.array(base, dtype=float)
    for r, at in runtime_slices(model.runtime):
        for i, name in zip(range(at.start, at.stop), r.names):
            if name in values:
                out[i] = values[name]
    return out


def check_runtime(points, spec, flag):
    """SpecError for a point's runtime value that the spec does not have, or outside its
    domain (parse_grid and parse_ranges, before the spec is read, took any dotted name)."""
    runtime = runtime_dimensions(spec)
    problems = []
    for name in dict.fromkeys(k for point in points for k in point if k not in DIMENSIONS):
        if name not in runtime:
            problems.append(f"--{flag}: {name}: not a runtime value of {spec.name} (its runtime "
                            f"values: {', '.join(runtime) or 'none: its runtime: list is empty'})")
            continue
        for v in sorted({point[name] for point in points if name in point}):
            bad = value_problem(name, v, runtime)
            if bad:
                problems.append(f"--{flag}: {name}={v:g}: {bad}")
    _refuse(problems)


def columns_of(rows) -> list:
    """The table's columns for rows (or points) that may also set runtime values: COLUMNS with
    those names after the sweep's own dimensions."""
    extra = []
    for row in rows:
        extra += [k for k in row if k not in COLUMNS and k not in extra and k != "index"]
    at = COLUMNS.index("gain_scale") + 1
    return COLUMNS[:at] + extra + COLUMNS[at:]


def parse_grid(text: str, runtime=None) -> list:
    """"mu=0,0.5,0.92;payload_scale=1,10" -> the points of the full grid (dicts). `runtime`: the
    spec's runtime dimensions (runtime_dimensions), which may be swept too. Every problem (a name
    not swept, an empty or non-numeric value, a value outside DOMAINS) is a SpecError."""
    problems = []
    axes = _parse_assignments(text, "grid", problems, runtime)
    _check_grid_size(axes)
    values = {}
    for name, listed in axes.items():
        values[name] = []
        for item in (v.strip() for v in listed.split(",")):
            if not item:
                problems.append(f"--grid: {name}={listed}: an empty value (two commas, or one "
                                "at an end)")
                continue
            v = _number(item)
            if v is None:
                problems.append(f"--grid: {name}={item}: not a number")
                continue
            bad = value_problem(name, v, runtime)
            if bad:
                problems.append(f"--grid: {name}={item}: {bad}")
            values[name].append(v)
    _refuse(problems)
    names = list(values)
    return [dict(zip(names, combo)) for combo in _product([values[n] for n in names])]


def _check_grid_size(axes):
    """A SpecError when the grid of `axes` (name: its listed values, as text) has more than
    MAX_POINTS points: counted from the commas, before any value is parsed or a point made."""
    counts = {name: listed.count(",") + 1 for name, listed in axes.items()}
    total = math.prod(counts.values())
    if total > MAX_POINTS:
        product = " x ".join(f"{count} {name}" for name, count in counts.items())
        raise SpecError([f"--grid: {product} values make {total} points: the limit is "
                         f"{MAX_POINTS} (as for --samples): list fewer values, or sample the "
                         "space with --ranges and --samples"])


def _refuse(problems):
    """A SpecError of the problems, the first MAX_PROBLEMS of them and the count of the rest."""
    if problems:
        raise SpecError(capped(problems, MAX_PROBLEMS))


def parse_ranges(text: str, samples: int, seed: int, runtime=None) -> list:
    """"mu=0.8:1;payload_scale=0.5:2" -> `samples` uniform random points (seeded)."""
    problems = []
    if not 1 <= samples <= MAX_POINTS:
        problems.append(f"--samples: {samples}: must be between 1 and {MAX_POINTS}")
    axes = _parse_assignments(text, "ranges", problems, runtime)
    bounds = {}
    for name, r in axes.items():
        parts = [p.strip() for p in r.split(":")]
        b = [_number(p) for p in parts]
        if len(parts) != 2 or None in b:
            problems.append(f"--ranges: {name}={r}: needs low:high, two numbers")
            continue
        bad = value_problem(name, b[0], runtime) or value_problem(name, b[1], runtime)
        if bad:
            problems.append(f"--ranges: {name}={r}: {bad}")
        elif not b[0] <= b[1]:
            problems.append(f"--ranges: {name}={r}: needs low:high with low <= high")
        bounds[name] = tuple(b)
    if not 0 <= seed <= MAX_SEED:
        problems.append(f"--seed: {seed}: must be an integer between 0 and {MAX_SEED}")
    _refuse(problems)
    rng = np.random.default_rng(seed)
    return [{n: float(rng.uniform(*b)) for n, b in bounds.items()} for _ in range(samples)]


def value_problem(name: str, v: float, runtime=None):
    """Why `v` makes no sense for the dimension `name` (None when it does). A runtime value
    whose spec is not known yet (runtime None) needs only be finite (check_runtime checks it
    against the spec)."""
    words, ok = DOMAINS[name] if name in DOMAINS else (runtime or {}).get(name, (None, None))
    if not math.isfinite(v):
        return f"{name} must be finite" + (f" and {words}" if words else "")
    if ok and not ok(v):
        return f"{name} must be {words}"
    return None


def _number(text):
    try:
        return float(text)
    except ValueError:
        return None


def _parse_assignments(text, flag, problems, runtime):
    """NAME=VALUES parts; `runtime` the spec's runtime dimensions, or None before the spec is
    read (a dotted name is then taken as one, for check_runtime)."""
    out = {}
    for part in filter(None, (p.strip() for p in (text or "").split(";"))):
        name, eq, value = part.partition("=")
        name, value = name.strip(), value.strip()
        known = name in DIMENSIONS or (name in runtime if runtime is not None else "." in name)
        if not known or not eq or not value:
            names = ", ".join([*DIMENSIONS, *(runtime or ())])
            problems.append(f"--{flag}: '{part}': expected NAME=VALUES with NAME one of {names}"
                            + ("" if runtime else " or one of the spec's runtime values "
                               "(payload.mass, ...)"))
        elif name in out:
            problems.append(f"--{flag}: {name} is given twice")
        else:
            out[name] = value
    if not out and not problems:
        problems.append(f"--{flag}: nothing to sweep")
    return out


def swept_dimensions(text) -> tuple:
    """The dimension names of a --grid or --ranges text (already validated), in its order."""
    return tuple(part.partition("=")[0].strip() for part in (text or "").split(";")
                 if part.strip())


def _product(lists):
    if not lists:
        return [[]]
    return [[v] + rest for v in lists[0] for rest in _product(lists[1:])]


def perturbed_controller_spec(spec, error: float):
    """The arm as the controller believes it is: every mass property times (1 + error)."""
    if error == 0.0:
        return spec
    k = 1.0 + error
    chain = []
    for e in spec.chain:
        if isinstance(e, Joint):
            chain.append(dataclasses.replace(e, rotor_inertia=e.rotor_inertia * k))
        elif isinstance(e, RigidBody):     # a spatial body's whole tensor and moment too
            chain.append(e.scaled(k))
        elif isinstance(e, FlexibleBody):
            chain.append(dataclasses.replace(e, mass=e.mass * k))
    return dataclasses.replace(spec, chain=tuple(chain), payload=spec.payload.scaled(k))


def run_point(spec, scenario, point: dict, backend: str = "c") -> dict:
    """One sweep point (picklable in and out, for process pools and Dask workers). Raises on
    what stops the point before its run; a run that stops early is a row with completed false,
    its status and the reason."""
    from .run import metrics, simulate

    values = {**DIMENSIONS, **point}
    controller, plant, plant_params = point_models(spec, values)
    ctl = scenario.controller
    g = values["gain_scale"]
    scaled = dataclasses.replace(
        scenario, controller=dataclasses.replace(
            ctl, Kp=_scale(ctl.Kp, g), Kd=_scale(ctl.Kd, g)))
    run = simulate(controller, scaled, backend, mu=values["mu"], plant_model=plant,
                   plant_params=plant_params, model_params=plant_params)
    r = metrics(run)
    row = dict(values)
    row["mu"] = run.setup.mu
    row.update({
        "completed": r["completed"], "status": r["status"],
        "verdict": r["verdict"],        # flexarm.sim.verdict's kind (a failed_row has None)
        "residual_position_error": position_size(r["residual_error_after_motion"], r["task_rows"], r["planar"]),
        "max_tracking_position_error": position_size(r["max_tracking_error"], r["task_rows"], r["planar"]),
        "max_tip_deflection": _largest(list(r["max_tip_deflection"].values())),
        "max_torque": _largest(r["max_torque"]),
        "realtime_factor": r["realtime_factor"],
        "error": None if r["completed"] else run.verdict.line(),
    })
    return row


def point_models(spec, values):
    """(controller's model, plant's model, runtime values of both) of a point. The payload
    scale and the runtime values are the runtime parameters of one build (the spec's model,
    derived once per process); where the payload is not runtime, or the controller's model is
    wrong (parameter_error), the arms are derived for the point, as separate builds."""
    from ..spec.scenario import PAYLOAD_KEYS
    from ..spec.runtime import scaled_payload
    from ..spec.variants import plant_variant
    model = _derived(spec)
    runtime = {r.key for r in model.runtime}
    error, scale = values["parameter_error"], values["payload_scale"]
    if error == 0.0 and (scale == 1.0 or all(k in runtime for k in PAYLOAD_KEYS)):
        params = scaled_payload(model.runtime, model.runtime_defaults, scale)
        return model, model, runtime_point_values(model, values, params)
    arm = plant_variant(spec, scale, name=spec.name)
    controller = _derived(perturbed_controller_spec(arm, error))
    plant = controller if error == 0.0 else _derived(plant_variant(arm))
    params = runtime_point_values(controller, values, controller.runtime_defaults)
    return controller, plant, params


@functools.lru_cache(maxsize=8)
def _derived(spec):
    """derive(spec), once per process for the points of a sweep."""
    from ..model import derive
    return derive(spec)


def position_size(error, rows, planar):
    """The size of a task-space error [e_x, e_y, e_phi] (a spatial arm's [e_x, e_y, e_z, e_r...])
    in the rows the arm controls: the norm of its controlled position rows (m), else of its angle
    rows (rad; a one-joint arm, or a task of orientations alone); None without one (a run too
    short, or a value that was not finite)."""
    positions = 2 if planar else 3
    used = [i for i in rows if i < positions] or list(rows)
    if not error or any(error[i] is None for i in used):
        return None
    return float(math.hypot(*[error[i] for i in used]))


def _largest(values):
    """The largest of `values`; None when there is none or one of them is missing (not finite)."""
    if not values or any(v is None for v in values):
        return None
    return float(max(values))


def run_point_isolated(spec, scenario, point: dict, backend: str = "c") -> dict:
    """run_point, with any exception inside the point (a FlexarmError, a SpecError, an
    ArithmeticError, a ValueError, ...) turned into its row (failed_row). Module level, so that
    process pools and Dask pickle it; KeyboardInterrupt and SystemExit pass through."""
    try:
        return run_point(spec, scenario, point, backend)
    except Exception as exc:  # noqa: BLE001 (a point never stops the sweep)
        return failed_row(scenario, point, describe(exc), getattr(exc, "status", None))


def failed_row(scenario, point: dict, error: str, status=None) -> dict:
    """The row of a point that did not run to its metrics: its values, completed false."""
    row = {k: None for k in COLUMNS}
    row.update({**DIMENSIONS, **point})
    if row["mu"] is None:
        row["mu"] = scenario.controller.mu
    row.update(completed=False, status=status if isinstance(status, int) else None, error=error)
    return row


def describe(exc: BaseException, limit: int = 400) -> str:
    """An exception as one line of words: 'ValueError: could not ...'."""
    text = " ".join(str(exc).split()) or "(no message)"
    text = f"{type(exc).__name__}: {text}"
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _scale(gain, g):
    return tuple(tuple(v * g for v in row) if isinstance(row, tuple) else row * g for row in gain)


def sweep(spec, scenario, points, backend="c", workers=None, dask_address=None, progress=None,
          on_row=None, done=None, client=None):
    """Rows (dicts) of every point, in the order of `points`, each point isolated
    (run_point_isolated). on_row(index, row) is called in this process as each point finishes,
    in the order they finish; `done` maps the indices of points already run to their rows (not
    run again). Runs on `client` (a dask.distributed Client) or a Client of `dask_address`, else
    on `workers` local processes (default: every core; 1 runs in this process)."""
    rows = dict(done or {})
    todo = [i for i in range(len(points)) if i not in rows]

    def finish(i, row):
        rows[i] = row
        if on_row:
            on_row(i, row)
        if progress:
            progress(len(rows), len(points))

    arguments = {i: (spec, scenario, points[i], backend) for i in todo}
    run_jobs(run_point_isolated, arguments, finish,
             lambda i, error: failed_row(scenario, points[i], error), workers=workers,
             dask_address=dask_address, client=client)
    return [rows[i] for i in range(len(points))]


def run_jobs(job, arguments, finish, failed, workers=None, dask_address=None, client=None):
    """job(*arguments[i]) for every i, in parallel: on `client` (a dask.distributed Client) or a
    Client of `dask_address`, else on `workers` local processes (default: every core; 1 runs in
    this process). `arguments`: a list, or a dict of index -> arguments; finish(i, result) is
    called here as each ends, in the order they end; failed(i, words) makes the result of a job
    whose worker died or whose Dask task failed. `job` must be picklable (module level) and
    turn its own errors into results. The executor of `flexarm sweep` and of `tune --law auto`."""
    if not isinstance(arguments, dict):
        arguments = dict(enumerate(arguments))
    todo = sorted(arguments)
    if not todo:
        return
    if client is not None or dask_address:
        if client is None:
            from dask.distributed import Client
            with Client(dask_address) as own:
                _run_dask(own, job, arguments, todo, finish, failed)
        else:
            _run_dask(client, job, arguments, todo, finish, failed)
        return
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise SpecError([f"--workers: {workers}: must be >= 1"])
    if workers == 1:
        for i in todo:
            finish(i, job(*arguments[i]))
    else:
        _run_local(job, arguments, todo, workers, finish, failed)


def _run_local(job, arguments, todo, workers, finish, failed):
    """The jobs `todo` on a local process pool. A worker that dies (a crash inside the C, a
    kill) breaks the pool: the unfinished jobs then run on a fresh pool, and after a second
    break each alone in its own process, so that only the job that kills its process gets the
    result failed(i, WORKER_DIED)."""
    queue = list(todo)
    for _ in range(2):
        queue = _pool_round(job, arguments, queue, workers, finish, failed)
        if not queue:
            return
    for i in queue:
        if _pool_round(job, arguments, [i], 1, finish, failed):
            finish(i, failed(i, WORKER_DIED))


def _pool_round(job, arguments, indices, workers, finish, failed) -> list:
    """Runs the jobs `indices` on a fresh process pool; returns the indices left unfinished
    because the pool broke. Any exception here (KeyboardInterrupt, the SIGTERM handler's, an
    error in finish) cancels the pending jobs and terminates the workers before it propagates."""
    pool = ProcessPoolExecutor(max_workers=min(workers, len(indices)), mp_context=_FORK,
                               initializer=_worker_init,
                               initargs=(os.getpid() if _FORK else None,))
    futures = {}
    try:
        for i in indices:
            futures[pool.submit(job, *arguments[i])] = i
        pending, lost = set(futures), []
        while pending:
            # a timeout, so that this thread wakes up to run the signal handlers
            finished, pending = wait(pending, timeout=0.5, return_when=FIRST_COMPLETED)
            for f in sorted(finished, key=futures.get):
                try:
                    row = f.result()
                except BrokenProcessPool:
                    lost.append(futures[f])
                    continue
                except Exception as exc:  # noqa: BLE001 (e.g. a row that would not unpickle)
                    row = failed(futures[f], describe(exc))
                finish(futures[f], row)
    except BaseException:
        terminate_pool(pool, futures)
        raise
    pool.shutdown(wait=True)
    return sorted(lost)


def terminate_pool(pool, futures=()):
    """Cancel the pending futures and end every worker of `pool` now (SIGTERM, then SIGKILL for
    one that is still there after a second), without waiting for the running points."""
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for f in futures:
        f.cancel()
    pool.shutdown(wait=False, cancel_futures=True)
    for p in processes:
        if p.is_alive():
            p.terminate()
    for p in processes:
        p.join(1.0)
        if p.is_alive():
            p.kill()
            p.join(1.0)


def _end_worker(signum, frame):
    os._exit(128 + signum)


# Linux: fork the workers from this process (fast, and PR_SET_PDEATHSIG then ties them to it)
_FORK = (multiprocessing.get_context("fork") if sys.platform.startswith("linux")
         and "fork" in multiprocessing.get_all_start_methods() else None)


def _worker_init(parent):
    """In each local worker, instead of the parent's handlers it was forked with: SIGTERM kills
    (terminate() ends a point at once) and SIGINT ends the worker at the next Python
    instruction (_end_worker), so that a worker never swallows a Ctrl-C, nor defers it to the end
    of a run, nor prints a traceback for it; the parent, which gets the Ctrl-C too, ends the
    sweep (a worker interrupted alone is a worker lost: its point runs again). On Linux the
    worker also dies with the parent (PR_SET_PDEATHSIG): none outlives a parent killed outright."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, _end_worker)
    if sys.platform.startswith("linux"):
        try:
            import ctypes
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)   # PR_SET_PDEATHSIG
        except (OSError, AttributeError):
            pass
        if parent is not None and os.getppid() != parent:   # it died before prctl
            os._exit(1)


def _run_dask(client, job, arguments, todo, finish, failed):
    """The jobs `todo` on a Dask cluster, results taken as they complete; on any exception or
    interrupt here the pending tasks are cancelled."""
    from dask.distributed import as_completed

    futures = [client.submit(job, *arguments[i], pure=False) for i in todo]
    index = {f.key: i for f, i in zip(futures, todo)}
    try:
        for f in as_completed(futures, loop=client.loop):
            i = index[f.key]
            try:
                row = f.result()
            except Exception as exc:  # noqa: BLE001 (a lost worker, a task that would not run)
                row = failed(i, "the Dask task failed: " + describe(exc))
            finish(i, row)
    except BaseException:
        try:
            client.cancel(futures)
        except Exception:  # noqa: BLE001 (the client may be gone already)
            pass
        raise


def fingerprint(spec, scenario, points, backend) -> str:
    """What makes two sweeps the same (for --resume): the arm, the scenario (its content, not
    its path), the points (the grid, or the ranges with the samples and seed) and the backend."""
    content = {f.name: getattr(scenario, f.name) for f in dataclasses.fields(scenario)
               if f.name not in ("source", "lines")}
    text = json.dumps({"format": FORMAT, "spec": spec.sha256, "scenario": repr(content),
                       "points": points, "backend": backend, "columns": COLUMNS}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def output_problem(directory):
    """Why the sweep cannot write into `directory` (None when it can), without creating it: it
    exists and is not a directory, or the directory it would be made in is not writable."""
    from ..emit.output import name_problem
    if name_problem(directory):
        return f"-o {name_problem(directory)}"
    path = Path(directory)
    if path.is_symlink() and not path.exists():
        return f"-o {directory}: a symbolic link to nothing"
    if path.exists() and not path.is_dir():
        return f"-o {directory}: exists and is not a directory"
    probe = path
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        return f"-o {directory}: {probe} is not a directory"
    if not os.access(probe, os.W_OK | os.X_OK):
        return f"-o {directory}: {probe} is not writable"
    return None


def read_done(directory, key: str, points) -> dict:
    """The rows of `directory`'s sweep.jsonl (by point index) whose values match `points`, for
    --resume. A SpecError when the directory holds another sweep (sweep_meta.json's fingerprint
    differs from `key`, or rows without a sweep_meta.json); {} when it holds no sweep. A last
    line cut short by a kill is skipped."""
    out = Path(directory)
    meta_path, jsonl = out / META, out / JSONL
    if not meta_path.is_file():
        if jsonl.is_file() and jsonl.stat().st_size:
            raise SpecError([f"--resume: {jsonl} has no {META} beside it: cannot tell which sweep "
                             "it belongs to (rerun without --resume to start over)"])
        return {}
    try:
        meta = json.loads(meta_path.read_text())
    except (OSError, ValueError) as exc:
        raise SpecError([f"--resume: cannot read {meta_path}: {describe(exc)}"]) from None
    if not isinstance(meta, dict) or meta.get("fingerprint") != key:
        raise SpecError([f"--resume: {out} holds another sweep (a different grid or ranges, "
                         "scenario, spec or backend): rerun with its own arguments, without "
                         "--resume to start over, or with another -o"])
    done = {}
    if not jsonl.is_file():
        return done
    with open(jsonl, encoding="utf-8", errors="replace") as f:
        for line in f:
            try:
                row = json.loads(line)
            except ValueError:
                continue
            if not isinstance(row, dict):
                continue
            i = row.pop("index", None)
            if (isinstance(i, int) and 0 <= i < len(points) and i not in done
                    and all(row.get(k) == v for k, v in points[i].items())):
                done[i] = {k: row.get(k) for k in columns_of([points[i]])}
    return done


class RowLog:
    """sweep.jsonl and sweep.csv in `directory` (created), a row appended to each as its point
    finishes, flushed and fsync'd; sweep_meta.json (`meta`, with the fingerprint) written first.
    `done` (index -> row) are the rows already run, written first (a resumed sweep). The final
    sweep.json and sweep.png of an earlier run are removed: they appear only when a sweep
    completes."""

    def __init__(self, directory, meta: dict, done=None, columns=None):
        self.dir = Path(directory)
        self.dir.mkdir(parents=True, exist_ok=True)
        for name in (JSON, PNG):
            (self.dir / name).unlink(missing_ok=True)
        _atomic_write(self.dir / META, json.dumps({"format": FORMAT, **meta}, indent=2,
                                                  sort_keys=True) + "\n")
        done = done or {}
        self.columns = columns or COLUMNS
        _atomic_write(self.dir / JSONL, "".join(_jsonl_line(i, done[i]) for i in sorted(done)))
        _atomic_write(self.dir / CSV, _csv_text([done[i] for i in sorted(done)], self.columns))
        self.jsonl = open(self.dir / JSONL, "a", encoding="utf-8")
        self.csv = open(self.dir / CSV, "a", encoding="utf-8", newline="")
        self.writer = csv.DictWriter(self.csv, fieldnames=self.columns, lineterminator="\n",
                                     extrasaction="ignore")
        self.count = len(done)    # the rows on disk

    def add(self, index: int, row: dict):
        self.jsonl.write(_jsonl_line(index, row))
        self.jsonl.flush()
        os.fsync(self.jsonl.fileno())
        self.writer.writerow({k: row.get(k) for k in self.columns})
        self.csv.flush()
        os.fsync(self.csv.fileno())
        self.count += 1

    def close(self):
        self.jsonl.close()
        self.csv.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _jsonl_line(index, row):
    return json.dumps({"index": index, **{k: row.get(k) for k in columns_of([row])}}) + "\n"


def _csv_text(rows, columns=None):
    columns = columns or columns_of(rows)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n", extrasaction="ignore")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row.get(k) for k in columns})
    return buffer.getvalue()


def _atomic_write(path: Path, text: str):
    write_file_atomically(path, text.encode("utf-8"))


def write_tables(rows, directory) -> dict:
    """sweep.csv (rewritten, rows in the order given: the points') and sweep.json."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    _atomic_write(out / CSV, _csv_text(rows))
    _atomic_write(out / JSON, json.dumps(rows, indent=2, sort_keys=True) + "\n")
    return {"csv": out / CSV, "json": out / JSON}


LABELS = {"mu": "mu", "payload_scale": "payload scale (x the spec's)",
          "parameter_error": "controller's parameter error (fraction)", "gain_scale": "gain scale"}


def _label(dim):
    """An axis label: the sweep's dimensions in words, a runtime value by its key and unit."""
    if dim in LABELS:
        return LABELS[dim]
    from ..spec.runtime import UNITS
    quantity = next((q for q in sorted(UNITS, key=len, reverse=True)
                     if f".{q}" in f".{dim}"), None)
    return f"{dim} ({UNITS[quantity]})" if quantity else dim


def plot_sweep(rows, directory, swept=None, monte_carlo=False):
    """sweep.png: the residual position error after the motion (mm, log scale) over the swept
    dimensions `swept` (default: every dimension whose values differ). One swept dimension: a
    line over it. Two, on a grid: a heatmap. Otherwise, and for Monte Carlo samples: one scatter
    panel per dimension (no lines: the other dimensions vary between neighbours). A point whose
    run did not complete is a red x at the top of its panel (a grey cell in a heatmap)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if swept is None:
        swept = [d for d in columns_of(rows)[:columns_of(rows).index("completed")]
                 if len({r.get(d) for r in rows}) > 1] or ["mu"]
    ok = [r for r in rows if r["completed"] and r["residual_position_error"] is not None]
    bad = [r for r in rows if r not in ok]
    title = f"{len(rows)} {'samples' if monte_carlo else 'points'}" + \
        (f", {len(bad)} did not complete (red x)" if bad else "")
    if len(swept) == 2 and not monte_carlo:
        fig, ax = plt.subplots(figsize=(7.5, 5.5))
        _heatmap(ax, rows, swept, fig)
    else:
        fig, axes = plt.subplots(1, len(swept), figsize=(5.5 * len(swept), 4.5), squeeze=False)
        for ax, dim in zip(axes[0], swept):
            pts = sorted((r[dim], _mm(r["residual_position_error"])) for r in ok)
            style = "o-" if len(swept) == 1 and not monte_carlo else "o"
            if pts:
                ax.semilogy([p[0] for p in pts], [p[1] for p in pts], style, ms=4)
            top = max((p[1] for p in pts), default=1.0)
            if bad:
                ax.plot([r[dim] for r in bad], [min(2 * top, FIGURE_RANGE[1])] * len(bad), "x",
                        color="red", ms=8)
            ax.set_xscale(_x_scale([r[dim] for r in rows]))
            ax.set(xlabel=_label(dim), ylabel="residual position error after the motion (mm)")
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(directory) / PNG
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


FIGURE_RANGE = (1e-200, 1e200)   # mm: a log axis over these has margins (5% of its decades)
                                 # that are still doubles
LOG_AXIS_RATIO = 1e3    # values > 0 spanning more than this factor get a log axis


def _mm(metres):
    """A residual in mm for the figure's log axis, within FIGURE_RANGE (0 stays 0: a log axis
    leaves it out)."""
    mm = 1e3 * metres
    return mm and min(max(mm, FIGURE_RANGE[0]), FIGURE_RANGE[1])


def _x_scale(values) -> str:
    """The x axis of a dimension's values: "log" when they are all > 0 and span more than
    LOG_AXIS_RATIO (payload scales 0.001 to 1000); "symlog" when their span is beyond a linear
    axis (its tick steps overflow near the largest double: matplotlib's "arange: cannot
    compute length"); else "linear"."""
    low, high = min(values), max(values)
    if low > 0 and high > LOG_AXIS_RATIO * low:
        return "log"
    if not math.isfinite(high - low) or max(abs(low), abs(high)) > 1e300:
        return "symlog"
    return "linear"


def _heatmap(ax, rows, swept, fig):
    """log10 of the residual error (mm) over a two-dimensional grid, each cell labelled."""
    import numpy as np
    xs, ys = (sorted({r[d] for r in rows}) for d in swept)
    grid = np.full((len(ys), len(xs)), np.nan)
    failed = []
    for r in rows:
        i, j = ys.index(r[swept[1]]), xs.index(r[swept[0]])
        if r["completed"] and r["residual_position_error"] is not None:
            grid[i, j] = _mm(r["residual_position_error"])
        else:
            failed.append((j, i))
    with np.errstate(divide="ignore"):    # a residual of 0 is a cell at the colour map's end
        image = ax.imshow(np.log10(grid), origin="lower", cmap="viridis", aspect="auto")
    ax.set_facecolor("0.85")          # cells that did not complete show the background
    for i in range(len(ys)):
        for j in range(len(xs)):
            if np.isfinite(grid[i, j]):
                ax.text(j, i, f"{grid[i, j]:.3g}", ha="center", va="center", fontsize=7, color="w")
    for j, i in failed:
        ax.text(j, i, "x", ha="center", va="center", color="red", fontsize=12)
    ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
    ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
    ax.set(xlabel=_label(swept[0]), ylabel=_label(swept[1]))
    fig.colorbar(image, ax=ax, label="log10 residual position error after the motion (mm)")
