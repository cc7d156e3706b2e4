"""`flexarm simulate`: run a scenario in closed loop over the emitted code."""
from __future__ import annotations

import json

from ..errors import FlexarmError
from . import EXIT_OK
from .common import UsageError, add_verbose


def register(subparsers):
    simulate = subparsers.add_parser("simulate",
                                     help="run a scenario in closed loop over the emitted code")
    simulate.add_argument("spec", help="the arm's YAML spec")
    simulate.add_argument("--scenario", required=True, help="the scenario's YAML file")
    simulate.add_argument("--backend", choices=("c", "python"), default="c",
                          help="the emitted C (compiled on the fly, cached) or the emitted Python")
    simulate.add_argument("--mu", type=float, help="override the scenario's mu")
    simulate.add_argument("--duration", type=float, help="override the scenario's duration (s)")
    simulate.add_argument("--json", metavar="OUT.json", help="write the metrics as JSON")
    simulate.add_argument("--plots", metavar="DIR", help="write the figures (PNG) into DIR")
    add_verbose(simulate)
    simulate.set_defaults(run=run)
    return simulate


def run(args) -> int:
    from .. import derive, load_spec
    from ..progress import Progress
    from ..sim.run import metrics, simulate
    from ..spec.scenario import load_scenario

    # simulate always shows its derived/simulated/wrote stage lines; -v adds the loading stages
    progress = Progress(True)
    spec = load_spec(args.spec)
    if args.verbose:
        progress.stage(f"loaded {args.spec}")
    scenario = load_scenario(args.scenario)
    if args.verbose:
        progress.stage(f"loaded scenario {args.scenario}")
    if args.duration is not None and not args.duration > 0:
        raise UsageError("--duration must be > 0")
    model = derive(spec)
    progress.stage(f"derived {model.name}" + (f": {model.nj} joints, {model.ne} elastic "
                                              "coordinates" if args.verbose else ""))
    progress.step(0, 1, f"simulating {scenario.name} ({args.backend})")
    run = simulate(model, scenario, backend=args.backend, mu=args.mu, duration=args.duration)
    progress.step(1, 1, "")
    result = metrics(run)
    progress.stage(f"simulated {result['steps']} samples ({args.backend}, "
                   f"{result['realtime_factor']:.0f}x real time)")
    if args.json:
        from pathlib import Path
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")
        if args.verbose:
            progress.stage(f"wrote the metrics to {args.json}")
    if args.plots:
        from ..sim.plots import write_plots
        paths = write_plots(run, args.plots)
        progress.stage(f"wrote {len(paths)} figures to {args.plots}")
    print(format_summary(result))
    if run.status != 0:
        raise FlexarmError(f"the run stopped at sample {result['steps']} with status {run.status}")
    return EXIT_OK


def format_summary(r) -> str:
    def mm(v):
        return "n/a" if v is None else f"{1e3 * v[0]:8.3f} {1e3 * v[1]:8.3f} {1e3 * v[2]:8.3f}"
    lines = [f"{r['scenario']} ({r['backend']}, mu = {r['mu']:g}): {r['steps']} samples, "
             f"{r['wall_time_s']:.3f} s wall, {r['realtime_factor']:.0f}x real time",
             f"  {'':34s} {'x (mm)':>8s} {'y (mm)':>8s} {'phi (mrad)':>10s}",
             f"  {'max tracking error':34s} {mm(r['max_tracking_error'])}",
             f"  {'final tracking error':34s} {mm(r['final_tracking_error'])}",
             f"  {'residual error 1 s after motion':34s} {mm(r['residual_error_after_motion'])}"]
    deflection = ", ".join(f"{k} {1e3 * v:.2f} mm" for k, v in r["max_tip_deflection"].items())
    lines.append(f"  max tip deflection: {deflection or 'n/a (rigid arm)'}")
    lines.append("  max torque: " + ", ".join(f"{v:.3f}" for v in r["max_torque"]) + " N m")
    if "cycle_rms_position_error" in r:
        lines.append("  RMS position error per cycle (mm): "
                     + ", ".join(f"{1e3 * v:.2f}" for v in r["cycle_rms_position_error"]))
    return "\n".join(lines)
