"""Stage 5: closed-loop simulation of a scenario over the emitted code, and its metrics."""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..emit.simulate import log_columns
from ..errors import FlexarmError
from .. import pipeline
from ..spec.scenario import check_against_model
from .backends import run_c, run_python
from .setup import Setup, last_move_end, make_setup

SETTLE_AFTER_MOTION = 1.0   # s: residual error is measured from this long after the last move


@dataclass
class Run:
    """One simulated run: the log columns by name (one row per control sample) and its context."""
    model: object
    scenario: object
    setup: Setup
    backend: str
    status: int
    columns: dict
    wall_time_s: float

    def __getitem__(self, name):
        return self.columns[name]

    @property
    def t(self):
        return self.columns["t"][:, 0]


def plant_variant(spec, payload_scale=1.0, name=None):
    """The same arm with its payload scaled, by default under its own name (NAME_plant) so that
    its emitted model links beside the controller's."""
    p = spec.payload
    payload = dataclasses.replace(p, mass=p.mass * payload_scale,
                                  first_moment=p.first_moment * payload_scale,
                                  first_moment_y=p.first_moment_y * payload_scale,
                                  inertia=p.inertia * payload_scale)
    return dataclasses.replace(spec, name=name or f"{spec.name}_plant", payload=payload)


def simulate(model, scenario, backend="c", mu=None, duration=None, plant_model=None) -> Run:
    """Run `scenario` on `model` (the controller's and, unless plant_model is given, the plant's),
    over the code the pipeline emits for each."""
    check_against_model(scenario, model, len(model.task.rows))
    if backend not in ("c", "python"):
        raise FlexarmError(f"unknown backend {backend!r}: pick one of c, python")
    setup = make_setup(scenario, model, mu=mu, duration=duration)
    controller = pipeline.render(model)
    plant = controller if plant_model is None or plant_model is model else pipeline.render(plant_model)
    ks = controller.kernels
    x0 = np.concatenate([setup.theta0, np.zeros(model.ne), np.zeros(model.n)])
    timer = []
    status, done, log = (run_c if backend == "c" else run_python)(controller, plant, setup, x0, timer)
    wall = timer[0]
    cols = {name: log[:, s:s + w] for name, (s, w) in log_columns(ks.nq, ks.nj, ks.np).items()}
    return Run(model, scenario, setup, backend, status, cols, wall)


def metrics(run: Run) -> dict:
    """The `--json` metrics of issue 4 (SI units; arrays in task or joint order)."""
    m, setup = run.model, run.setup
    t = run.t
    error = run["rho"] - run["rho_d"]
    x = run["x"]
    out = {
        "scenario": run.scenario.name, "backend": run.backend, "mu": setup.mu,
        "status": run.status, "steps": int(len(t)), "completed": run.status == 0,
        "max_tracking_error": np.abs(error).max(axis=0).tolist() if len(t) else None,
        "final_tracking_error": np.abs(error[-1]).tolist() if len(t) else None,
    }
    settle = last_move_end(setup) + SETTLE_AFTER_MOTION
    after = t >= settle
    out["residual_error_after_motion"] = (np.abs(error[after]).max(axis=0).tolist()
                                          if after.any() else None)
    deflections = {}
    for beam in m.spec.beams:
        coords = list(m.beam_coords[beam.name])
        deflections[beam.name] = float(np.abs(x[:, coords] @ m.integrals[beam.name].psi_tip).max()) \
            if len(t) else None
    out["max_tip_deflection"] = deflections
    out["max_torque"] = np.abs(run["tau"]).max(axis=0).tolist() if len(t) else None
    if run.scenario.controller.mode == "adaptive":
        out["cycle_rms_position_error"] = cycle_rms_position_error(run)
        names = m.parameter_names
        out["parameter_estimates_final"] = dict(zip(names, run["alpha_hat"][-1].tolist())) \
            if len(t) else None
        out["parameter_values"] = dict(zip(names, m.parameter_values.tolist()))
    simulated = len(t) * setup.dt
    out["wall_time_s"] = run.wall_time_s
    out["realtime_factor"] = simulated / run.wall_time_s if run.wall_time_s > 0 else None
    return out


def cycle_rms_position_error(run: Run) -> list:
    """Per period of a move and the rest after it: the RMS of sqrt(e_x^2 + e_y^2)."""
    setup = run.setup
    period = setup.move_time + setup.rest_time
    e = run["rho"][:, :2] - run["rho_d"][:, :2]
    norm2 = (e ** 2).sum(axis=1)
    out = []
    for k in range(setup.moves):
        inside = (run.t >= k * period) & (run.t < (k + 1) * period)
        if inside.sum() == 0:
            break
        out.append(float(np.sqrt(norm2[inside].mean())))
    return out
