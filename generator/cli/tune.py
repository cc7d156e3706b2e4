"""`flexarm tune`: choose mu and the gains of an arm's controller from its model, certify them,
and write them as a scenario that `flexarm simulate` runs as it is."""
from __future__ import annotations

import json
import math
import sys

from .common import (EXIT_OK, UsageError, add_region_flags, add_verbose, basis_warnings,
                     check_output_files, parse_margin, progress, spec_warnings, warn)


def register(subparsers):
    tune = subparsers.add_parser("tune", help="choose and certify mu and the gains of an arm's "
                                 "controller, written as a scenario")
    tune.add_argument("spec", help="the arm's YAML spec")
    tune.add_argument("--sample-rate", type=float, metavar="HZ",
                      help="controller rate (default: the --scenario's, else 200 Hz)")
    tune.add_argument("--law", choices=("fixed", "adaptive", "lqg", "auto"),
                      help="fixed: the paper's fixed-gain law (eqs. 27 + 20); adaptive: its "
                      "adaptive one (eqs. 44-49); lqg: elastic-state feedback; auto: every law, "
                      "unshaped and with an EI shaper, each certified and simulated, the one that "
                      "settles soonest within the torque limits kept (default: --mode's)")
    tune.add_argument("--mode", choices=("fixed", "adaptive"), default="fixed",
                      help="the older spelling of --law fixed | adaptive (default fixed)")
    tune.add_argument("--workers", type=int, metavar="N",
                      help="--law auto: candidates run on N local processes (default: every core)")
    tune.add_argument("--dask", metavar="ADDRESS",
                      help="--law auto: run the candidates on this Dask scheduler instead")
    tune.add_argument("--payload-range", default="0.5:2", metavar="LO:HI",
                      help="payload masses (and moments) the gains must hold, as multiples of the "
                      "spec's (default 0.5:2)")
    tune.add_argument("--scenario", metavar="S.yaml",
                      help="keep this scenario's trajectory, sensing and duration (default: the "
                      "paper's motion, generalised to the arm)")
    add_region_flags(tune)
    tune.add_argument("--shaper", choices=("none", "zv", "zvd", "ei"), default="none",
                      help="design an input shaper of this kind for the certified loop's ringing "
                      "modes over the region and write it into the scenario (default none)")
    tune.add_argument("-o", "--output", metavar="SCENARIO.yaml", help="write the tuned scenario")
    tune.add_argument("--json", metavar="OUT.json", help="write the gains and the certificate as JSON")
    add_verbose(tune)
    tune.set_defaults(run=run)
    return tune


