"""The `flexarm` command line: one function per subcommand, `main(argv=None) -> int`.

Exit codes: 0 success, 1 a failure flexarm detected (FlexarmError), 2 bad input (a spec error or
a usage error). A user's mistake never shows a traceback.
"""
from __future__ import annotations

import argparse
import json
import math
import sys

from . import __version__
from .errors import FlexarmError, SpecError

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2


class UsageError(FlexarmError):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse would sys.exit(2); raise so main() returns instead
        if "expected one argument" in message and "--pose" in message:
            message += " (a pose that starts with '-' needs '=': --pose=-pi/8,pi/4,0)"
        raise UsageError(f"{self.prog}: {message}")


def _build_parser():
    parser = _Parser(prog="flexarm", description="Symbolic models and controllers of planar "
                     "flexible-link arms (Christoforou & Damaren 2000).")
    parser.add_argument("--version", action="version", version=f"flexarm {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    check = sub.add_parser("check", help="validate a spec and summarise the arm")
    check.add_argument("spec", help="the arm's YAML spec")
    check.add_argument("--json", action="store_true", help="print one JSON object")
    check.add_argument("--pose", help="joint angles t1,t2,... in rad (numbers, pi, + - * /); "
                       "default 0 for the first joint and pi/4 for the others (the straight arm "
                       "is kinematically singular)")
    check.set_defaults(run=cmd_check)

    generate = sub.add_parser("generate", help="emit C99, C++ and Python for an arm")
    generate.add_argument("spec", help="the arm's YAML spec")
    generate.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                          help="output directory (replaced atomically, only once complete)")
    generate.add_argument("--real", choices=("double", "float"), default="double",
                          help="floating type of the emitted C (float for single-precision FPUs)")
    generate.add_argument("-v", "--verbose", action="store_true", help="show each stage")
    generate.set_defaults(run=cmd_generate)

    simulate = sub.add_parser("simulate", help="run a scenario in closed loop over the emitted code")
    simulate.add_argument("spec", help="the arm's YAML spec")
    simulate.add_argument("--scenario", required=True, help="the scenario's YAML file")
    simulate.add_argument("--backend", choices=("c", "python"), default="c",
                          help="the emitted C (compiled on the fly, cached) or the emitted Python")
    simulate.add_argument("--mu", type=float, help="override the scenario's mu")
    simulate.add_argument("--duration", type=float, help="override the scenario's duration (s)")
    simulate.add_argument("--json", metavar="OUT.json", help="write the metrics as JSON")
    simulate.add_argument("--plots", metavar="DIR", help="write the figures (PNG) into DIR")
    simulate.set_defaults(run=cmd_simulate)

    sweep = sub.add_parser("sweep", help="one scenario over a grid or a Monte Carlo sample")
    sweep.add_argument("spec", help="the arm's YAML spec")
    sweep.add_argument("--scenario", required=True, help="the scenario's YAML file")
    sweep.add_argument("--grid", help='e.g. "mu=0,0.5,0.92,1;payload_scale=1,10" (names: mu, '
                       "payload_scale, parameter_error, gain_scale)")
    sweep.add_argument("--ranges", help='Monte Carlo bounds, e.g. "payload_scale=0.5:3;mu=0.8:1"')
    sweep.add_argument("--samples", type=int, default=16, help="Monte Carlo sample size")
    sweep.add_argument("--seed", type=int, default=0, help="Monte Carlo seed")
    sweep.add_argument("--backend", choices=("c", "python"), default="c")
    sweep.add_argument("--workers", type=int, help="local processes (default: every core)")
    sweep.add_argument("--dask", metavar="ADDRESS", help="run on this Dask scheduler instead")
    sweep.add_argument("-o", "--output", required=True, metavar="DIR",
                       help="writes sweep.csv, sweep.json and sweep.png here")
    sweep.set_defaults(run=cmd_sweep)

    verify = sub.add_parser("verify", help="emit, compile and check one arm end to end")
    verify.add_argument("spec", help="the arm's YAML spec")
    verify.add_argument("--pose", required=True, help="joint angles t1,t2,... (rad) of the "
                        "passivity analysis; write --pose=-pi/8,... for a leading minus")
    verify.add_argument("--json", action="store_true", help="print the report as one JSON object")
    verify.set_defaults(run=cmd_verify)

    schema = sub.add_parser("schema", help="print the JSON Schema of the spec language")
    schema.set_defaults(run=cmd_schema)
    return parser


