"""Scenario files: the trajectory, the controller and its gains, the sample rate and the sensing
model of one closed-loop experiment. Validated like specs: every problem at once, file, line, key.

Gains are given per task coordinate either as a list (the diagonal) or as a full matrix (a list of
rows); parameters to adapt are named as in docs/physics.md ("link2.m", "rotor1.I", ...).
"""
from __future__ import annotations

import difflib
import re
from dataclasses import dataclass, field
from typing import Optional

from ..errors import SpecError
from .loader import _check_physical, _key_node, _quote, read_document, read_file  # as specs
from .types import Payload, spec_field

MAX_MU = 10.0     # |mu| of the mu-tip output: 0 is the joints' output, 1 the tip; far beyond, noise

TRAJECTORIES = ("task_quintic", "joint_quintic")
MODES = ("fixed", "fixed_full", "adaptive", "lqg")
SENSING = ("ideal", "realistic")
INITIAL = ("zero", "true")
INTEGRATORS = ("rk4", "dop853")     # sim.integrators
ACTIONS = ("grasp", "release")
SHAPERS = ("none", "zv", "zvd", "ei")         # flexarm.shapers.KINDS


@dataclass(frozen=True)
class ShaperSpec:
    """The impulses the motion's timing law is convolved with, one shaper per frequency."""
    kind: str = spec_field(
        "string", "none; zv (zero vibration at each frequency, two impulses half a period apart); "
        "zvd (zero vibration and zero slope there, three impulses over a period); ei (extra "
        "insensitive: at most `tolerance` of the vibration over the widest band of frequencies, "
        "three impulses over a period). One shaper per frequency, convolved.", "none",
        choices=SHAPERS)
    frequencies_hz: tuple = spec_field(
        "vector", "The natural frequencies (Hz) of the closed loop's modes to shape, each > 0 "
        "(`flexarm tune --shaper` designs them for the loop it certifies).", ())
    damping_ratios: tuple = spec_field(
        "vector", "Their damping ratios, each in [0, 1), one per frequency; default 0.", ())
    tolerance: float = spec_field(
        "number", "ei: the residual vibration allowed at the design frequency (a fraction of the "
        "unshaped motion's).", 0.05, exclusive_minimum=0.0, maximum=0.5)


@dataclass(frozen=True)
class TrajectorySpec:
    """Rest-to-rest quintics between two joint configurations: in task space between their rigid
    images (eq. 52), or the rigid image of the joint quintic (eqs. 53-54); `moves` > 1 goes back
    and forth with `rest_time` between reversals."""
    kind: str = spec_field("string", "Trajectory family.", choices=TRAJECTORIES)
    start: tuple = spec_field("vector", "Start joint angles (rad), one per joint.")
    end: tuple = spec_field("vector", "End joint angles (rad), one per joint.")
    move_time: float = spec_field("number", "Duration of one move (s).", exclusive_minimum=0.0)
    rest_time: float = spec_field("number", "Rest between reversals (s).", 0.0, minimum=0.0)
    moves: int = spec_field("integer", "Number of moves.", 1, minimum=1, maximum=100000)
    shaper: ShaperSpec = spec_field(
        "entity", "An input shaper of the motion: every move ends the shaper's duration later "
        "(the simulation's summary says how much).", ShaperSpec(), entity=ShaperSpec)


@dataclass(frozen=True)
class LqgSpec:
    """The weights of MODE_LQG's design (elastic-state feedback): every term of its cost is an
    energy, so they are pure numbers but the bandwidth."""
    bandwidth: float = spec_field(
        "number", "rad/s: the rigid joints' deviation is weighed as a spring of this frequency on "
        "their inertia.", 5.0, exclusive_minimum=0.0, maximum=1e4)
    elastic_weight: float = spec_field(
        "number", "The elastic deviation's strain and kinetic energy against the rigid one's.", 1.0,
        exclusive_minimum=0.0, maximum=1e8)
    effort: float = spec_field(
        "number", "The torque's weight, relative to the joint inertia over the bandwidth squared.",
        1.0, exclusive_minimum=0.0, maximum=1e8)
    entries: int = spec_field(
        "integer", "Gain-schedule entries, spread along the motion's joint path (1: its middle).", 1,
        minimum=1, maximum=5)


