"""Stage 5: closed-loop simulation of a scenario over the emitted code, and its metrics."""
from __future__ import annotations

import math
import weakref
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..status import RUN_TEXT, run_status_text
from ..emit.simulate import log_columns
from ..errors import FlexarmError
from .. import pipeline
from ..spec.scenario import check_against_model
from ..spec.variants import plant_variant  # noqa: F401  (callers and tests read it here)
from .backends import Interrupted, run_c, run_python
from .integrators import EVALUATIONS, NAMES
from .setup import RunRefused, Setup, last_move_end, make_setup  # noqa: F401 (RunRefused)
from .setup import SECONDS_PER_PLANT_STEP, run_size, too_large
from .verdict import angle_rows, pose_errors, position_rows

SETTLE_AFTER_MOTION = 1.0   # s: residual error is measured from this long after the last move
# The wall time of a long run, predicted before it starts (predict_wall_time): a run that the
# generic step cost (setup.SECONDS_PER_PLANT_STEP, the 3R flexible arm's) puts over
# PREDICT_ABOVE_S gets a warm-up of WARMUP_S by that cost, whose measured rate predicts its time
# (so a run past LONG_RUN_S is missed only on an arm 60 times slower a step than the 3R one); a
# prediction past LONG_RUN_S is said before the run.
PREDICT_ABOVE_S = 60.0
WARMUP_S = 0.05
LONG_RUN_S = 3600.0

# The status codes of a run, in words (flexarm.status, the table the emitted headers are
# rendered from), read here by both backends and the tests.
STATUS_TEXT, status_text = RUN_TEXT, run_status_text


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
    interrupted: bool = False      # stopped by Ctrl-C: the log holds what ran
    plant_model: object = None     # the plant's arm when it is not `model` (the controller's)

    @property
    def completed(self) -> bool:
        return self.status == 0 and not self.interrupted and len(self.t) == self.setup.n_steps

    @property
    def status_words(self) -> str:
        """How the run ended, in words, with its status code (what ran, not what it means: that
        is the verdict)."""
        n, planned = len(self.t), self.setup.n_steps
        where = f"at sample {n} of {planned} (t = {n * self.setup.dt:.3f} s)"
        if self.interrupted:
            return f"interrupted {where}"
        if self.status == 0:
            return (f"completed (status 0), {n} samples" if n else
                    f"completed (status 0) with no samples: the duration is shorter than one "
                    f"control period ({self.setup.dt:g} s)")
        return f"stopped {where}: {status_text(self.status)} (status {self.status})"

    @cached_property
    def verdict(self):
        """The run's verdict (flexarm.sim.verdict.Verdict): settled, not settled, diverged,
        outside the model, too short to judge, stopped or interrupted, at a sample, with the
        reason."""
        from .verdict import judge
        return judge(self)

    def __getitem__(self, name):
        return self.columns[name]

    @property
    def t(self):
        return self.columns["t"][:, 0]


_RENDERED = weakref.WeakKeyDictionary()


def rendered(model, model_only=False, forward_dynamics="auto"):
    """pipeline.render(model), once per model and forward dynamics route (runs of one arm with
    other gains or runtime values reuse its code, and so its compiled library), lowered once for
    both variants."""
    made = _RENDERED.setdefault(model, {}).setdefault(forward_dynamics, {})
    if model_only not in made:
        other = made.get(not model_only)     # the same kernels: lowered once
        made[model_only] = pipeline.render(model, model_only=model_only,
                                           kernels=other.kernels if other else None,
                                           forward_dynamics=forward_dynamics)
    return made[model_only]


def static_deflection(plant, setup) -> np.ndarray:
    """The plant's elastic coordinates at rest at the start pose: q_e = -K_ee^-1 g_e(theta0, 0),
    its links sagging under their weight (zero without gravity), from its emitted model with the
    run's runtime values; so that a run starts at rest where a real arm would be."""
    arm = plant.kernels.arm
    if not arm.gravity or not arm.ne:
        return np.zeros(arm.ne)
    from .backends import model_module, params_of
    module = model_module(plant)
    p = params_of(module, setup.plant_params)
    g = module.gravity(p, np.concatenate([setup.theta0, np.zeros(arm.ne)]))
    return -np.linalg.solve(module.stiffness(p)[arm.nj:, arm.nj:], g[arm.nj:])