def main(argv=None) -> int:
    try:
        args = _build_parser().parse_args(argv)
        return args.run(args)
    except SpecError as exc:
        print(exc, file=sys.stderr)
        return EXIT_BAD_INPUT
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return EXIT_BAD_INPUT
    except FlexarmError as exc:
        print(f"flexarm: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except OSError as exc:   # an output path that cannot be written, a missing compiler, ...
        print(f"flexarm: {exc}", file=sys.stderr)
        return EXIT_FAILURE


# -- check ------------------------------------------------------------------------------------

def cmd_check(args) -> int:
    from . import derive, load_spec

    spec = load_spec(args.spec)
    model = derive(spec)
    theta = parse_pose(args.pose, model.nj, model.joint_names)
    summary = check_summary(model, theta)
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        print(format_check(model, summary))
    return EXIT_OK


def check_summary(model, theta) -> dict:
    """The `flexarm check --json` object."""
    from .model import analysis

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


def parse_angle(text: str) -> float:
    """A number or a small arithmetic expression of numbers and pi, e.g. 7*pi/16."""
    from .spec.expressions import number_expression

    value = number_expression(text)
    if value is None:
        raise UsageError(f"--pose: cannot read {text!r} as an angle (numbers, pi, + - * /)")
    return value


def parse_pose(text, nj, joint_names):
    import numpy as np

    if text is None:
        return np.array([0.0] + [math.pi / 4] * (nj - 1))
    parts = [p for p in text.split(",")]
    if len(parts) != nj:
        raise UsageError(f"--pose: expected {nj} angles ({', '.join(joint_names)}), got {len(parts)}")
    return np.array([parse_angle(p) for p in parts])


# -- generate ---------------------------------------------------------------------------------

def cmd_generate(args) -> int:
    from . import derive, load_spec
    from .emit import emit
    from .lower import lower
    from .progress import Progress

    progress = Progress(args.verbose)
    spec = load_spec(args.spec)
    progress.stage(f"loaded {args.spec}")
    model = derive(spec)
    progress.stage(f"derived {model.name}: {model.nj} joints, {model.ne} elastic coordinates")
    kernels = lower(model, progress=lambda i, n, what: progress.step(i, n, f"lowering {what}"))
    progress.stage(f"lowered {len(kernels.kernels)} kernels, "
                   f"{sum(k.n_operations for k in kernels.kernels)} operations")
    files = emit(kernels, args.output, real=args.real)
    progress.stage(f"wrote {len(files)} files to {args.output}")
    return EXIT_OK


# -- simulate ---------------------------------------------------------------------------------

def cmd_simulate(args) -> int:
    from . import derive, load_spec
    from .progress import Progress
    from .sim.run import metrics, simulate
    from .spec.scenario import load_scenario

    progress = Progress(True)
    spec = load_spec(args.spec)
    scenario = load_scenario(args.scenario)
    if args.duration is not None and not args.duration > 0:
        raise UsageError("--duration must be > 0")
    model = derive(spec)
    progress.stage(f"derived {model.name}")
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
    if args.plots:
        from .sim.plots import write_plots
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


# -- sweep ------------------------------------------------------------------------------------

def cmd_sweep(args) -> int:
    from . import derive, load_spec
    from .lower.task import task_rows
    from .progress import Progress
    from .sim import sweep as sw
    from .spec.scenario import check_against_model, load_scenario

    if bool(args.grid) == bool(args.ranges):
        raise UsageError("give exactly one of --grid and --ranges")
    if args.samples < 1:
        raise UsageError("--samples must be >= 1")
    spec = load_spec(args.spec)
    scenario = load_scenario(args.scenario)
    model = derive(spec)
    check_against_model(scenario, model, len(task_rows(model.nj)))
    points = sw.parse_grid(args.grid) if args.grid else sw.parse_ranges(args.ranges, args.samples,
                                                                         args.seed)
    progress = Progress(True)
    where = f"Dask at {args.dask}" if args.dask else f"{args.workers or 'all'} local workers"
    rows = sw.sweep(spec, scenario, points, backend=args.backend, workers=args.workers,
                    dask_address=args.dask,
                    progress=lambda i, n: progress.step(i, n, f"sweep point {i}/{n}"))
    progress.stage(f"swept {len(rows)} points on {where}")
    sw.write_tables(rows, args.output)
    sw.plot_sweep(rows, args.output)
    print(format_sweep(rows))
    return EXIT_OK


def format_sweep(rows) -> str:
    lines = [f"{'mu':>6s} {'payload':>8s} {'param err':>9s} {'gains':>6s}  {'completed':>9s} "
             f"{'residual (mm)':>13s} {'max err (mm)':>12s} {'max defl (mm)':>13s}"]
    for r in rows:
        def mm(v):
            return f"{1e3 * v:.3f}" if v is not None else "n/a"
        lines.append(f"{r['mu']:6.3g} {r['payload_scale']:8.3g} {r['parameter_error']:9.3g} "
                     f"{r['gain_scale']:6.3g}  {str(r['completed']):>9s} "
                     f"{mm(r['residual_position_error']):>13s} {mm(r['max_tracking_position_error']):>12s} "
                     f"{mm(r['max_tip_deflection']):>13s}")
    return "\n".join(lines)


# -- verify -----------------------------------------------------------------------------------

def cmd_verify(args) -> int:
    from . import load_spec
    from .verify.checks import verify

    spec = load_spec(args.spec)
    theta = parse_pose(args.pose, len(spec.joints), [j.name for j in spec.joints])
    report = verify(spec, theta)
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(format_verify(report))
    return EXIT_OK if report["passed"] else EXIT_FAILURE


def format_verify(r) -> str:
    def mark(ok):
        return "pass" if ok else "FAIL"
    c, m, e, s = r["codegen"], r["mass_matrix"], r["energy_balance"], r["storage_identity"]
    lines = [f"{r['name']} at theta = ({', '.join(f'{t:.4g}' for t in r['pose'])}) rad",
             f"  [{mark(c['passed'])}] emitted C vs Python {c['worst']['c_vs_python']:.1e}, "
             f"vs the reference model {c['worst']['c_vs_reference']:.1e} ({c['states']} states)",
             f"  [{mark(m['passed'])}] M positive definite (min eigenvalue {m['min_eigenvalue']:.3g}), "
             f"Mdot - 2C skew ({m['skew_error']:.1e})",
             f"  [{mark(e['passed'])}] energy balance of tau -> thetadot: {e['worst_relative_error']:.1e} "
             f"({e['runs']} random input runs)"]
    if s.get("available"):
        lines.append(f"  [{mark(s['passed'])}] Theorem 1 storage identity (eqs. 17-19) on the "
                     f"payload-dominated model: {s['worst_relative_error']:.1e}")
    else:
        lines.append(f"  [n/a ] Theorem 1 storage identity: {s['reason']}")
    p = r["passivity_deficit"]
    lines.append("  passivity deficit of tauhat -> rhodot_mu (0: passive; min eig(G + G^H) / peak |G|):")
    lines.append("    payload x " + "".join(f"{'mu = ' + format(mu, 'g'):>13s}" for mu in p["mu"]))
    for scale, row in zip(p["payload_scale"], p["deficit"]):
        lines.append(f"    {scale:9g} " + "".join(f"{v:13.3e}" for v in row))
    lines.append("verified" if r["passed"] else "VERIFICATION FAILED")
    return "\n".join(lines)


# -- schema -----------------------------------------------------------------------------------

def cmd_schema(args) -> int:
    from .spec import json_schema_text

    sys.stdout.write(json_schema_text())
    return EXIT_OK
