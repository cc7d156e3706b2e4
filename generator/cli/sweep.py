"""`flexarm sweep`: one scenario over a grid or a Monte Carlo sample."""
from __future__ import annotations

from . import EXIT_OK
from .common import UsageError, add_verbose, progress


def register(subparsers):
    sweep = subparsers.add_parser("sweep", help="one scenario over a grid or a Monte Carlo sample")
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
    add_verbose(sweep)
    sweep.set_defaults(run=run)
    return sweep


def run(args) -> int:
    from .. import derive, load_spec
    from ..progress import Progress
    from ..sim import sweep as sw
    from ..spec.scenario import check_against_model, load_scenario

    if bool(args.grid) == bool(args.ranges):
        raise UsageError("give exactly one of --grid and --ranges")
    if args.samples < 1:
        raise UsageError("--samples must be >= 1")
    stages = progress(args)    # the loading stages, shown with -v
    spec = load_spec(args.spec)
    stages.stage(f"loaded {args.spec}")
    scenario = load_scenario(args.scenario)
    stages.stage(f"loaded scenario {args.scenario}")
    model = derive(spec)
    stages.stage(f"derived {model.name}: {model.nj} joints, {model.ne} elastic coordinates")
    check_against_model(scenario, model, len(model.task.rows))
    points = sw.parse_grid(args.grid) if args.grid else sw.parse_ranges(args.ranges, args.samples,
                                                                         args.seed)
    bar = Progress(True)  # the sweep's own line is always shown, timed from here
    where = f"Dask at {args.dask}" if args.dask else f"{args.workers or 'all'} local workers"
    rows = sw.sweep(spec, scenario, points, backend=args.backend, workers=args.workers,
                    dask_address=args.dask,
                    progress=lambda i, n: bar.step(i, n, f"sweep point {i}/{n}"))
    bar.stage(f"swept {len(rows)} points on {where}")
    sw.write_tables(rows, args.output)
    sw.plot_sweep(rows, args.output)
    if args.verbose:
        bar.stage(f"wrote sweep.csv, sweep.json and sweep.png to {args.output}")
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
