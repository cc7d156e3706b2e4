"""What `flexarm tune` hands a user: the tuned controller as a complete scenario (YAML text that
`flexarm simulate` reads as it is), and the JSON report (gains, certificate, passivity deficit)."""
from __future__ import annotations

import math

import numpy as np

from ..model.passivity import passivity_deficit_at
from ..sim.resolution import substeps_for
from .certificate import Gains
from .motion import SETTLE_TIME
from .search import payload_scales
from .synthesis import Tuned

SETTLE_DECAYS = 7.0       # ln(1000): the rest lets the slowest certified mode shrink 1000-fold
PASSIVE_WORDS = "passive"


def passivity_report(spec, model, theta, mu, payload_range) -> dict:
    """The passivity deficit of tauhat -> rhodot_mu at mu, pose theta, over the payload range
    (model.passivity.passivity_deficit_at: 0 where passive, negative where not), with words."""
    from ..model import derive
    from ..spec.variants import plant_variant
    scales = payload_scales(payload_range)
    if model.ne == 0:
        return {"mu": float(mu), "pose": [float(v) for v in theta], "payload_scales": scales,
                "deficit": None, "passive": None,
                "verdict": "a rigid arm: tauhat -> rhodot is passive (the power tauhat^T rhodot is the joints' own)"}
    deficits = []
    for s in scales:
        plant = model if s == 1.0 else derive(plant_variant(spec, s, name=spec.name))
        deficits.append(float(passivity_deficit_at(plant, np.asarray(theta, float), mu)))
    worst = min(deficits)
    if worst == 0.0:
        words = (f"{PASSIVE_WORDS}: tauhat -> rhodot_mu is passive at mu = {mu:g} over the payload "
                 "range (the theory's guarantee holds at this pose)")
    else:
        words = (f"not payload-dominated at this pose: at mu = {mu:g} tauhat -> rhodot_mu is not "
                 f"passive (worst deficit {worst:.3g} at payload x{scales[deficits.index(worst)]:g}), "
                 "so the theory's guarantee does not hold; the certificate above is what holds")
    return {"mu": float(mu), "pose": [float(v) for v in theta], "payload_scales": scales,
            "deficit": deficits, "passive": worst == 0.0, "verdict": words}


def written_shaper(tuned, base):
    """The ShaperSpec the tuned scenario carries: the one designed, else the --scenario's."""
    from ..spec.scenario import ShaperSpec
    d = tuned.shaper
    if d is not None:
        return ShaperSpec(d.kind, tuple(d.flat_frequencies), tuple(d.flat_damping_ratios), d.tolerance)
    return base.trajectory.shaper if base is not None else ShaperSpec()


def shaped_duration(tuned, base) -> float:
    """s: how much later every move of the tuned scenario ends for its shaper."""
    from ..shapers import shaper_of
    return shaper_of(written_shaper(tuned, base)).duration


def _shaper_lines(tuned, base) -> list:
    spec = written_shaper(tuned, base)
    if spec.kind == "none":
        return []
    words = f"   # {tuned.shaper.words()}" if tuned.shaper is not None else ""
    return [f"  shaper: {{kind: {spec.kind}, frequencies_hz: [{', '.join(repr(float(f)) for f in spec.frequencies_hz)}], "
            f"damping_ratios: [{', '.join(repr(float(z)) for z in spec.damping_ratios)}], "
            f"tolerance: {spec.tolerance!r}}}" + words]


def needed_settle_time(cert) -> float:
    """s after the move for the slowest certified mode to shrink 1000-fold: ln(1000) / its decay."""
    return SETTLE_DECAYS / cert.decay_rate if cert.decay_rate > 0 else math.inf


def settle_warning(tuned, base):
    """Where a given scenario's settle_time (or its rest after the move) is shorter than the
    certified decay needs, that in words; None where it is long enough."""
    if base is None:
        return None
    needed = needed_settle_time(tuned.certificate)
    tr = base.trajectory
    rest = base.duration - (tr.move_time * tr.moves + tr.rest_time * (tr.moves - 1)
                            + shaped_duration(tuned, base))
    judged = min(base.settle_time, rest)
    if judged >= needed:
        return None
    return (f"the scenario judges the settling {judged:g} s after the move (settle_time "
            f"{base.settle_time:g} s, duration {base.duration:g} s), but what certifies decays at "
            f"{tuned.certificate.decay_rate:.3g} 1/s at its slowest: an error shrinks 1000-fold only "
            f"after {needed:.3g} s; the run may read as not settled (lengthen settle_time and "
            "duration, or raise --sample-rate)")


def _number(x: float) -> str:
    """A gain as typed: the rounded value's shortest form."""
    return repr(float(x)) if x != int(x) or abs(x) >= 1e15 else f"{int(x)}.0"


