"""`flexarm simulate`: run a scenario in closed loop over the emitted code."""
from __future__ import annotations

import json
import math
import sys

from ..errors import FlexarmError
from .common import (EXIT_OK, UsageError, add_verbose, basis_warnings, check_output_file,
                     check_output_folder, spec_warnings)

EXIT_INTERRUPTED = 130
MAX_MU = 10.0               # as sweep's mu: far beyond the tip (mu = 1) the output means nothing      # 128 + SIGINT, as a shell reports a command stopped by Ctrl-C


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


def _check_numbers(args):
    from ..spec.scenario import MAX_MU
    if args.mu is not None and not (math.isfinite(args.mu) and abs(args.mu) <= MAX_MU):
        raise UsageError(f"flexarm simulate: --mu must be a number in [-{MAX_MU:g}, {MAX_MU:g}] "
                         f"(the paper's is 0.92; 0 is the joint output, 1 the tip), not {args.mu}")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise UsageError(f"flexarm simulate: --duration must be a finite number of seconds > 0, "
                         f"not {args.duration}")


def run(args) -> int:
    _check_numbers(args)
    check_output_file(args.json, "--json", inputs=[args.spec, args.scenario])
    check_output_folder(args.plots, "--plots")
    try:
        return _run(args)
    except KeyboardInterrupt:   # Ctrl-C outside the run (loading, compiling) or while reporting it
        print("flexarm: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def _run(args) -> int:
    from .. import derive, load_spec
    from ..progress import Progress
    from ..sim.run import Interrupted, RunRefused, simulate
    from ..spec.scenario import check_against_model, load_scenario

    # simulate always shows its derived/simulated/wrote stage lines; -v adds the loading stages
    progress = Progress(True)
    spec = load_spec(args.spec)
    if args.verbose:
        progress.stage(f"loaded {args.spec}")
    spec_warnings(args, spec)
    scenario = load_scenario(args.scenario)
    if args.verbose:
        progress.stage(f"loaded scenario {args.scenario}")
    model = derive(spec)
    progress.stage(f"derived {model.name}" + (f": {model.nj} joints, {model.ne} elastic "
                                              "coordinates" if args.verbose else ""))
    check_against_model(scenario, model, len(model.task.rows))   # before its poses are used
    basis_warnings(args, model, scenario.trajectory, scenario.sample_rate)
    _step_warning(model, scenario)
    _time_warning(args, model, scenario)
    progress.step(0, 1, f"simulating {scenario.name} ({args.backend})")
    try:
        run = simulate(model, scenario, backend=args.backend, mu=args.mu, duration=args.duration)
    except RunRefused as exc:
        raise UsageError(f"flexarm simulate: {exc}") from None
    except Interrupted as exc:
        progress.step(1, 1, "")
        return _report(args, exc.run, progress)
    progress.step(1, 1, "")
    return _report(args, run, progress)


def _step_warning(model, scenario):
    """One line on stderr when the plant step does not resolve the arm's fastest mode at the
    start pose with the project's 10 steps per period (a warning: the verdict is `outside the
    model` only past RK4's stability bound)."""
    from ..sim.verdict import resolution_warning

    if len(scenario.trajectory.start) != model.nj:
        return                  # the run refuses the scenario, with its line
    line = resolution_warning(model, scenario)
    if line:
        print(f"flexarm: {line}", file=sys.stderr)


def _time_warning(args, model, scenario):
    """One line on stderr, before the run, when it is predicted to take more than an hour (a
    warning, and the run goes on: as sim.setup's step bound, which refuses only what could never
    finish, the choice of a long run is the user's, and Ctrl-C stops it keeping what ran)."""
    from ..sim.run import LONG_RUN_S, predict_wall_time

    prediction = predict_wall_time(model, scenario, args.backend, mu=args.mu,
                                   duration=args.duration)
    if prediction is not None and prediction.seconds > LONG_RUN_S:
        print(f"flexarm: warning: {prediction.words()}", file=sys.stderr)


def _report(args, run, progress=None) -> int:
    """The stage line, the JSON, the figures and the summary of `run` (complete, stopped early
    or interrupted), and the exit code."""
    from ..progress import Progress
    from ..sim.run import metrics

    progress = progress or Progress(True)
    result = metrics(run)
    speed = result["realtime_factor"]
    progress.stage(f"simulated {result['steps']} samples ({args.backend}"
                   + (f", {_speed(speed)}x real time" if speed is not None else "") + ")")
    if args.json:
        from ..outputs import write_output_file  # the whole file or the old one, never a part
        write_output_file(args.json, (json.dumps(result, indent=2, sort_keys=True) + "\n").encode(),
                          "--json")
        if args.verbose or run.interrupted:
            progress.stage(f"wrote the metrics to {args.json}")
    if args.plots:
        if run.interrupted:
            progress.stage(f"no figures written to {args.plots}: the run was interrupted")
        elif result["steps"] < 2:
            progress.stage(f"no figures written to {args.plots}: the run logged "
                           f"{result['steps']} sample{'s' * (result['steps'] != 1)}, a figure "
                           "needs 2")
        else:
            from ..sim.plots import write_plots
            paths = write_plots(run, args.plots)
            progress.stage(f"wrote {len(paths)} figures to {args.plots}")
    print(format_summary(result))
    verdict = run.verdict
    if run.interrupted:
        print(f"flexarm: interrupted at sample {result['steps']} of {result['steps_planned']}",
              file=sys.stderr)
        return EXIT_INTERRUPTED
    if verdict.exit_code == EXIT_OK:
        return EXIT_OK
    if verdict.kind == "stopped":
        raise FlexarmError(f"the run stopped at sample {result['steps']} of "
                           f"{result['steps_planned']}: {result['status_text']} "
                           f"(status {run.status})")
    raise FlexarmError(verdict.line())


def _speed(factor) -> str:
    return f"{factor:.0f}" if factor >= 10 else f"{factor:.2g}"


def format_summary(r) -> str:
    from ..sim.verdict import task_units
    rows = r.get("task_rows", [0, 1, 2])      # only the task coordinates the arm controls
    units = task_units(r.get("planar", True))
    heads = [f"{units[i][0]} ({units[i][1]})" for i in rows]
    widths = [max(8, len(h)) for h in heads]

    def mm(v):
        if v is None:
            return "n/a"
        return " ".join(f"{'n/a':>{w}s}" if v[i] is None else f"{units[i][2] * v[i]:{w}.3f}"
                        for i, w in zip(rows, widths))

    def number(v, form):
        return "n/a" if v is None else format(v, form)

    mu = "n/a" if r["mu"] is None else f"{r['mu']:g}"
    speed = r["realtime_factor"]
    lines = [f"{r['scenario']} ({r['backend']}, mu = {mu}): {r['steps']} samples, "
             f"{r['wall_time_s']:.3f} s wall"
             + (f", {_speed(speed)}x real time" if speed is not None else ""),
             f"  {'':34s} " + " ".join(f"{h:>{w}s}" for h, w in zip(heads, widths)),
             f"  {'max tracking error':34s} {mm(r['max_tracking_error'])}",
             f"  {'final tracking error':34s} {mm(r['final_tracking_error'])}",
             f"  {'residual error 1 s after motion':34s} {mm(r['residual_error_after_motion'])}"]
    deflection = ", ".join(f"{k} " + ("n/a" if v is None else f"{1e3 * v:.2f} mm")
                           for k, v in r["max_tip_deflection"].items())
    lines.append(f"  max tip deflection: {deflection or 'n/a (rigid arm)'}")
    if r.get("shaper"):
        sh = r["shaper"]
        lines.append(f"  input shaper: {sh['kind']}, {sh['impulses']} impulses: every move ends "
                     f"{sh['extra_move_time_s']:.3f} s later (the residual error is taken after it)")
    torque = r["max_torque"]
    lines.append("  max torque: " + ("n/a" if torque is None else
                                     ", ".join(number(v, ".3f") for v in torque) + " N m"))
    if "cycle_rms_position_error" in r:
        lines.append("  RMS position error per cycle (mm): "
                     + (", ".join(number(None if v is None else 1e3 * v, ".2f")
                                  for v in r["cycle_rms_position_error"]) or "n/a"))
    for k, phase in enumerate(r.get("phases", ())):
        mass = phase["payload_mass_kg"]
        lines.append(
            f"  phase {k + 1} ({phase['start_s']:g} to {phase['end_s']:g} s, "
            + (f"payload {mass:g} kg, " if mass is not None else "")
            + f"{'told' if phase['controller_told'] else 'not told'}, mu {phase['mu']:g}): "
            f"tip position error RMS {number(_mm(phase['rms_position_error_m']), '.3f')} mm, "
            f"largest {number(_mm(phase['max_position_error_m']), '.3f')} mm")
    lines.append(f"  status: {_status_words(r)}")
    if "verdict" in r:
        lines.append(f"verdict: {_verdict_line(r)}")
    return "\n".join(lines)


def _mm(metres):
    return None if metres is None else 1e3 * metres


def _status_words(r) -> str:
    """How the run ended (what ran, with its status code), from the metrics."""
    n, planned, status = r["steps"], r["steps_planned"], r["status"]
    where = f"at sample {n} of {planned} (t = {r['simulated_time_s']:.3f} s)"
    if r.get("interrupted"):
        return f"interrupted {where}"
    if status == 0:
        return f"completed (status 0), {n} samples" if n else "completed (status 0) with no samples"
    return f"stopped {where}: {r['status_text']} (status {status})"


def _verdict_line(r) -> str:
    """`<kind> at sample k (t = ... s): <reason>` (no sample: `<kind>: <reason>`)."""
    k = r.get("verdict_sample")
    if k is None:
        return f"{r['verdict']}: {r['verdict_reason']}"
    dt = r["simulated_time_s"] / r["steps"] if r["steps"] else 0.0
    return f"{r['verdict']} at sample {k} (t = {k * dt:.3f} s): {r['verdict_reason']}"
