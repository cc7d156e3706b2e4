"""The controller defaults an arm's emitted code carries (NAME_control_default_params): the gains
`flexarm tune` chooses for the arm's default motion at DEFAULT_SAMPLE_RATE, and where they came
from, in words for the emitted header."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_SAMPLE_RATE = 200.0    # Hz, the paper's


@dataclass(frozen=True)
class ControllerDefaults:
    """Flattened NT x NT row-major gains, mu, the period, and the header's account of them."""
    certified: bool
    mu: float
    Kp: tuple
    Kd: tuple
    Lambda: tuple
    Kn: tuple                   # NJ
    dt: float
    provenance: tuple           # lines of text


def controller_defaults(spec, model) -> ControllerDefaults:
    """Tuned fixed-gain defaults; Lambda = K_d^-1 K_p = w / (2 zeta) I, so that the adaptive law
    linearised at rest without estimates is the same PD. Zero gains (and the header says so)
    where no candidate certifies."""
    from .certificate import CertificateError
    from .motion import default_trajectory
    from .synthesis import DEFAULT_PAYLOAD_RANGE, NoCertifiedGains, tune

    nt = len(model.task.rows)
    rate = DEFAULT_SAMPLE_RATE
    lo, hi = DEFAULT_PAYLOAD_RANGE
    trajectory = default_trajectory(model)
    start = ", ".join(f"{v:.4g}" for v in trajectory.start)
    end = ", ".join(f"{v:.4g}" for v in trajectory.end)
    try:
        tuned = tune(spec, model, rate, "fixed", DEFAULT_PAYLOAD_RANGE, trajectory)
    except (NoCertifiedGains, CertificateError, ArithmeticError, ValueError, np.linalg.LinAlgError):
        # no gains certify, or the arm's numbers leave the linearisation no meaning (a payload
        # variant scaled negative, say): the defaults say so
        zero = tuple([0.0] * (nt * nt))
        return ControllerDefaults(False, 0.0, zero, zero, zero, tuple([0.0] * model.nj), 1.0 / rate, (
            f"No gains could be certified for this arm at {rate:g} Hz over payloads x{lo:g} to x{hi:g}: the "
            "defaults are zero (feedforward only).",
            "Run `flexarm tune` with a higher --sample-rate or a narrower --payload-range."))
    g, cert = tuned.gains, tuned.certificate
    lam = tuned.omega / (2 * tuned.zeta)
    Lambda = np.round(lam * np.eye(nt), 6)
    pose, scale = cert.worst
    lines = (
        f"Tuned by `flexarm tune` (fixed mode, {rate:g} Hz) for the default motion, a "
        f"{trajectory.kind.replace('_', ' ')} from theta = ({start}) to ({end}) rad: task bandwidth "
        f"{tuned.omega:.4g} rad/s ({tuned.bound_reason} bounds it at {tuned.bandwidth_bound:.4g}), "
        f"damping ratio {tuned.zeta:g}, mu = {g.mu:g}; Kp = w^2 Lambda_t, Kd = 2 zeta w Lambda_t "
        "with Lambda_t the rigid robot's task-space inertia at the start.",
        f"Certified: the sampled closed loop linearised at rest at {len(cert.poses)} poses of that "
        f"motion's workspace x payloads x{lo:g} to x{hi:g} has spectral radius at most "
        f"{cert.max_spectral_radius:.6f} (slowest decay {cert.decay_rate:.3g} 1/s, at theta = "
        f"({', '.join(f'{v:.3g}' for v in pose)}) rad, payload x{scale:g}).",
        f"Lambda = Kd^-1 Kp = {lam:.4g} I (1/s) for the adaptive law; nothing adapted (Gamma = 0). For "
        "another motion, rate or payload range, run `flexarm tune`.")
    Kn = tuple(float(v) for v in g.Kn) if g.Kn.size else tuple([0.0] * model.nj)
    if any(Kn):
        lines += (f"The self-motion of this redundant arm is damped by Kn = ({', '.join(f'{v:.4g}' for v in Kn)}) "
                  "N m s/rad in the task's null space.",)
    return ControllerDefaults(True, float(g.mu), tuple(float(v) for v in g.Kp.ravel()),
                              tuple(float(v) for v in g.Kd.ravel()), tuple(float(v) for v in Lambda.ravel()),
                              Kn, 1.0 / rate, lines)


DEFAULT_SCENARIO_REST = 2.0     # s after the default move: the default closed loop's settling


def default_scenario_text(model) -> str:
    """The YAML of the arm's default closed loop: its default motion (motion.default_trajectory)
    under the gains its emitted code defaults to (controller_defaults), at DEFAULT_SAMPLE_RATE,
    with as many plant steps per period as its fastest mode needs and DEFAULT_SCENARIO_REST s
    of rest; what `flexarm fmu --kind cs` exports without a scenario."""
    from .motion import default_trajectory
    from .report import substeps_for

    defaults, trajectory = model.controller_defaults, default_trajectory(model)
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