def parse_payload_range(text: str) -> tuple:
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise UsageError(f"--payload-range: expected LO:HI (two numbers), got {text!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi <= 1e3):
        raise UsageError(f"--payload-range: need 0 < LO <= HI <= 1000, got {text!r}")
    return lo, hi


def run(args) -> int:
    from .. import derive, load_spec
    from ..errors import FlexarmError
    from ..outputs import write_output_file
    from ..spec.scenario import check_against_model, load_scenario
    from ..tuning.report import passivity_report, scenario_text, settle_warning, tune_report
    from ..tuning.motion import default_trajectory
    from ..tuning.synthesis import NoCertifiedGains, tune

    payload_range = parse_payload_range(args.payload_range)
    margin = parse_margin(args.margin)
    law = args.law or args.mode
    if law != "auto" and (args.workers is not None or args.dask):
        raise UsageError("--workers and --dask run the candidates of --law auto")
    if law == "auto" and args.shaper != "none":
        raise UsageError("--shaper: --law auto tries every law unshaped and with an EI shaper itself")
    if args.workers is not None and args.workers < 1:
        raise UsageError(f"--workers: {args.workers}: must be >= 1")
    if args.sample_rate is not None and not (math.isfinite(args.sample_rate) and 0.1 <= args.sample_rate <= 1e5):
        raise UsageError(f"--sample-rate: need a rate in 0.1 .. 100000 Hz, got {args.sample_rate}")
    check_output_files({"-o": args.output, "--json": args.json}, inputs=[args.spec, args.scenario])
    stages = progress(args)
    spec = load_spec(args.spec)
    stages.stage(f"loaded {args.spec}")
    spec_warnings(args, spec)
    base = load_scenario(args.scenario) if args.scenario else None
    model = derive(spec)
    stages.stage(f"derived {model.name}")
    if base is not None:
        check_against_model(base, model, len(model.task.rows))
    rate = args.sample_rate or (base.sample_rate if base is not None else 200.0)
    if base is not None and base.sensing.model == "realistic" and not base.sensing.rate_cutoff_hz < rate / 2:
        raise UsageError(f"--sample-rate {rate:g}: the scenario's rate filters ({base.sensing.rate_cutoff_hz:g} "
                         f"Hz) must stay below half the sample rate")
    # the basis at the poses the gains are certified over: the scenario's motion, or the default
    basis_warnings(args, model, base.trajectory if base is not None else default_trajectory(model),
                   rate)
    if law == "auto":
        return _run_auto(args, spec, model, rate, payload_range, base, margin, stages)
    trajectory = base.trajectory if base is not None else None
    sensing = base.sensing if base is not None else None
    try:
        if law == "lqg":
            from ..tuning.lqg_synthesis import tune_lqg
            tuned = tune_lqg(spec, model, rate, payload_range, trajectory, stages.stage, sensing,
                             args.region, margin, args.shaper)
        else:
            tuned = tune(spec, model, rate, law, payload_range, trajectory=trajectory,
                         progress=stages.stage, sensing=sensing, region=args.region,
                         margin=margin, shaper=args.shaper)
    except NoCertifiedGains as exc:
        hint = _faster_rate_hint(spec, model, rate, law, payload_range, base, args.region, margin)
        raise FlexarmError(f"{exc}{hint}") from None
    settling = settle_warning(tuned, base)
    if settling:
        warn(args, [f"{args.scenario}: warning: settle_time: {settling}"])
    passivity = None if law == "lqg" else \
        passivity_report(spec, model, tuned.trajectory.start, tuned.gains.mu, payload_range)
    name = f"{model.name}_tuned_{law}"
    if args.output:
        write_output_file(args.output, scenario_text(model, tuned, name, base).encode(), "-o")
        stages.stage(f"wrote {args.output}")
    report = tune_report(model, tuned, passivity, base.sensing if base is not None else None)
    report["settle_warning"] = settling
    if args.json:
        write_output_file(args.json, (json.dumps(report, indent=2) + "\n").encode(), "--json")
        stages.stage(f"wrote {args.json}")
    print(format_tune(model, tuned, passivity, report["certificate"]["leaves_out"]))
    if not args.output:
        print("(write the scenario with -o SCENARIO.yaml)", file=sys.stderr)
    return EXIT_OK


def _faster_rate_hint(spec, model, rate, law, payload_range, base, region, margin) -> str:
    """Where the search fails at `rate`, the first of 2, 5 and 10 times it at which it succeeds."""
    from ..tuning.lqg_synthesis import tune_lqg
    from ..tuning.synthesis import NoCertifiedGains, tune
    trajectory = base.trajectory if base is not None else None
    sensing = base.sensing if base is not None else None
    for factor in (2, 5, 10):
        try:
            if law == "lqg":
                tune_lqg(spec, model, factor * rate, payload_range, trajectory, None, sensing,
                         region, margin)
            else:
                tune(spec, model, factor * rate, law, payload_range, trajectory=trajectory,
                     sensing=sensing, region=region, margin=margin)
        except NoCertifiedGains:
            continue
        return f" (at {factor * rate:g} Hz gains certify: --sample-rate {factor * rate:g})"
    return f" (nor at 10 x {rate:g} Hz)"


def _run_auto(args, spec, model, rate, payload_range, base, margin, stages) -> int:
    """--law auto: every candidate (tuning.choice), the table, the chosen one's scenario."""
    from ..errors import FlexarmError
    from ..outputs import write_output_file
    from ..tuning import choice
    rows = choice.compare(spec, base, rate, payload_range, args.region, margin, args.workers,
                          args.dask, stages.stage)
    # within the user scenario's settling window, else the default one (1 s after the motion)
    limit = base.settle_time if base is not None else choice.SETTLE_LIMIT
    chosen = choice.choose(rows, limit)
    lines = [f"{model.name} at {rate:g} Hz: every law, certified over the region and simulated "
             f"on {'the scenario' if base is not None else 'the default motion'} (settle: s after "
             "the motion until the error stays within the tolerance; residual: the position "
             "error 1 s after the motion)"] + choice.table(rows, chosen)
    report = {"arm": model.name, "sample_rate_hz": rate, **choice.summary_json(rows, chosen)}
    if chosen is None:
        hint = _settling_rate_hint(spec, base, rate, payload_range, args.region, margin, limit,
                                   args.workers, args.dask)
        report["error"] = f"no law settles within {limit:g} s of the motion within the torque limits" + hint
        if args.json:
            write_output_file(args.json, (json.dumps(report, indent=2) + "\n").encode(), "--json")
        print("\n".join(lines))
        reasons = "; ".join(f"{r['law']}/{r['shaper']}: {choice.why_not(r)}" for r in rows)
        raise FlexarmError(f"no law settles on {model.name} at {rate:g} Hz within {limit:g} s of "
                           f"the motion's end and the torque limits ({reasons}){hint}")
    best = rows[chosen]
    lines.append(f"kept: {best['law']}" + ("" if best["shaper"] == "none" else f" with an {best['shaper']} "
                 "shaper") + f", settled {best['settle_time_s']:.3g} s after the motion")
    if args.output:
        write_output_file(args.output, best["scenario"].encode(), "-o")
        stages.stage(f"wrote {args.output}")
    if args.json:
        write_output_file(args.json, (json.dumps(report, indent=2) + "\n").encode(), "--json")
        stages.stage(f"wrote {args.json}")
    print("\n".join(lines))
    if not args.output:
        print("(write the kept scenario with -o SCENARIO.yaml)", file=sys.stderr)
    return EXIT_OK


def _settling_rate_hint(spec, base, rate, payload_range, region, margin, limit, workers,
                        dask) -> str:
    """Where no candidate settles at `rate`: the first of 2 and 5 times it at which one does."""
    from ..tuning import choice
    for factor in (2, 5):
        rows = choice.compare(spec, base, factor * rate, payload_range, region, margin, workers,
                              dask)
        if choice.choose(rows, limit) is not None:
            return f" (at {factor * rate:g} Hz one does: --sample-rate {factor * rate:g})"
    return f" (nor at {2 * rate:g} or {5 * rate:g} Hz)"


def _gain_lines(label, m, unit):
    rows = [" ".join(f"{v:11.4g}" for v in row) for row in m]
    return [f"  {label}" + (f" ({unit})" if unit else "") + ":"] + [f"    {r}" for r in rows]


def format_tune(model, tuned, passivity, leaves_out=()) -> str:
    from ..tuning.report import gain_units
    g, cert = tuned.gains, tuned.certificate
    pose, scale = cert.worst
    rows = ", ".join(model.task.names)
    lines = [f"{model.name}: {g.mode} controller at {tuned.sample_rate:g} Hz, task rows ({rows})"]
    if g.mode == "lqg":
        w = g.lqg.weights
        lines.append(f"  elastic-state feedback: bandwidth {w.bandwidth:g} rad/s, elastic weight "
                     f"{w.elastic_weight:g}, effort {w.effort:g}, {w.entries} schedule "
                     f"entr{'y' if w.entries == 1 else 'ies'} along the motion")
    else:
        lines.append(f"  bandwidth {tuned.omega:.4g} rad/s (bound {tuned.bandwidth_bound:.4g} rad/s: "
                     f"{tuned.bound_reason}), damping ratio {tuned.zeta:g}, mu = {g.mu:g}")
    if g.mode == "adaptive":
        lines += _gain_lines("Kd", g.Kd, "per task row") + _gain_lines("Lambda", g.Lambda, "1/s")
        lines.append("  Gamma: " + ", ".join(f"{n} {v:.3g}" for n, v in zip(model.parameter_names, tuned.Gamma) if v > 0))
    elif g.mode != "lqg":
        lines += _gain_lines("Kp", g.Kp, "") + _gain_lines("Kd", g.Kd, "")
        lines.append(f"  units by task row: {gain_units(model)}")
    lines += [f"  certified: largest spectral radius {cert.max_spectral_radius:.6f} < 1 over "
              f"{cert.claim_words()} (slowest decay {cert.decay_rate:.3g} 1/s at theta = "
              f"({', '.join(f'{v:.3g}' for v in pose)}) rad, payload x{scale:g}; the fastest "
              f"screened candidate's {tuned.fastest_decay:.3g} 1/s)",
              f"  searched: {cert.search_words()}",
              *([f"  input shaper: {tuned.shaper.words()}"] if tuned.shaper is not None else []),
              f"  {passivity['verdict']}" if passivity is not None else
              "  no passivity argument: the lqg law's claim is its certificate"]
    lines[-1:-1] = [f"  the certificate leaves out: {item}" for item in leaves_out]
    if passivity is not None and passivity["deficit"] is not None:
        lines.insert(-1, "  passivity deficit of tauhat -> rhodot_mu at the start pose, per payload: "
                     + ", ".join(f"x{s:g} {d:.3g}" for s, d in zip(passivity["payload_scales"],
                                                                   passivity["deficit"])))
    return "\n".join(lines)