@dataclass(frozen=True)
class ControllerSpec:
    mode: str = spec_field("string", "fixed: eqs. 27 + 20 with eq. 50; fixed_full: with the q_ed "
                           "estimator of eqs. 12-14; adaptive: eqs. 44-49; lqg: elastic-state "
                           "feedback (the rigid inverse dynamics + LQR on a Kalman estimate of the "
                           "joint and elastic states).", choices=MODES)
    mu: float = spec_field("number", "The mu of the mu-tip output (eq. 5).", 0.92, minimum=-MAX_MU,
                           maximum=MAX_MU)
    Kp: tuple = spec_field("matrix", "Position gain (diagonal list or matrix).", ())
    Kd: tuple = spec_field("matrix", "Rate gain (diagonal list or matrix).", ())
    Lambda: tuple = spec_field("matrix", "Filtered-error weight of eq. 29 (adaptive); default I.", ())
    null_damping: tuple = spec_field(
        "vector", "Joint damping of a redundant arm's self-motion (N m s/rad), one per joint, "
        "applied in the task's dynamically consistent null space as -N^T Kn N thetadot (it "
        "accelerates no task row and only takes energy out); default 0.", ())
    adapt: tuple = spec_field("names", "Parameters to adapt (adaptive mode).", ())
    Gamma: tuple = spec_field("vector", "Adaptation gains, one per adapted parameter.", ())
    initial: str = spec_field("string", "Initial estimates of the adapted parameters.", "zero",
                              choices=INITIAL)
    lqg: LqgSpec = spec_field("entity", "The weights of the lqg mode's design.", LqgSpec(),
                              entity=LqgSpec)


@dataclass(frozen=True)
class SensingSpec:
    """ideal: the plant's theta, thetadot, rho, rhodot at the sample instants. realistic: what the
    paper's rig measured: quantised encoders, rates by differencing through the second-order
    Butterworth filter, the tip from 3 strain gauges per beam (cubic fit) and forward kinematics;
    on a spatial beam 3 gauges per deformation family (the curvature of each bending plane, the
    twist rate of torsion from shear gauges), the angular rate from differenced rotations."""
    model: str = spec_field("string", "Sensing model.", "ideal", choices=SENSING)
    encoder_counts: int = spec_field("integer", "Encoder counts per output revolution.", 65536,
                                     minimum=16)
    # 3 Hz: chosen on the paper's arm in the clamped-free basis flexarm used to ship, where faster
    # filters let the second assumed mode destabilise the mu-tip rate feedback. In the paper's
    # own basis the paper's gains are slowly unstable at the end pose for most cutoffs (spectral
    # radius 1.0017 at 3 and 8 Hz, 0.99976 at 12 Hz: README, "Scenarios").
    rate_cutoff_hz: float = spec_field("number", "Butterworth cutoff of the rate filters (Hz).",
                                       3.0, exclusive_minimum=0.0)
    curvature_noise: float = spec_field("number", "Std of the gauge curvature noise (1/m).", 0.0,
                                        minimum=0.0)
    seed: int = spec_field("integer", "Seed of the gauge noise.", 0, minimum=0)


@dataclass(frozen=True)
class PayloadEvent:
    """At `time` the plant's payload changes: grasped (`payload`, default the spec's) or released
    (no payload); the controller is told (its known payload and rigid parameters become the new
    ones) or not (a fixed-gain controller keeps what it knew, an adaptive one learns it)."""
    time: float = spec_field("number", "When (s from the start); an event at 0 sets the payload the "
                             "run starts with.", minimum=0.0)
    action: str = spec_field("string", "grasp: the plant now carries `payload`; release: no payload.",
                             choices=ACTIONS)
    payload: Optional[Payload] = spec_field(
        "entity", "The payload grasped (mass, first_moment, inertia as in a spec); default the "
        "spec's.", None, entity=Payload)
    told: bool = spec_field("boolean", "The controller is told of the change (its runtime "
                            "parameters and known rigid parameters updated).", True)
    mu: Optional[float] = spec_field(
        "number", "The mu the controller switches to at the event, told or not (a gain schedule "
        "on the gripper's state: mu near 1 needs a payload that dominates the arm, a light one a "
        "smaller mu); default: unchanged.", None, minimum=-MAX_MU, maximum=MAX_MU)


