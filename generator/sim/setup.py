"""A scenario turned into numbers both backends use: gains as task-space matrices, the adapted
parameters as flags and gains, the trajectory's end points, the sensing configuration."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..emit.simulate import log_width
from ..errors import FlexarmError
from ..model.arm_data import GAUGES_PER_BEAM
from ..model.analysis import resting_deflection
from ..spec.runtime import with_payload
from ..shapers import shaper_of
from .integrators import EVALUATIONS, NAMES

MODES = {"fixed": 0, "fixed_full": 1, "adaptive": 2, "lqg": 3}
TRAJECTORIES = {"task_quintic": 0, "joint_quintic": 1}

# What a run may ask for, checked before anything is allocated (too_large). A real use is far
# below each: the paper's runs log 1,200 and 9,600 samples of 54 values (0.5 and 4 MB) and take
# 6,000 and 48,000 RK4 steps of the plant.
# The log (and the gauge noise drawn for it) in memory: 2 GB is 4.6 million samples of the 3R
# flexible arm, 6 hours at 200 Hz, yet fits the memory of any machine that runs flexarm.
MAX_LOG_BYTES = 2e9
# RK4 steps of the plant (samples x substeps; a DOP853 step counts as 3), the time a run takes: 2e9 steps of the 3R flexible
# arm are about an hour in C (~1.7 us a step, control included), 2e7 under two hours in Python
# (~0.3 ms a step). Ctrl-C stops a run at once, so these only refuse what could never finish.
MAX_PLANT_STEPS = {"c": 2e9, "python": 2e7}
SECONDS_PER_PLANT_STEP = {"c": 1.7e-6, "python": 3e-4}   # the 3R flexible arm, for the message


class RunRefused(FlexarmError):
    """A run refused before it is allocated: a non-finite duration or rate, a log or a step count
    beyond the limits above (bad input: the CLI exits 2)."""


@dataclass
class Setup:
    mode: int
    Kp: np.ndarray
    Kd: np.ndarray
    Lambda: np.ndarray
    Kn: np.ndarray                 # NJ self-motion damping (N m s/rad)
    mu: float
    Gamma: np.ndarray
    adapt: np.ndarray
    alpha0: np.ndarray
    dt: float
    n_steps: int
    substeps: int
    integrator: str                # "rk4" or "dop853" (scenario.INTEGRATORS)
    trajectory_kind: int
    trajectory_start: np.ndarray   # NJ3 values (rho for a task quintic, theta for a joint one)
    trajectory_end: np.ndarray
    move_time: float
    rest_time: float
    moves: int
    theta0: np.ndarray
    realistic: bool
    encoder_step: float
    cutoff_hz: float
    noise: np.ndarray | None       # n_steps x gauge_readings noise, None when none
    plant_params: np.ndarray = None   # the plant's runtime values at the start (Model.runtime)
    model_params: np.ndarray = None   # those the controller knows at the start
    events: tuple = ()                # ParameterEvent per payload event, in time order
    shaper: object = None             # flexarm.shapers.Shaper of the trajectory, None: unshaped
    lqg: dict = None                  # MODE_LQG: the schedule's control_params fields (LqgDesign.params)


@dataclass(frozen=True)
class ParameterEvent:
    """Before control period `step`: the plant's runtime values become `plant_params`; where the
    controller is told, its own become `model_params` and its known rigid parameters `alpha0`;
    its mu becomes `mu` where given."""
    step: int
    plant_params: np.ndarray
    model_params: np.ndarray = None
    alpha0: np.ndarray = None
    mu: float = None


def gain_matrix(value, n, default_identity):
    if not value:
        return np.eye(n) if default_identity else np.zeros((n, n))
    value = np.array(value, dtype=float)
    return np.diag(value) if value.ndim == 1 else value


def _bytes(n) -> str:
    for unit, scale in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n:.0f} bytes"


def _duration(seconds) -> str:
    for unit, scale in (("years", 3.156e7), ("days", 86400), ("hours", 3600), ("minutes", 60)):
        if seconds >= 2 * scale:
            return f"{seconds / scale:.3g} {unit}"
    return f"{seconds:.3g} s"


def _count(n) -> str:
    return f"{n:.3g}".replace("e+0", "e").replace("e+", "e")


def gauge_readings(model) -> int:
    """Gauge readings per sample: GAUGES per beam and deformation family (a planar beam's
    curvatures; a spatial beam's bending along y and z and twist rates, those it has)."""
    return sum(len(b.families) for b in model.spec.beams) * GAUGES_PER_BEAM


def run_size(scenario, model, duration=None) -> tuple:
    """(control samples, log width, gauge noise width) of a run, by arithmetic alone."""
    seconds = scenario.duration if duration is None else duration
    for key, value in (("duration", seconds), ("sample_rate", scenario.sample_rate)):
        if not (math.isfinite(value) and value > 0):
            where = "" if key == "duration" and duration is not None else f"{scenario.source}: "
            raise RunRefused(f"{where}{key} must be a finite number > 0, not {value}")
    if not (isinstance(scenario.substeps, int) and scenario.substeps >= 1):
        raise RunRefused(f"{scenario.source}: substeps must be an integer >= 1, "
                         f"not {scenario.substeps}")
    ratio = seconds / (1.0 / scenario.sample_rate)     # as make_setup computes it
    if not math.isfinite(ratio):
        raise RunRefused(f"duration x sample_rate is {ratio} samples: shorten the duration or "
                         "lower sample_rate")
    samples = round(ratio)            # a Python int, however large
    realistic = scenario.sensing.model == "realistic" and scenario.sensing.curvature_noise > 0
    noise = gauge_readings(model) if realistic else 0
    return samples, log_width(model.n, model.nj, len(model.parameter_names), 3 if model.planar else 6), noise


def too_large(scenario, model, duration=None, backend="c"):
    """Raise RunRefused, with the figures, if the run's log would not fit MAX_LOG_BYTES or its
    plant steps exceed MAX_PLANT_STEPS[backend]."""
    samples, width, noise = run_size(scenario, model, duration)
    what = "--duration" if duration is not None else "duration"
    size = samples * (width + noise) * 8
    if size > MAX_LOG_BYTES:
        shape = f"{samples} samples x ({width} + {noise} noise) x 8 bytes" if noise else \
            f"{samples} samples x {width} x 8 bytes"
        raise RunRefused(f"the log would take {_bytes(size)} ({shape}); the limit is "
                         f"{_bytes(MAX_LOG_BYTES)}: shorten {what} or lower sample_rate")
    steps = samples * scenario.substeps
    # in RK4 steps' worth of dynamics evaluations: a DOP853 step costs three RK4 steps
    rk4_steps = steps * EVALUATIONS[scenario.integrator] / EVALUATIONS["rk4"]
    if rk4_steps > MAX_PLANT_STEPS[backend]:
        estimate = _duration(rk4_steps * SECONDS_PER_PLANT_STEP[backend])
        name = NAMES[scenario.integrator]
        worth = "" if scenario.integrator == "rk4" else f", the time of {_count(rk4_steps)} RK4 steps"
        raise RunRefused(f"the run would take {_count(steps)} plant {name} steps ({samples} samples "
                         f"x {scenario.substeps} substeps{worth}), about {estimate} with the "
                         f"{backend} backend; the limit is {_count(MAX_PLANT_STEPS[backend])} RK4 "
                         f"steps: shorten {what}, or lower sample_rate or substeps")


def known_parameters(model, model_params, zeroed):
    """alpha0: the rigid parameters of the runtime values the controller knows, those adapted
    from zero (`zeroed`, a mask) set to 0 (they are read only when the controller starts)."""
    alpha0 = model.rigid_parameters(model_params)
    alpha0[zeroed] = 0.0
    return alpha0


def parameter_events(scenario, model, dt, plant_params, zeroed) -> tuple:
    """The scenario's payload events as ParameterEvent, each from the plant's values before it."""
    out, current = [], plant_params
    for event in scenario.events:
        payload = None if event.action == "release" else (event.payload or model.spec.payload)
        current = with_payload(model.runtime, current, payload, model.planar)
        told = current if event.told else None
        alpha0 = known_parameters(model, told, zeroed) if event.told else None
        out.append(ParameterEvent(int(round(event.time / dt)), current, told, alpha0, event.mu))
    return tuple(out)


def make_setup(scenario, model, mu=None, duration=None, backend="c", plant_params=None,
               model_params=None) -> Setup:
    """The run's numbers; refuses (RunRefused) a run beyond the limits before allocating it.
    plant_params and model_params: the plant's and the controller's runtime values (flat, in
    Model.runtime order; default the spec's)."""
    too_large(scenario, model, duration, backend)
    nt = len(model.task.rows)
    ctl, tr, sensing = scenario.controller, scenario.trajectory, scenario.sensing
    adapt = np.array([1 if n in ctl.adapt else 0 for n in model.parameter_names], dtype=int)
    gamma = np.zeros(len(model.parameter_names))
    for name, g in zip(ctl.adapt, ctl.Gamma):
        gamma[model.parameter_names.index(name)] = g
    plant_params = model.runtime_defaults if plant_params is None else np.asarray(plant_params, float)
    model_params = model.runtime_defaults if model_params is None else np.asarray(model_params, float)
    zeroed = (adapt == 1) if ctl.mode == "adaptive" and ctl.initial == "zero" else \
        np.zeros(adapt.size, dtype=bool)
    alpha0 = known_parameters(model, model_params, zeroed)
    start, end = np.array(tr.start), np.array(tr.end)
    nj3 = max(model.nj, 3 if model.planar else 6)    # the task coordinates or the joint angles
    if tr.kind == "task_quintic":     # the tip of the arm at rest at those joint angles
        num = model.numeric()
        start = num.tip_pose(np.concatenate([start, resting_deflection(model, start)]))
        end = num.tip_pose(np.concatenate([end, resting_deflection(model, end)]))
    dt = 1.0 / scenario.sample_rate
    n_steps = int(round((scenario.duration if duration is None else duration) / dt))
    readings = gauge_readings(model)
    rng = np.random.default_rng(sensing.seed)
    realistic = sensing.model == "realistic"
    noise = (rng.normal(0.0, sensing.curvature_noise, (n_steps, readings))
             if realistic and sensing.curvature_noise > 0 and readings else None)
    return Setup(
        mode=MODES[ctl.mode], Kp=gain_matrix(ctl.Kp, nt, False), Kd=gain_matrix(ctl.Kd, nt, False),
        Lambda=gain_matrix(ctl.Lambda, nt, True),
        Kn=np.array(ctl.null_damping, dtype=float) if ctl.null_damping else np.zeros(model.nj),
        mu=ctl.mu if mu is None else mu, Gamma=gamma,
        adapt=adapt, alpha0=alpha0, dt=dt, n_steps=n_steps, substeps=scenario.substeps,
        integrator=scenario.integrator,
        trajectory_kind=TRAJECTORIES[tr.kind], trajectory_start=np.pad(start, (0, nj3 - len(start))),
        trajectory_end=np.pad(end, (0, nj3 - len(end))),
        move_time=tr.move_time, rest_time=tr.rest_time, moves=tr.moves,
        theta0=np.array(tr.start), realistic=realistic,
        encoder_step=2 * np.pi / sensing.encoder_counts, cutoff_hz=sensing.rate_cutoff_hz,
        noise=noise, plant_params=plant_params, model_params=model_params,
        events=parameter_events(scenario, model, dt, plant_params, zeroed),
        shaper=shaper_of(tr.shaper) if tr.shaper.kind != "none" else None,
        lqg=lqg_schedule(scenario, model).params() if ctl.mode == "lqg" else None)


def lqg_schedule(scenario, model):
    """The lqg mode's gain schedule for the scenario (flexarm.tuning.lqg), designed on the
    controller's model along the motion's joint path at the scenario's rate and sensing."""
    from ..tuning import lqg, motion
    ctl = scenario.controller.lqg
    weights = lqg.LqgWeights(ctl.bandwidth, ctl.elastic_weight, ctl.effort, ctl.entries)
    path = motion.joint_path(model, scenario.trajectory)
    return lqg.design(model, path, scenario.sample_rate, scenario.sensing, weights)


def last_move_end(setup: Setup) -> float:
    """s: when the last move ends, an input shaper's duration after the unshaped one."""
    extra = setup.shaper.duration if setup.shaper is not None else 0.0
    return (setup.moves - 1) * (setup.move_time + setup.rest_time) + setup.move_time + extra


def shaper_arrays(setup: Setup):
    """(amplitudes, times) of the setup's input shaper for the runtime's trajectory, () unshaped."""
    if setup.shaper is None:
        return (), ()
    return setup.shaper.amplitudes, setup.shaper.times