def simulate(model, scenario, backend="c", mu=None, duration=None, plant_model=None,
             plant_params=None, model_params=None, forward_dynamics="auto") -> Run:
    """Run `scenario` on `model` (the controller's and, unless plant_model is given, the plant's),
    over the code the pipeline emits for each. plant_params and model_params: the runtime values
    (flat, Model.runtime order) of the plant and of what the controller knows, default the
    spec's: another payload without another build. A run the controller or the plant stops early is
    returned with its status and the samples before the stop; one beyond the limits of
    flexarm.sim.setup is refused (RunRefused) before anything is allocated. Ctrl-C during the run
    raises Interrupted (a KeyboardInterrupt) whose .run is the partial Run. forward_dynamics: the
    route of the emitted forward dynamics (lower.lower), the benchmarks compare them."""
    check_against_model(scenario, model, len(model.task.rows))
    if backend not in ("c", "python"):
        raise FlexarmError(f"unknown backend {backend!r}: pick one of c, python")
    if plant_model is not None and plant_model is not model and plant_model.name == model.name:
        # the two emitted models would share their C and Python names: one would stand for both
        raise FlexarmError(f"the plant and the controller's arm are both named {model.name!r}: "
                           "name the plant's spec otherwise (spec.variants.plant_variant does)")
    setup = make_setup(scenario, model, mu=mu, duration=duration, backend=backend,
                       plant_params=plant_params, model_params=model_params)
    controller = rendered(model, forward_dynamics=forward_dynamics)
    plant = controller if plant_model is None or plant_model is model \
        else rendered(plant_model, model_only=True, forward_dynamics=forward_dynamics)
    ks = controller.kernels
    x0 = np.concatenate([setup.theta0, static_deflection(plant, setup), np.zeros(model.n)])
    timer = []

    def make_run(status, log, interrupted=False):
        cols = {name: log[:, s:s + w] for name, (s, w) in log_columns(ks.nq, ks.nj, ks.np, ks.arm.task_dimension).items()}
        return Run(model, scenario, setup, backend, status, cols, timer[0] if timer else 0.0,
                   interrupted, None if plant_model is model else plant_model)

    try:
        status, done, log = (run_c if backend == "c" else run_python)(controller, plant, setup,
                                                                      x0, timer)
    except Interrupted as stop:
        stop.run = make_run(stop.status, stop.log, interrupted=True)
        raise
    return make_run(status, log)


@dataclass(frozen=True)
class WallTimePrediction:
    """A run's wall time from its plant steps and the rate its backend ran a warm-up of the same
    arm and scenario at."""
    seconds: float
    backend: str
    samples: int
    substeps: int
    integrator: str
    seconds_per_step: float       # a plant step of the scenario's integrator, measured
    warmup_steps: int             # plant steps of the warm-up

    def words(self) -> str:
        steps = f"{self.samples * self.substeps:.3g}".replace("e+0", "e").replace("e+", "e")
        faster = ("--backend c, or a shorter --duration, would be faster" if self.backend == "python"
                  else "a shorter --duration, or a lower sample_rate or substeps, would be faster")
        return (f"this run will take about {_long_time(self.seconds)} with the {self.backend} "
                f"backend: {steps} plant {NAMES[self.integrator]} steps ({self.samples} samples "
                f"x {self.substeps} substeps) at {1e3 * self.seconds_per_step:.3g} ms a step, as "
                f"measured on {self.warmup_steps} steps of this arm; {faster} (Ctrl-C stops it, "
                "keeping what ran)")


def _long_time(seconds) -> str:
    if seconds >= 2 * 86400:
        return f"{seconds / 86400:.3g} days"
    return f"{seconds / 3600:.3g} hours" if seconds >= 3600 else f"{seconds / 60:.3g} minutes"


