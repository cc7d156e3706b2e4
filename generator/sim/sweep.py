"""`flexarm sweep`: one scenario over a grid or a Monte Carlo sample of
* mu            the mu of the mu-tip output,
* payload_scale the arm's payload (mass, first moment, inertia) times this, known to the
                controller: the range of payloads of the paper's section 8,
* parameter_error  every mass property of the controller's model (bodies, payload, rotors)
                times (1 + this) while the plant keeps the true values: a wrong model,
* gain_scale    Kp and Kd times this,
run in parallel on the local cores, or on a Dask cluster (dask.distributed) given its address.
"""
from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from ..errors import FlexarmError
from ..spec import FlexibleBody, Joint, RigidBody

DIMENSIONS = {"mu": None, "payload_scale": 1.0, "parameter_error": 0.0, "gain_scale": 1.0}
COLUMNS = list(DIMENSIONS) + ["completed", "status", "residual_position_error",
                              "max_tracking_position_error", "max_tip_deflection", "max_torque",
                              "realtime_factor"]


def parse_grid(text: str) -> list:
    """"mu=0,0.5,0.92;payload_scale=1,10" -> the points of the full grid (dicts)."""
    axes = _parse_assignments(text, "grid")
    names = list(axes)
    values = [[float(v) for v in axes[n].split(",")] for n in names]
    return [dict(zip(names, combo)) for combo in _product(values)]


def parse_ranges(text: str, samples: int, seed: int) -> list:
    """"mu=0.8:1;payload_scale=0.5:2" -> `samples` uniform random points (seeded)."""
    axes = _parse_assignments(text, "ranges")
    rng = np.random.default_rng(seed)
    bounds = {n: tuple(float(v) for v in r.split(":")) for n, r in axes.items()}
    for name, b in bounds.items():
        if len(b) != 2 or not b[0] <= b[1]:
            raise FlexarmError(f"--ranges: {name} needs low:high with low <= high")
    return [{n: float(rng.uniform(*b)) for n, b in bounds.items()} for _ in range(samples)]


def _parse_assignments(text, flag):
    out = {}
    for part in filter(None, (p.strip() for p in text.split(";"))):
        name, _, value = part.partition("=")
        name = name.strip()
        if name not in DIMENSIONS or not value:
            raise FlexarmError(f"--{flag}: '{part}': expected NAME=VALUES with NAME one of "
                               f"{', '.join(DIMENSIONS)}")
        out[name] = value.strip()
    if not out:
        raise FlexarmError(f"--{flag}: nothing to sweep")
    return out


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
        elif isinstance(e, RigidBody):
            chain.append(dataclasses.replace(e, mass=e.mass * k, first_moment=e.first_moment * k,
                                             first_moment_y=e.first_moment_y * k, inertia=e.inertia * k))
        elif isinstance(e, FlexibleBody):
            chain.append(dataclasses.replace(e, mass=e.mass * k))
    p = spec.payload
    payload = dataclasses.replace(p, mass=p.mass * k, first_moment=p.first_moment * k,
                                  first_moment_y=p.first_moment_y * k, inertia=p.inertia * k)
    return dataclasses.replace(spec, chain=tuple(chain), payload=payload)


def run_point(spec, scenario, point: dict, backend: str = "c") -> dict:
    """One sweep point (picklable in and out, for process pools and Dask workers)."""
    from ..model import derive
    from .run import metrics, plant_variant, simulate

    values = {**DIMENSIONS, **point}
    arm = plant_variant(spec, values["payload_scale"], name=spec.name)
    controller = derive(perturbed_controller_spec(arm, values["parameter_error"]))
    plant = controller if values["parameter_error"] == 0.0 else derive(plant_variant(arm))
    ctl = scenario.controller
    g = values["gain_scale"]
    scaled = dataclasses.replace(
        scenario, controller=dataclasses.replace(
            ctl, Kp=_scale(ctl.Kp, g), Kd=_scale(ctl.Kd, g)))
    run = simulate(controller, scaled, backend, mu=values["mu"], plant_model=plant)
    r = metrics(run)
    residual = r["residual_error_after_motion"]
    row = dict(values)
    row["mu"] = run.setup.mu
    row.update({
        "completed": r["completed"], "status": r["status"],
        "residual_position_error": float(np.hypot(*residual[:2])) if residual else None,
        "max_tracking_position_error": float(np.hypot(*np.array(r["max_tracking_error"][:2])))
        if r["max_tracking_error"] else None,
        "max_tip_deflection": max(r["max_tip_deflection"].values(), default=None),
        "max_torque": max(r["max_torque"]) if r["max_torque"] else None,
        "realtime_factor": r["realtime_factor"],
    })
    return row


def _scale(gain, g):
    return tuple(tuple(v * g for v in row) if isinstance(row, tuple) else row * g for row in gain)


def sweep(spec, scenario, points, backend="c", workers=None, dask_address=None, progress=None):
    """Rows (dicts) of every point, in the order of `points`."""
    if dask_address:
        from dask.distributed import Client
        with Client(dask_address) as client:
            futures = client.map(run_point, [spec] * len(points), [scenario] * len(points), points,
                                 [backend] * len(points), pure=False)
            rows = client.gather(futures)
        return rows
    workers = workers or os.cpu_count() or 1
    if workers == 1:
        rows = []
        for i, p in enumerate(points):
            rows.append(run_point(spec, scenario, p, backend))
            if progress:
                progress(i + 1, len(points))
        return rows
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(run_point, spec, scenario, p, backend) for p in points]
        rows = []
        for i, f in enumerate(futures):
            rows.append(f.result())
            if progress:
                progress(i + 1, len(points))
    return rows


def write_tables(rows, directory) -> dict:
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row.get(k) for k in COLUMNS})
    (out / "sweep.csv").write_text(buffer.getvalue())
    (out / "sweep.json").write_text(json.dumps(rows, indent=2, sort_keys=True) + "\n")
    return {"csv": out / "sweep.csv", "json": out / "sweep.json"}


def plot_sweep(rows, directory):
    """Residual position error after the motion against mu, one line per payload scale."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4.5))
    scales = sorted({r["payload_scale"] for r in rows})
    for s in scales:
        pts = sorted((r["mu"], r["residual_position_error"]) for r in rows
                     if r["payload_scale"] == s and r["residual_position_error"] is not None
                     and r["completed"])
        if pts:
            ax.semilogy([p[0] for p in pts], [1e3 * p[1] for p in pts], "o-", label=f"payload x {s:g}")
        failed = [r["mu"] for r in rows if r["payload_scale"] == s and not r["completed"]]
        if failed:
            ax.plot(failed, [ax.get_ylim()[1] if pts else 1.0] * len(failed), "x", color="red")
    ax.set(xlabel="mu", ylabel="residual position error after the motion (mm)",
           title="sweep (x: the run did not complete)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(directory) / "sweep.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
