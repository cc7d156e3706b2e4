"""`flexarm check`: validate a spec and summarise the arm."""
from __future__ import annotations

import json

import numpy as np

from . import EXIT_OK
from ..errors import SpecError
from ..model import analysis
from ..model.derive import NUMERIC_FAILURES, numeric_failure
from ..spec.plausibility import mode_warnings
from .common import add_verbose, parse_pose, pose_warnings, progress, spec_warnings, warn


def register(subparsers):
    check = subparsers.add_parser("check", help="validate a spec and summarise the arm")
    check.add_argument("spec", help="the arm's YAML spec")
    check.add_argument("--json", action="store_true", help="print one JSON object")
    check.add_argument("--pose", help="joint angles t1,t2,... in rad (numbers, pi, + - * /); "
                       "default 0 for the first joint and pi/4 for the others (the straight arm "
                       "is kinematically singular)")
    add_verbose(check)
    check.set_defaults(run=run)
    return check


def run(args) -> int:
    from .. import derive, load_spec

    stages = progress(args)
    spec = load_spec(args.spec)
    stages.stage(f"loaded {args.spec}")
    spec_warnings(args, spec)
    model = derive(spec)
    stages.stage(f"derived {model.name}: {model.nj} joints, {model.ne} elastic coordinates")
    theta = parse_pose(args.pose, model.nj, model.joint_names)
    pose_warnings(args, theta)
    try:
        with np.errstate(all="ignore"):
            summary = check_summary(model, theta)
    except NUMERIC_FAILURES as exc:
        raise SpecError([numeric_failure(spec.source, exc)]) from None
    stages.stage(f"analysed {model.name}")
    warn(args, [f"{spec.source}: warning: {message}" for _, message in mode_warnings(summary["beams"])])
    if analysis.rigid_jacobian_condition(model, theta) > analysis.SINGULAR_CONDITION:
        warn(args, [f"--pose: warning: the pose ({', '.join(f'{t:.4g}' for t in theta)}) is "
                     "kinematically singular (J_theta has no inverse there): the payload-dominance "
                     "residual is not defined and the controllers refuse it; pick another"])
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(format_check(model, summary))
    return EXIT_OK


def check_summary(model, theta) -> dict:
    """The `flexarm check --json` object."""
    from ..model import analysis

    return {
        "name": model.name,
        "source": model.spec.source,
        "spec_sha256": model.spec.sha256,
        "coordinates": model.coordinate_names,
        "pose": list(map(float, theta)),
        "parameters": dict(zip(model.parameter_names, map(float, model.parameter_values))),
        "base_parameters": [{"name": n, "expression": e, "value": float(v)} for n, e, v in
                            zip(model.base.names, model.base.expressions,
                                model.base_parameter_values)],
        "beams": analysis.beam_frequencies(model),
        "frequencies_hz": analysis.arm_frequencies(model, theta),
        "payload_dominance": analysis.payload_dominance(model, theta),
        "derivation_time_s": sum(model.timings.values()),
    }


def format_check(model, s) -> str:
    def hz(values):
        return ", ".join(f"{v:.4g}" for v in values) if values else "(none)"

    lines = [f"{model.name}: {model.nj} joints, {model.ne} elastic coordinates (n = {model.n}); "
             f"derived in {s['derivation_time_s']:.3f} s",
             f"  spec {s['source']}  sha256 {s['spec_sha256'][:16]}",
             "coordinates q:"]
    lines += [f"  {k:2d}  {name}" for k, name in enumerate(s["coordinates"])]
    lines.append("rigid-robot parameters (each link about its joint's frame; SI):")
    lines += [f"  {name:<12} {value: .6g}" for name, value in s["parameters"].items()]
    lines.append(f"base parameters ({len(s['base_parameters'])} of {len(s['parameters'])}):")
    lines += [f"  {b['value']: .6g}  = {b['expression']}" for b in s["base_parameters"]]
    if s["beams"]:
        lines.append("beam frequencies, clamped with the outboard arm lumped at the tip [Hz]:")
        for b in s["beams"]:
            lines.append(f"  {b['name']} ({b['shape']}, {b['modes']} modes; tip {b['tip_mass']:.4g} kg, "
                         f"{b['tip_inertia']:.4g} kg m^2): {hz(b['frequencies_hz'])}")
            lines.append(f"  {'':{len(b['name'])}}  exact frequency equation: {hz(b['exact_hz'])}")
    pose = ", ".join(f"{t:.4g}" for t in s["pose"])
    lines.append(f"arm natural frequencies at theta = ({pose}) rad [Hz]:")
    lines.append(f"  joints locked: {hz(s['frequencies_hz']['joints_locked'])}")
    lines.append(f"  joints free:   {hz(s['frequencies_hz']['joints_free'])}")
    pd = s["payload_dominance"]
    lines.append("payload-dominance residual ||M_tt J_t^-1 J_e - M_te|| / ||M_te||: "
                 + ("n/a (rigid arm)" if model.ne == 0 else
                    "n/a (J_theta singular at this pose)" if pd is None else f"{pd:.4g}"))
    return "\n".join(lines)