@dataclass(frozen=True)
class Scenario:
    name: str = spec_field("identifier", "Scenario name.")
    duration: float = spec_field("number", "Simulated time (s).", exclusive_minimum=0.0)
    trajectory: TrajectorySpec = spec_field("entity", "The desired motion.", entity=TrajectorySpec)
    controller: ControllerSpec = spec_field("entity", "The controller.", entity=ControllerSpec)
    # bounds far beyond any use, so a typo is an error: 100 kHz is 100 times the fastest loops of
    # flexible arms; 1000 RK4 steps per period resolve modes 100 times faster than the sample rate
    sample_rate: float = spec_field("number", "Controller rate (Hz).", 200.0, minimum=0.1,
                                    maximum=100000.0)
    substeps: int = spec_field("integer", "Plant integrator steps per control period.", 10,
                               minimum=1, maximum=1000)
    integrator: str = spec_field(
        "string", "The plant's fixed-step integrator: rk4 (classical Runge-Kutta, 4 evaluations a "
        "step) or dop853 (Dormand and Prince's 8th-order method, 12 a step: as accurate on the "
        "fastest mode at 2 steps a period as rk4 at 10).", "rk4", choices=INTEGRATORS)
    sensing: SensingSpec = spec_field("entity", "The sensing model.", SensingSpec(), entity=SensingSpec)
    settle_time: float = spec_field(
        "number", "Time after the last move (s) from which the verdict requires the tracking error "
        "within settle_tolerance, to the end; default 1 s, the paper's residual-error time.", 1.0,
        exclusive_minimum=0.0, maximum=1e6)
    # the default is flexarm.sim.verdict.DEFAULT_SETTLE_TOLERANCE on the rows the arm controls
    settle_tolerance: tuple = spec_field(
        "vector", "Largest tracking error of a settled run, per controlled task row like the "
        "gains (m, m, rad): the verdict is settled when the tip's error stays within it from "
        "settle_time after the last move to the end; each > 0. Default: 1 mm in position and 5 mrad in angle, "
        "[0.001, 0.001, 0.005] for three rows, [0.001, 0.001] for two, [0.005] for one; on a "
        "spatial arm 1 mm in position and 2 mrad in orientation (rx, ry, rz).", ())
    events: tuple = spec_field(
        "entities", "Payload changes during the run (grasp, release), in time order.", (),
        entity=PayloadEvent)
    source: str = field(default="<string>", metadata=dict(kind="internal"))
    lines: tuple = field(default=(), metadata=dict(kind="internal"))   # ((key path, line), ...)


def load_scenario(path) -> Scenario:
    return load_scenario_text(read_file(path, "scenario"), str(path))


def load_scenario_text(text: str, source: str = "<string>") -> Scenario:
    import dataclasses

    root, reader, problems = read_document(text, source, "scenario")
    scenario = reader.entity(Scenario, root, "")
    problems.raise_if_any()
    for i, event in enumerate(scenario.events):     # a grasped payload is physical, as a spec's
        if event.payload is not None:
            node = _key_node(_item_node(_key_node(root, "events", value=True), i), "payload",
                             value=True)
            _check_physical(event.payload, node, f"events[{i}].payload", problems,
                            planar=event.payload.inertia_products is None)
    problems.raise_if_any()
    _check_shaper(scenario, reader, source)
    sensing = scenario.sensing
    if sensing.model == "realistic" and not sensing.rate_cutoff_hz < scenario.sample_rate / 2:
        # above the Nyquist rate the Butterworth design does not exist (the rates would be raw)
        line = reader.lines.get("sensing.rate_cutoff_hz", reader.lines.get("sensing", 1))
        raise SpecError([f"{source}:{line}: sensing.rate_cutoff_hz: {sensing.rate_cutoff_hz:g} Hz "
                         f"must be below half the sample rate ({scenario.sample_rate / 2:g} Hz)"])
    return dataclasses.replace(scenario, source=source, lines=tuple(sorted(reader.lines.items())))


def _check_shaper(scenario, reader, source):
    """The shaper's frequencies and damping ratios build a shaper the runtime can apply."""
    spec = scenario.trajectory.shaper
    if spec.kind == "none" and not spec.frequencies_hz:
        return
    from ..shapers import ShaperError, shaper_of
    try:
        shaper_of(spec)
    except ShaperError as exc:
        line = reader.lines.get("trajectory.shaper", reader.lines.get("trajectory", 1))
        raise SpecError([f"{source}:{line}: trajectory.shaper: {exc}"]) from None


def _item_node(node, index):
    """The index-th item of a sequence node (the node itself otherwise)."""
    return node.value[index] if hasattr(node, "value") and isinstance(node.value, list) \
        and index < len(node.value) else node