def _angle(x: float) -> str:
    """An angle as a multiple of pi/48 where it is one (the scenario reader takes pi)."""
    k = x * 48 / math.pi
    if abs(k - round(k)) < 1e-12 and round(k) != 0:
        from fractions import Fraction
        f = Fraction(int(round(k)), 48)
        num = "pi" if abs(f.numerator) == 1 else f"{abs(f.numerator)}*pi"
        sign = "-" if f.numerator < 0 else ""
        return f"{sign}{num}" + (f"/{f.denominator}" if f.denominator != 1 else "")
    return repr(float(x))


def _matrix(m) -> str:
    m = np.asarray(m, dtype=float)
    if np.count_nonzero(m - np.diag(np.diag(m))) == 0:
        return "[" + ", ".join(_number(v) for v in np.diag(m)) + "]"
    return "[" + ", ".join("[" + ", ".join(_number(v) for v in row) + "]" for row in m) + "]"


def gain_units(model) -> str:
    """The units of the gains' task rows, in words."""
    return ", ".join(f"{n}: Kp N/m, Kd N s/m" if n in ("x", "y", "z") else f"{n}: Kp N m/rad, Kd N m s/rad"
                     for n in model.task.names)


def scenario_text(model, tuned: Tuned, name: str, base=None) -> str:
    """The YAML of a complete scenario running the tuned controller: the trajectory (and sensing,
    duration, substeps, tolerance) of `base` when given, else tuned.trajectory with a rest long
    enough for the slowest certified mode to decay SETTLE_DECAYS e-folds (the settle time), and one
    second more to judge it."""
    g, tr, cert = tuned.gains, tuned.trajectory, tuned.certificate
    integrator = "rk4"     # substeps_for's rule
    if base is not None:
        duration, substeps, settle_time = base.duration, base.substeps, base.settle_time
        integrator = base.integrator
    else:
        # the slowest certified mode shrinks 1000-fold by the settle time; one more second to judge
        settle_time = max(1.0, round(needed_settle_time(cert), 1))
        rest = max(SETTLE_TIME, settle_time + 1.0)
        duration = round(tr.move_time * tr.moves + tr.rest_time * (tr.moves - 1) + rest
                         + shaped_duration(tuned, base), 1)
        substeps = substeps_for(model, np.array(tr.start, float), tuned.sample_rate)
    pose, scale = cert.worst
    if g.mode == "lqg":
        w = g.lqg.weights
        law = (f"the lqg law (elastic-state feedback), bandwidth {w.bandwidth:g} rad/s, "
               f"{w.entries} schedule entr{'y' if w.entries == 1 else 'ies'} along the motion.")
    else:
        law = (f"task bandwidth {tuned.omega:.4g} rad/s (at most {tuned.bandwidth_bound:.4g}: "
               f"{tuned.bound_reason}), damping ratio {tuned.zeta:g}, mu = {g.mu:g}.")
    lines = [
        f"# Tuned by `flexarm tune` for {model.name} at {tuned.sample_rate:g} Hz: {law}",
        f"# Certificate: the sampled closed loop linearised at rest, its worst case searched over "
        f"{cert.claim_words()} ({cert.search_words()}): largest spectral radius "
        f"{cert.max_spectral_radius:.6f} (< 1: certified), slowest decay {cert.decay_rate:.3g} 1/s, "
        f"at theta = ({', '.join(f'{v:.3g}' for v in pose)}) rad, payload x{scale:g}.",
        f"# Gains are matrices over the task rows ({gain_units(model)})." if g.mode != "lqg" else
        "# The schedule's gains are designed from these weights when the scenario runs.",
        f"name: {name}",
        f"duration: {duration:g}",
        f"settle_time: {settle_time:g}   # s after the move: ln(1000) / the slowest certified decay"
        if base is None else f"settle_time: {settle_time:g}",
        f"sample_rate: {tuned.sample_rate:g}",
        f"integrator: {integrator}",
        f"substeps: {substeps}",
        "trajectory:",
        f"  kind: {tr.kind}",
        f"  start: [{', '.join(_angle(v) for v in tr.start)}]",
        f"  end: [{', '.join(_angle(v) for v in tr.end)}]",
        f"  move_time: {tr.move_time:g}",
    ]
    if tr.moves > 1:
        lines += [f"  rest_time: {tr.rest_time:g}", f"  moves: {tr.moves}"]
    lines += _shaper_lines(tuned, base)
    lines += ["controller:", f"  mode: {g.mode}"]
    if g.mode == "lqg":
        w = g.lqg.weights
        lines.append(f"  lqg: {{bandwidth: {w.bandwidth:g}, elastic_weight: {w.elastic_weight:g}, "
                     f"effort: {w.effort:g}, entries: {w.entries}}}")
    elif g.mode == "adaptive":
        lines.append(f"  mu: {g.mu:g}")
        adapted = [(n, v) for n, v in zip(model.parameter_names, tuned.Gamma) if v > 0]
        lines += [f"  Kd: {_matrix(g.Kd)}", f"  Lambda: {_matrix(g.Lambda)}",
                  f"  adapt: [{', '.join(n for n, _ in adapted)}]",
                  f"  Gamma: [{', '.join(_number(v) for _, v in adapted)}]",
                  "  initial: " + (base.controller.initial if base is not None else "zero")]
    else:
        lines += [f"  mu: {g.mu:g}", f"  Kp: {_matrix(g.Kp)}", f"  Kd: {_matrix(g.Kd)}"]
    if g.Kn.size and np.any(g.Kn):
        lines.append(f"  null_damping: [{', '.join(_number(v) for v in g.Kn)}]   # N m s/rad, the self-motion's")
    if base is not None:
        s = base.sensing
        lines += ["sensing:", f"  model: {s.model}", f"  encoder_counts: {s.encoder_counts}",
                  f"  rate_cutoff_hz: {s.rate_cutoff_hz!r}", f"  curvature_noise: {s.curvature_noise!r}",
                  f"  seed: {s.seed}"]
        if base.settle_tolerance:
            lines.append(f"settle_tolerance: [{', '.join(repr(float(v)) for v in base.settle_tolerance)}]")
    else:
        lines.append("sensing: {model: ideal}")
    return "\n".join(lines) + "\n"


