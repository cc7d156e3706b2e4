"""`flexarm identify`: estimate an arm's runtime mass properties and its base parameters from a
log of joint angles, rates and torques (the algorithm: flexarm.identify)."""
from __future__ import annotations

import json
import math

from .common import EXIT_OK, UsageError, add_verbose, check_output_file, load_model, progress, warn


def register(subparsers):
    identify = subparsers.add_parser(
        "identify", help="estimate the runtime mass properties and base parameters from a log")
    identify.add_argument("spec", help="the arm's YAML spec")
    identify.add_argument("log", help="the log: CSV with t, theta_<joint>, thetadot_<joint>, "
                          "tau_<joint> for every joint")
    identify.add_argument("--window", type=float, metavar="SECONDS",
                          help="length of the Savitzky-Golay filter (default 0.05 s, at least "
                          "7 samples)")
    identify.add_argument("--confidence", type=float, default=0.95, metavar="LEVEL",
                          help="level of the confidence intervals (default 0.95)")
    identify.add_argument("--estimate", metavar="KEY[,KEY...]",
                          help="the runtime values to estimate, by key (payload: all of its; "
                          "default: every one that enters the rigid model); the others stay at "
                          "the spec's values")
    identify.add_argument("--torque", choices=("held", "sampled"), default="held",
                          help="held: each logged torque is applied until the next sample (a "
                          "digital controller's command, the default); sampled: measured at "
                          "the sample instant")
    identify.add_argument("--no-base", action="store_true",
                          help="do not identify the base parameters (the runtime values alone)")
    identify.add_argument("--json", metavar="OUT.json", help="write the result as JSON")
    add_verbose(identify)
    identify.set_defaults(run=run)
    return identify


def run(args) -> int:
    from ..outputs import write_output_file
    from ..identify import ArgumentError, identify

    if not (math.isfinite(args.confidence) and 0 < args.confidence < 1):
        raise UsageError(f"--confidence: need a level between 0 and 1 (e.g. 0.95), got "
                         f"{args.confidence}")
    if args.window is not None and not (math.isfinite(args.window) and args.window > 0):
        raise UsageError(f"--window: need a length in seconds > 0, got {args.window}")
    estimate = None if args.estimate is None else [k.strip() for k in args.estimate.split(",")
                                                   if k.strip()]
    check_output_file(args.json, "--json", inputs=[args.spec, args.log])
    stages = progress(args)
    model = load_model(args, stages)
    if model.ne:
        warn(args, [f"{args.log}: warning: {model.name} has {model.ne} elastic coordinates: the "
                    "rigid model leaves their coupling out, and the estimates carry its bias, which "
                    "the intervals do not count (docs/commands/identify.md, \"The model\")"])
    try:
        result = identify(model, args.log, window_s=args.window, confidence=args.confidence,
                          estimate=estimate, base=not args.no_base, torque=args.torque)
    except ArgumentError as exc:
        where = f"--{exc.option}" if exc.option else "flexarm identify"
        raise UsageError(f"{where}: {exc}") from None
    stages.stage(f"identified from {len(result.log.t)} samples")
    print(format_identify(result))
    if args.json:
        write_output_file(args.json, (json.dumps(result.to_json(), indent=2) + "\n").encode(),
                          "--json")
        stages.stage(f"wrote {args.json}")
    return EXIT_OK


def _table(fit, confidence) -> list:
    level = f"+-{confidence * 100:g}%"
    width = max(len("value"), *(len(v.name) for v in fit.values))
    lines = [f"  {'value':<{width}} {'estimate':>12} {level:>10}  {'unit':<7} {'spec':>11}"]
    for v in fit.values:
        written = f"  = {v.expression}" if v.expression and v.expression != v.name else ""
        lines.append(f"  {v.name:<{width}} {v.estimate:12.6g} {v.half_width:10.3g}  {v.unit:<7} "
                     f"{v.spec:11.6g}{written}")
    rms = ", ".join(f"{j} {r:.3g}" for j, r in fit.residual_rms.items())
    lines.append(f"  {fit.equations} equations, {fit.dof} degrees of freedom, condition "
                 f"{fit.condition:.3g}; residual RMS torque [N m]: {rms}")
    return lines


def format_identify(result) -> str:
    log, model = result.log, result.model
    lines = [f"{model.name}: identified from {log.source}: {len(log.t)} samples at "
             f"{1 / log.dt:.6g} Hz ({log.t[0]:.6g} to {log.t[-1]:.6g} s)",
             f"filter: {result.filter.describe()}",
             "model: the rigid robot's regressor (emitted rigid_regressor)"
             + (f"; {model.name}'s {model.ne} elastic coordinates are not modelled" if model.ne
                else "")]
    if result.runtime is not None:
        lines.append(f"runtime values ({result.confidence * 100:g}% confidence):")
        lines += _table(result.runtime, result.confidence)
    for key, reason in result.held:
        lines.append(f"  held at the spec's value: {key} ({reason})")
    if result.base is not None:
        lines.append(f"base parameters ({result.confidence * 100:g}% confidence):")
        lines += _table(result.base, result.confidence)
    return "\n".join(lines)