def predict_wall_time(model, scenario, backend="c", mu=None, duration=None):
    """The WallTimePrediction of simulate(model, scenario, backend, mu, duration) from a
    warm-up of the same arm, scenario and backend; None when the generic step cost puts the run
    under PREDICT_ABOVE_S (not worth a warm-up), when simulate would refuse it (it says why), or
    when the warm-up does not complete (the run reports why)."""
    try:
        too_large(scenario, model, duration, backend)
        samples, _, _ = run_size(scenario, model, duration)
    except FlexarmError:
        return None
    # the generic cost is per RK4 step: a DOP853 step costs three
    generic = SECONDS_PER_PLANT_STEP[backend] * scenario.substeps * \
        EVALUATIONS[scenario.integrator] / EVALUATIONS["rk4"]          # a control sample
    if samples * generic <= PREDICT_ABOVE_S:
        return None
    warmup = max(2, math.ceil(WARMUP_S / generic))                     # control samples
    try:
        run = simulate(model, scenario, backend, mu=mu, duration=warmup / scenario.sample_rate)
    except FlexarmError:
        return None
    if not run.completed or not run.wall_time_s > 0:
        return None
    steps = len(run.t) * scenario.substeps
    rate = run.wall_time_s / steps
    return WallTimePrediction(samples * scenario.substeps * rate, backend, samples,
                              scenario.substeps, scenario.integrator, rate, steps)


def _finite_or_none(values):
    """A list of floats, None in place of a NaN or an infinity (JSON has neither)."""
    return [float(v) if math.isfinite(v) else None for v in np.asarray(values, dtype=float)]


def _abs_max(values):
    """Per column, the largest |value| (NaN where a column holds one): None without rows."""
    if not len(values):
        return None
    return _finite_or_none(np.abs(values).max(axis=0))


def tip_deflections(model, x) -> tuple:
    """({beam: largest tip deflection (m)}, {beam: largest tip twist (rad)}, the latter only for
    beams that twist; analysis.beam_tips)."""
    from ..model.analysis import beam_tips
    bending, twist = {}, {}
    for name, (tip, phi) in beam_tips(model, x).items():
        value = _abs_max(tip[:, None])
        bending[name] = None if value is None else value[0]
        if phi is not None:
            value = _abs_max(phi[:, None])
            twist[name] = None if value is None else value[0]
    return bending, twist


def metrics(run: Run) -> dict:
    """The `--json` metrics of issue 4 (SI units; arrays in task or joint order). Values a run
    too short (or stopped too early) to have are None, as are NaN and infinite ones."""
    m, setup = run.model, run.setup
    t = run.t
    n = len(t)
    error = pose_errors(m, run["rho"], run["rho_d"])
    x = run["x"]
    out = {
        "scenario": run.scenario.name, "backend": run.backend,
        # the rows of the task coordinates ((x, y, phi), or (x, y, z, rx, ry, rz) on a spatial
        # arm) the arm controls; the error arrays keep them all
        "task_rows": list(m.task.rows), "task": list(m.task.names), "planar": m.planar,
        "mu": setup.mu if math.isfinite(setup.mu) else None,
        "status": run.status, "status_text": status_text(run.status),
        "interrupted": run.interrupted, "steps": int(n), "steps_planned": int(setup.n_steps),
        "completed": run.completed,
        "max_tracking_error": _abs_max(error),
        "final_tracking_error": _finite_or_none(np.abs(error[-1])) if n else None,
    }
    shaper = setup.shaper
    out["shaper"] = None if shaper is None else {
        "kind": run.scenario.trajectory.shaper.kind, "impulses": len(shaper.times),
        "extra_move_time_s": shaper.duration}
    settle = last_move_end(setup) + SETTLE_AFTER_MOTION
    after = t >= settle
    out["residual_error_after_motion"] = _abs_max(error[after]) if after.any() else None
    out["max_tip_deflection"], twist = tip_deflections(m, x)
    if twist:
        out["max_tip_twist"] = twist
    out["max_torque"] = _abs_max(run["tau"])
    if setup.events:
        out["phases"] = phase_metrics(run)
    if run.scenario.controller.mode == "adaptive":
        out["cycle_rms_position_error"] = cycle_rms_position_error(run)
        names = m.parameter_names
        out["parameter_estimates_final"] = dict(zip(names, _finite_or_none(run["alpha_hat"][-1]))) \
            if n else None
        out["parameter_values"] = dict(zip(names, m.parameter_values.tolist()))
    simulated = n * setup.dt
    out["simulated_time_s"] = simulated
    out["wall_time_s"] = run.wall_time_s
    out["realtime_factor"] = simulated / run.wall_time_s if run.wall_time_s > 0 and n else None
    verdict = run.verdict
    out["verdict"] = verdict.kind                  # flexarm.sim.verdict.KINDS
    out["verdict_sample"] = verdict.sample         # an int, or None (too short to judge)
    out["verdict_reason"] = verdict.reason
    return out