def gains_of_scenario(model, scenario) -> Gains:
    """A scenario's controller as task-row matrices (identity where it leaves Lambda out), with
    its null-space damping and its adaptation gains by parameter."""
    from ..sim.setup import gain_matrix as as_matrix
    ctl = scenario.controller
    nt = len(model.task.rows)
    if ctl.mode == "lqg":   # the schedule the simulation designs for the scenario
        from ..sim.setup import lqg_schedule
        return Gains.of_lqg(lqg_schedule(scenario, model))
    Kp = as_matrix(ctl.Kp, nt, False) if ctl.Kp else np.zeros((nt, nt))
    Kn = np.array(ctl.null_damping, dtype=float) if ctl.null_damping else np.zeros(model.nj)
    Gamma = np.zeros(len(model.parameter_names))
    for name, g in zip(ctl.adapt, ctl.Gamma):
        Gamma[model.parameter_names.index(name)] = g
    return Gains(ctl.mode, float(ctl.mu), np.asarray(Kp, float), np.asarray(as_matrix(ctl.Kd, nt, False), float),
                 np.asarray(as_matrix(ctl.Lambda, nt, True), float), Kn, Gamma)


def tune_report(model, tuned: Tuned, passivity: dict, sensing=None) -> dict:
    """The --json of `flexarm tune`: mu, Kp, Kd (Lambda, Gamma), the certificate and more."""
    from .certificate import limits
    out = {"arm": model.name, "task": list(model.task.names)}
    out.update(tuned.as_dict(model.parameter_names))
    out["certificate"]["leaves_out"] = limits(model, tuned.gains.mode, sensing)
    out["passivity_deficit"] = passivity
    return out


# -- the arm's default closed loop ---------------------------------------------------------------

DEFAULT_SCENARIO_REST = 2.0     # s after the default move: the default closed loop's settling


def default_scenario_text(model) -> str:
    """The YAML of the arm's default closed loop: its default motion (motion.default_trajectory)
    under the gains its emitted code defaults to (controller_defaults), at DEFAULT_SAMPLE_RATE,
    with as many plant steps per period as its fastest mode needs and DEFAULT_SCENARIO_REST s
    of rest; what `flexarm fmu --kind cs` exports without a scenario."""
    from .defaults import DEFAULT_SAMPLE_RATE, tuned_defaults
    from .motion import default_trajectory

    defaults, trajectory = tuned_defaults(model), default_trajectory(model)
    nt = len(model.task.rows)

    def matrix(values):
        rows = np.reshape(np.asarray(values, float), (nt, nt))
        return "[" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in rows) + "]"

    substeps = substeps_for(model, np.array(trajectory.start), DEFAULT_SAMPLE_RATE)
    lines = [f"name: {model.name}_default",
             f"duration: {trajectory.move_time + DEFAULT_SCENARIO_REST:g}",
             f"sample_rate: {DEFAULT_SAMPLE_RATE:g}", f"substeps: {substeps}", "trajectory:",
             f"  kind: {trajectory.kind}",
             f"  start: [{', '.join(repr(v) for v in trajectory.start)}]",
             f"  end: [{', '.join(repr(v) for v in trajectory.end)}]",
             f"  move_time: {trajectory.move_time!r}", "controller:", "  mode: fixed",
             f"  mu: {defaults.mu!r}", f"  Kp: {matrix(defaults.Kp)}", f"  Kd: {matrix(defaults.Kd)}"]
    if any(defaults.Kn):
        lines.append(f"  null_damping: [{', '.join(repr(v) for v in defaults.Kn)}]")
    return "\n".join(lines) + "\n"


def default_scenario(model):
    """default_scenario_text, loaded (and so checked) as any scenario is."""
    from ..spec.scenario import load_scenario_text
    return load_scenario_text(default_scenario_text(model), f"{model.name}'s default closed loop")
