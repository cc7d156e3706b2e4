"""`flexarm check`: validate a spec and summarise the arm."""
from __future__ import annotations

import json
import math

from ..errors import SpecError
from .common import (EXIT_OK, UsageError, add_verbose, basis_poses, basis_warnings, load_model,
                     parse_angle, parse_pose, pose_warnings, progress, warn)


def register(subparsers):
    check = subparsers.add_parser("check", help="validate a spec and summarise the arm")
    check.add_argument("spec", help="the arm's YAML spec")
    check.add_argument("--json", action="store_true", help="print one JSON object")
    check.add_argument("--pose", help="joint angles t1,t2,... in rad (numbers, pi, + - * /); "
                       "default 0 for the first joint and pi/4 for the others (the straight arm "
                       "is kinematically singular)")
    check.add_argument("--spin", metavar="JOINT=RATE",
                       help="also the elastic modes about a steady spin of JOINT at RATE rad/s "
                       "(the other joints held at --pose, the beams at their deflected equilibrium): "
                       "the centrifugal stiffening and spin softening of a rotating beam")
    check.add_argument("--sample-rate", type=float, metavar="HZ",
                       help="the controller's rate: the basis check covers the arm's frequencies "
                       "up to its Nyquist frequency (default: the --scenario's rate, else a band "
                       "to 100 Hz)")
    check.add_argument("--scenario", metavar="S.yaml",
                       help="also check the basis at the motion's start and end poses")
    add_verbose(check)
    check.set_defaults(run=run)
    return check


def run(args) -> int:
    import numpy as np

    from ..model import analysis
    from ..model.basis_check import band_of, basis_check
    from ..model.derive import NUMERIC_FAILURES, numeric_failure
    from ..spec.plausibility import mode_warnings

    if args.sample_rate is not None and not (math.isfinite(args.sample_rate)
                                             and 0.1 <= args.sample_rate <= 1e5):
        raise UsageError(f"--sample-rate: need a rate in 0.1 .. 100000 Hz, got {args.sample_rate}")
    stages = progress(args)
    model = load_model(args, stages)
    spec = model.spec
    theta = parse_pose(args.pose, model.nj, model.joint_names)
    pose_warnings(args, theta)
    spin = parse_spin(args.spin, model.joint_names)
    scenario = None
    if args.scenario:
        from ..spec.scenario import check_against_model, load_scenario
        scenario = load_scenario(args.scenario)
        check_against_model(scenario, model, len(model.task.rows))
    rate = args.sample_rate or (scenario.sample_rate if scenario is not None else None)
    poses = basis_poses(model, scenario.trajectory if scenario is not None else None,
                        theta if args.pose is not None else None)
    try:
        with np.errstate(all="ignore"):
            summary = check_summary(model, theta, spin)
            summary["basis"] = basis_check(model, poses, band_of(rate))
    except NUMERIC_FAILURES as exc:
        raise SpecError([numeric_failure(spec.source, exc)]) from None
    stages.stage(f"analysed {model.name}")
    warn(args, [f"{spec.source}: warning: {message}" for _, message in mode_warnings(summary["beams"])])
    basis_warnings(args, model, basis=summary["basis"])
    if analysis.rigid_jacobian_condition(model, theta) > analysis.SINGULAR_CONDITION:
        warn(args, [f"--pose: warning: the pose ({', '.join(f'{t:.4g}' for t in theta)}) is "
                     "kinematically singular (J_theta has no inverse there): the payload-dominance "
                     "residual is not defined and the controllers refuse it; pick another"])
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(format_check(model, summary))
    return EXIT_OK


def parse_spin(text, joint_names):
    """`JOINT=RATE` -> (joint index, rate in rad/s), or None."""
    if text is None:
        return None
    name, sep, rate = text.partition("=")
    if not sep or name.strip() not in joint_names:
        hint = ", ".join(joint_names)
        raise UsageError(f"--spin: expected JOINT=RATE with JOINT one of {hint}, got {text!r}")
    try:
        value = parse_angle(rate)
    except UsageError:
        raise UsageError(f"--spin: the rate {rate!r} is not a number (rad/s)") from None
    return joint_names.index(name.strip()), value


def check_summary(model, theta, spin=None) -> dict:
    """The `flexarm check --json` object; `spin` (joint index, rate) adds the modes about it."""
    from ..model import analysis

    summary = {
        "name": model.name,
        "source": model.spec.source,
        "spec_sha256": model.spec.sha256,
        "coordinates": model.coordinate_names,
        "pose": list(map(float, theta)),
        "parameters": dict(zip(model.parameter_names, map(float, model.parameter_values))),
        # the values the emitted code keeps as parameters (NAME_params), with the spec's values
        "runtime": [r.to_json() for r in model.runtime],
        "base_parameters": [{"name": n, "expression": e, "value": float(v)} for n, e, v in
                            zip(model.base.names, model.base.expressions,
                                model.base_parameter_values)],
        "beams": analysis.beam_frequencies(model),
        "frequencies_hz": analysis.arm_frequencies(model, theta),
        "payload_dominance": analysis.payload_dominance(model, theta),
        "derivation_time_s": sum(model.timings.values()),
    }
    if spin is not None:
        joint, rate = spin
        result = analysis.spin_frequencies(model, joint, rate, theta)
        summary["spin"] = {"joint": model.joint_names[joint], "rate_rad_s": rate, **result,
                           "foreshortening": all(b.foreshortening for b in model.spec.beams),
                           "gravity_across": analysis.gravity_across_spin(model, joint, theta)}
    return summary


