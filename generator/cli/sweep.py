"""`flexarm sweep`: one scenario over a grid or a Monte Carlo sample.

Every argument is checked before any point runs (exit 2). Each point is isolated: one that fails
is its row (completed false, its status, the reason in `error`), never the end of the sweep.
Rows reach sweep.jsonl and sweep.csv as their points finish; sweep.json and sweep.png are
written when every point is done. Ctrl-C or SIGTERM ends the sweep and its workers at once,
keeping the finished rows (exit 130, 143), and `--resume` runs only the points still missing.
"""
from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading

from .common import EXIT_OK, UsageError, add_verbose, progress, spec_warnings

WORKERS_PER_CORE = 4    # local processes beyond this many per core only compete for the cores
                        # (and each holds its own copy of the arm's model and library)

DASK_CONNECT_TIMEOUT = 10.0    # s, to reach the scheduler of --dask before any point runs


def register(subparsers):
    sweep = subparsers.add_parser("sweep", help="one scenario over a grid or a Monte Carlo sample")
    sweep.add_argument("spec", help="the arm's YAML spec")
    sweep.add_argument("--scenario", required=True, help="the scenario's YAML file")
    sweep.add_argument("--grid", help='e.g. "mu=0,0.5,0.92,1;payload_scale=1,10" (names: mu, '
                       "payload_scale, parameter_error, gain_scale, and the spec's runtime "
                       'values: "payload.mass=2,8.66,20", payload.first_moment.x, b2.EI, ...; '
                       "these and payload_scale reuse one build)")
    sweep.add_argument("--ranges", help='Monte Carlo bounds, e.g. "payload_scale=0.5:3;mu=0.8:1" '
                       "(the same names)")
    sweep.add_argument("--samples", type=int, default=16, help="Monte Carlo sample size")
    sweep.add_argument("--seed", type=int, default=0, help="Monte Carlo seed")
    sweep.add_argument("--backend", choices=("c", "python"), default="c")
    sweep.add_argument("--workers", type=int, help="local processes (default: every core)")
    sweep.add_argument("--dask", metavar="ADDRESS", help="run on this Dask scheduler instead")
    sweep.add_argument("-o", "--output", required=True, metavar="DIR",
                       help="writes sweep.jsonl and sweep.csv (a row as each point finishes), "
                       "then sweep.json and sweep.png here")
    sweep.add_argument("--resume", action="store_true",
                       help="keep the rows of DIR/sweep.jsonl (the same sweep, run before and "
                       "stopped) and run only the points still missing")
    add_verbose(sweep)
    sweep.set_defaults(run=run)
    return sweep


def run(args) -> int:
    from ..sim import sweep as sw

    check_arguments(args)
    points = sw.parse_grid(args.grid) if args.grid else sw.parse_ranges(args.ranges, args.samples,
                                                                         args.seed)
    client = dask_client(args.dask) if args.dask else None
    try:
        return _run(args, points, client)
    except KeyboardInterrupt:      # before the sweep started: nothing written yet
        print("flexarm: interrupted", file=sys.stderr)
        return 128 + signal.SIGINT
    finally:
        if client is not None:
            client.close()


def check_arguments(args):
    """Every check that needs no file read and no point run: a UsageError (exit 2)."""
    from ..sim.sweep import MAX_POINTS, MAX_SEED, output_problem

    if bool(args.grid) == bool(args.ranges):
        raise UsageError("give exactly one of --grid and --ranges")
    if not 1 <= args.samples <= MAX_POINTS:
        raise UsageError(f"--samples {args.samples}: must be between 1 and {MAX_POINTS}")
    if not 0 <= args.seed <= MAX_SEED:
        raise UsageError(f"--seed {args.seed}: must be an integer between 0 and {MAX_SEED}")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers {args.workers}: must be >= 1")
    cores = os.cpu_count() or 1
    if args.workers is not None and args.workers > WORKERS_PER_CORE * cores:
        raise UsageError(f"--workers {args.workers}: must be at most {WORKERS_PER_CORE * cores} "
                         f"({WORKERS_PER_CORE} per core; this machine has {cores})")
    if args.dask:
        try:
            import dask.distributed  # noqa: F401
        except ImportError:
            raise UsageError('--dask needs dask.distributed, which is not installed: '
                             'pip install "dask[distributed]"') from None
    problem = output_problem(args.output)
    if problem:
        raise UsageError(problem)


def dask_client(address):
    """A Client of the scheduler at `address`, or a UsageError when it cannot be reached."""
    from dask.distributed import Client

    from ..sim.sweep import describe

    try:
        return Client(address, timeout=DASK_CONNECT_TIMEOUT, set_as_default=False)
    except Exception as exc:  # noqa: BLE001 (OSError, TimeoutError, ValueError of a bad address)
        raise UsageError(f"--dask {address}: cannot reach a Dask scheduler there "
                         f"({describe(exc)})") from None