def check_against_model(scenario: Scenario, model, task_dimension: int):
    """The checks that need the arm: sizes of vectors and gains, parameter names, the mode.

    `adapt` and `Gamma` are checked whatever the mode (a fixed mode ignores a valid list, so one
    scenario switches modes by its `mode` line alone, but a wrong name is an error in any mode)."""
    lines = dict(scenario.lines)
    problems = []

    def line_of(path):
        # a key that is absent (a missing Kd) is reported at the line of its parent's key
        while path and path not in lines:
            path = re.sub(r"(^|\.)[^.\[]*$|\[\d+\]$", "", path)
        return lines.get(path, 1)

    def add(path, message):
        problems.append(f"{scenario.source}:{line_of(path)}: {path}: {message}")

    tr, ctl = scenario.trajectory, scenario.controller
    for key in ("start", "end"):
        if len(getattr(tr, key)) != model.nj:
            add(f"trajectory.{key}", f"expected {model.nj} joint angles ({', '.join(model.joint_names)}), "
                f"got {len(getattr(tr, key))}")
    if ctl.null_damping and len(ctl.null_damping) != model.nj:
        add("controller.null_damping", f"expected {model.nj} values, one per joint, got {len(ctl.null_damping)}")
    if any(not v >= 0 for v in ctl.null_damping):
        add("controller.null_damping", "each value must be >= 0 (a damping)")
    for key in ("Kp", "Kd", "Lambda"):
        value = getattr(ctl, key)
        if value and not _gain_shape_ok(value, task_dimension):
            add(f"controller.{key}", f"expected {task_dimension} diagonal values or a "
                f"{task_dimension}x{task_dimension} matrix")
    if ctl.mode not in ("adaptive", "lqg") and not ctl.Kd:
        add("controller.Kd", "a fixed-gain controller needs Kd (and Kp)")
    if ctl.mode == "adaptive" and not ctl.Kd:
        add("controller.Kd", "the adaptive controller needs Kd")
    seen = set()
    for i, name in enumerate(ctl.adapt):
        if name in seen:
            add(f"controller.adapt[{i}]", f"parameter {_quote(name)} is listed twice")
        elif name not in model.parameter_names:
            hint = difflib.get_close_matches(name, model.parameter_names, n=1)
            extra = f"did you mean '{hint[0]}'? " if hint else ""
            add(f"controller.adapt[{i}]", f"unknown parameter {_quote(name)}: {extra}pick from "
                f"{', '.join(model.parameter_names)}")
        seen.add(name)
    if len(ctl.Gamma) != len(ctl.adapt):
        add("controller.Gamma", f"expected one gain per adapted parameter ({len(ctl.adapt)}), "
            f"got {len(ctl.Gamma)}")
    if any(g < 0 for g in ctl.Gamma):
        add("controller.Gamma", "adaptation gains must be >= 0")
    tolerance = scenario.settle_tolerance
    if (tolerance or "settle_tolerance" in lines) and len(tolerance) != task_dimension:
        add("settle_tolerance", f"expected {task_dimension} values, one per controlled task row "
            f"({', '.join(model.task.names)}), got {len(tolerance)}")
    for i, value in enumerate(tolerance):
        if not value > 0:       # finite already (the reader refuses inf and nan)
            add(f"settle_tolerance[{i}]", f"expected a number > 0 (m or rad), got {value:g}")
    if ctl.mode == "fixed_full" and model.ne == 0:
        add("controller.mode", "fixed_full needs flexible links (this arm is rigid)")
    runtime = {r.key for r in model.runtime}
    missing = [k for k in PAYLOAD_KEYS if k not in runtime]
    for i, event in enumerate(scenario.events):
        if missing:
            add(f"events[{i}]", f"a payload event needs the payload's values runtime in the spec "
                f"({', '.join(missing)} folded: list them under `runtime:`, or leave `runtime:` out)")
            break
        if i and event.time < scenario.events[i - 1].time:
            add(f"events[{i}].time", f"{event.time:g} s is before the previous event "
                f"({scenario.events[i - 1].time:g} s): list the events in time order")
        if event.time >= scenario.duration:
            add(f"events[{i}].time", f"{event.time:g} s is not within the run (duration "
                f"{scenario.duration:g} s)")
        if event.action == "release" and event.payload is not None:
            add(f"events[{i}].payload", "a release carries no payload: remove it")
        payload = event.payload
        if payload is not None and not model.planar and payload.inertia_products is None \
                and payload.inertia != 0.0:
            add(f"events[{i}].payload.inertia", "a number is I_zz alone, which only a planar arm "
                "takes: this arm is spatial, so give the tensor {xx, yy, zz, xy, xz, yz}")
        if payload is not None and model.planar and payload.first_moment_z != 0.0:
            add(f"events[{i}].payload.first_moment", "this arm is planar: a payload's first "
                "moment has no z component here (sz = 0)")
    if problems:
        raise SpecError(problems)


PAYLOAD_KEYS = ("payload.mass", "payload.first_moment", "payload.inertia")


def _gain_shape_ok(value, n):
    if all(isinstance(v, float) for v in value):
        return len(value) == n
    return len(value) == n and all(len(row) == n for row in value)