def format_check(model, s) -> str:
    def hz(values):
        return ", ".join(f"{v:.4g}" for v in values) if values else "(none)"

    lines = [f"{model.name}: {model.nj} joints, {model.ne} elastic coordinates (n = {model.n}); "
             f"derived in {s['derivation_time_s']:.3f} s",
             f"  spec {s['source']}  sha256 {s['spec_sha256'][:16]}",
             "coordinates q:"]
    lines += [f"  {k:2d}  {name}" for k, name in enumerate(s["coordinates"])]
    lines.append("runtime parameters (NAME_params, the spec's values): " + (", ".join(
        f"{r['key']} = " + (f"{r['default'][0]:.6g}" if not r["components"] else
                            "[" + ", ".join(f"{v:.6g}" for v in r["default"]) + "]")
        + f" {r['unit']}" for r in s["runtime"]) or "none (runtime: [], every value folded)"))
    lines.append("rigid-robot parameters (each link about its joint's frame; SI):")
    lines += [f"  {name:<12} {value: .6g}" for name, value in s["parameters"].items()]
    lines.append(f"base parameters ({len(s['base_parameters'])} of {len(s['parameters'])}):")
    lines += [f"  {b['value']: .6g}  = {b['expression']}" for b in s["base_parameters"]]
    if s["beams"]:
        lines.append("beam frequencies, clamped with the outboard arm lumped at the tip [Hz]:")
        for b in s["beams"]:
            label = f"{b['name']} {b['family']}" if "family" in b else b["name"]
            lines.append(f"  {label} ({b['shape']}, {b['modes']} modes; tip {b['tip_mass']:.4g} kg, "
                         f"{b['tip_inertia']:.4g} kg m^2): {hz(b['frequencies_hz'])}")
            lines.append(f"  {'':{len(label)}}  exact frequency equation: {hz(b['exact_hz'])}")
    pose = ", ".join(f"{t:.4g}" for t in s["pose"])
    lines.append(f"arm natural frequencies at theta = ({pose}) rad [Hz]:")
    lines.append(f"  joints locked: {hz(s['frequencies_hz']['joints_locked'])}")
    lines.append(f"  joints free:   {hz(s['frequencies_hz']['joints_free'])}")
    pd = s["payload_dominance"]
    lines.append("payload-dominance residual ||M_tt J_t^-1 J_e - M_te|| / ||M_te||: "
                 + ("n/a (rigid arm)" if model.ne == 0 else
                    "n/a (J_theta singular at this pose)" if pd is None else f"{pd:.4g}"))
    if "basis" in s and model.ne:
        lines += _basis_lines(s["basis"])
    if "spin" in s:
        lines += _spin_lines(s["spin"])
    return "\n".join(lines)


def _basis_lines(basis) -> list:
    """The basis check's table: each frequency against the converged reference's."""
    from ..model.basis_check import TOLERANCE

    ref = basis["reference"]
    state = "converged" if ref["converged"] else "NOT converged"
    lines = [f"basis check: the arm's natural frequencies against a reference basis "
             f"({ref['shape']}, {ref['modes_per_family']} modes a family, {state}: its band moved "
             f"by {100 * ref['largest_change_from_fewer_modes']:.1g} % from 4 modes fewer; "
             f"band to {basis['band_hz']:.4g} Hz):",
             f"  {'pose':<16} {'joints':<7} {'mode':>4} {'Hz':>10} {'reference Hz':>13} "
             f"{'error':>9}  carried by"]
    for r in basis["frequencies"]:
        error = "missing" if r["relative_error"] is None else f"{100 * r['relative_error']:.3g} %"
        hz = "-" if r["hz"] is None else f"{r['hz']:.5g}"
        band = "" if r["in_band"] else "  (above the band)"
        lines.append(f"  {r['pose']:<16} {r['joints']:<7} {r['mode']:>4} {hz:>10} "
                     f"{r['reference_hz']:>13.5g} {error:>9}  {r['family']}{band}")
    missing = (f", {basis['missing_modes']} of its modes missing from the basis"
               if basis["missing_modes"] else "")
    lines.append(f"  {'ok' if basis['ok'] else 'NOT ok'}: worst error in the band "
                 f"{100 * basis['worst_relative_error']:.3g} %{missing} (the check allows "
                 f"{100 * TOLERANCE:g} %)")
    return lines


def _spin_lines(spin) -> list:
    lines = [f"elastic modes about a steady spin of {spin['joint']} at {spin['rate_rad_s']:.6g} rad/s "
             "(the joints prescribed, the beams at their equilibrium):"]
    words = {"neutral": "neutral (undamped)", "decaying": "decays at {:.4g} 1/s",
             "growing": "GROWS at {:.4g} 1/s"}
    for m in spin["modes"]:
        state = words[m["state"]].format(abs(m["growth_per_s"]))
        lines.append(f"  {m['frequency_hz']:10.5g} Hz  {m['family']:<24} {state}")
    if spin["stable"]:
        lines.append("  stable about the spin")
    else:
        lines.append("  NOT stable about the spin: a mode grows" + (
            " (a beam without foreshortening softens without bound as it spins: try "
            "foreshortening: true)" if not spin["foreshortening"] else ""))
    if spin["gravity_across"]:
        lines.append("  gravity is not along the spin axis: the state is not steady, and this is "
                     "the linearisation at the instant of the pose")
    return lines