def _run(args, points, client) -> int:
    from .. import derive, load_spec
    from ..progress import Progress
    from ..sim import sweep as sw
    from ..spec.scenario import check_against_model, load_scenario

    stages = progress(args)    # the loading stages, shown with -v
    spec = load_spec(args.spec)
    sw.check_runtime(points, spec, "grid" if args.grid else "ranges")
    spec_warnings(args, spec)
    stages.stage(f"loaded {args.spec}")
    scenario = load_scenario(args.scenario)
    stages.stage(f"loaded scenario {args.scenario}")
    model = derive(spec)
    stages.stage(f"derived {model.name}: {model.nj} joints, {model.ne} elastic coordinates")
    check_against_model(scenario, model, len(model.task.rows))
    key = sw.fingerprint(spec, scenario, points, args.backend)
    done = sw.read_done(args.output, key, points) if args.resume else {}
    if args.resume:
        print(f"flexarm: resuming {args.output}: {len(done)} of {len(points)} points already done",
              file=sys.stderr)
    meta = {"fingerprint": key, "points": len(points),
            "arguments": {"spec": args.spec, "scenario": args.scenario, "grid": args.grid,
                          "ranges": args.ranges, "samples": args.samples, "seed": args.seed,
                          "backend": args.backend}}
    try:
        log = sw.RowLog(args.output, meta, done, sw.columns_of(points))
    except OSError as exc:
        raise UsageError(f"-o {args.output}: cannot write there ({exc})") from None
    bar = Progress(True)  # the sweep's own line is always shown, timed from here
    where = "Dask at " + args.dask if args.dask else f"{args.workers or 'all'} local workers"
    with log, _Interrupts() as interrupts:
        def on_row(index, row):
            with interrupts.deferred():
                log.add(index, row)
        try:
            rows = sw.sweep(spec, scenario, points, backend=args.backend, workers=args.workers,
                            client=client, done=done, on_row=on_row,
                            progress=lambda i, n: bar.step(i, n, f"sweep point {i}/{n}"))
        except KeyboardInterrupt:
            bar.stage(f"interrupted: {log.count} of {len(points)} points done, their rows "
                      f"kept in {args.output}/{sw.JSONL} and {sw.CSV}; rerun with --resume to "
                      "run the rest")
            return 128 + interrupts.signum
    failed = sum(not r["completed"] for r in rows)
    bar.stage(f"swept {len(rows)} points on {where}"
              + (f" ({len(done)} resumed)" if done else "")
              + (f", {failed} did not complete" if failed else ""))
    sw.write_tables(rows, args.output)
    swept = list(sw.swept_dimensions(args.grid or args.ranges))
    sw.plot_sweep(rows, args.output, swept=swept, monte_carlo=bool(args.ranges))
    if args.verbose:
        bar.stage(f"wrote sweep.csv, sweep.json and sweep.png to {args.output}")
    print(format_sweep(rows))
    return EXIT_OK


class _Interrupts:
    """For the time of the sweep (in the main thread): SIGTERM ends it like Ctrl-C (a
    KeyboardInterrupt; `signum` tells which arrived), and either waits for the end of a
    `deferred()` block (the writing of a row), so that sweep.jsonl and sweep.csv get each row
    whole or not at all. The local workers set their own (sim.sweep._worker_init)."""

    def __init__(self):
        self.signum, self.previous, self.depth, self.pending = signal.SIGINT, {}, 0, False

    def _handler(self, signum, frame):
        self.signum = signum
        if self.depth:
            self.pending = True
            return
        raise KeyboardInterrupt(f"signal {signum}")

    @contextlib.contextmanager
    def deferred(self):
        self.depth += 1
        try:
            yield
        finally:
            self.depth -= 1
        if self.pending and not self.depth:
            self.pending = False
            raise KeyboardInterrupt(f"signal {self.signum}")

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self.previous[signal.SIGTERM] = signal.signal(signal.SIGTERM, self._handler)
            if signal.getsignal(signal.SIGINT) is signal.default_int_handler:   # not if ignored
                self.previous[signal.SIGINT] = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc):
        for signum, handler in self.previous.items():
            signal.signal(signum, handler)


def format_sweep(rows) -> str:
    lines = [f"{'mu':>6s} {'payload':>8s} {'param err':>9s} {'gains':>6s}  {'completed':>9s} "
             f"{'residual (mm)':>13s} {'max err (mm)':>12s} {'max defl (mm)':>13s}"]
    for r in rows:
        def mm(v):
            if v is None:
                return "n/a"
            return f"{1e3 * v:.3f}" if abs(v) < 1e3 else f"{1e3 * v:.3g}"   # not 300 digits
        lines.append(f"{r['mu']:6.3g} {r['payload_scale']:8.3g} {r['parameter_error']:9.3g} "
                     f"{r['gain_scale']:6.3g}  {str(r['completed']):>9s} "
                     f"{mm(r['residual_position_error']):>13s} {mm(r['max_tracking_position_error']):>12s} "
                     f"{mm(r['max_tip_deflection']):>13s}")
    failures = [(i, r["error"]) for i, r in enumerate(rows) if r.get("error")]
    if failures:
        lines.append("did not complete:")
        lines += [f"  point {i}: {error}" for i, error in failures]
    return "\n".join(lines)