def phases(setup) -> list:
    """(first control period, the plant's runtime values, the controller told, its mu) of each
    phase of a run: from the start, or an event, to the next event or the end (an event at 0
    replaces the start's)."""
    out = [(0, setup.plant_params, True, setup.mu)]
    for ev in setup.events:
        phase = (ev.step, ev.plant_params, ev.model_params is not None,
                 out[-1][3] if ev.mu is None else ev.mu)
        if ev.step == 0:
            out[-1] = phase
        else:
            out.append(phase)
    return out


def phase_metrics(run: Run) -> list:
    """Per phase of a run with payload events (phases): its span, the payload mass the plant
    carries (kg), whether the controller knew it and its mu, the RMS and largest tip position
    tracking error |e_position| (m; the angle's largest |e_phi|, or a spatial arm's largest
    rotation error |log(R R_d^T)|, in rad) and the largest torque per joint (N m)."""
    setup, m = run.setup, run.model
    t, e = run.t, pose_errors(m, run["rho"], run["rho_d"])
    positions, angles = position_rows(m), angle_rows(m)
    mass_index = _payload_mass_index(m)
    spans = phases(setup)
    out = []
    for k, (start, plant, told, mu) in enumerate(spans):
        stop = spans[k + 1][0] if k + 1 < len(spans) else setup.n_steps
        inside = (t >= start * setup.dt - 1e-12) & (t < stop * setup.dt - 1e-12)
        position = np.linalg.norm(e[inside][:, positions], axis=1) if inside.any() else np.zeros(0)
        out.append({
            "start_s": start * setup.dt, "end_s": stop * setup.dt,
            "payload_mass_kg": None if mass_index is None else float(plant[mass_index]),
            "controller_told": told, "mu": mu,
            "rms_position_error_m": float(np.sqrt(np.mean(position ** 2))) if position.size else None,
            "max_position_error_m": float(position.max()) if position.size else None,
            "max_angle_error_rad": float(np.linalg.norm(e[inside][:, angles], axis=1).max())
            if position.size else None,
            "max_torque_Nm": _abs_max(run["tau"][inside]),
        })
    return out


def _payload_mass_index(model):
    from ..spec.runtime import runtime_slices
    return next((at.start for r, at in runtime_slices(model.runtime) if r.key == "payload.mass"),
                None)


def cycle_rms_position_error(run: Run) -> list:
    """Per period of a move and the rest after it: the RMS of the position error's norm (m)."""
    setup = run.setup
    period = setup.move_time + setup.rest_time
    rows = position_rows(run.model)
    e = run["rho"][:, rows] - run["rho_d"][:, rows]
    norm2 = (e ** 2).sum(axis=1)
    out = []
    for k in range(setup.moves):
        inside = (run.t >= k * period) & (run.t < (k + 1) * period)
        if inside.sum() == 0:
            break
        value = float(np.sqrt(norm2[inside].mean()))
        out.append(value if math.isfinite(value) else None)
    return out
