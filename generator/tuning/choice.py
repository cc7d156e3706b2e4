"""`flexarm tune --law auto`: every law (fixed, adaptive, lqg), each unshaped and through an EI
shaper, synthesised and certified (synthesis.tune, lqg_synthesis.tune_lqg), its tuned scenario
simulated on the C backend, and the one kept that settles soonest within the torque limits.

The order of preference, for what a user cares about: a run that settled (within the tolerance
from some sample to the end) within SETTLE_LIMIT of the motion's end (or the user scenario's
settle_time) and asked no joint for more than its `torque_limit`; then the earliest settling
after the motion (s); then the smallest residual position error 1 s after the motion; then the
smallest largest torque. A tie on all of them goes to the first in CANDIDATES' order (the
simpler law, unshaped first), never to chance. Where no candidate is eligible, none is kept.

The candidates run in parallel on sweep's executor (local processes, or a Dask cluster)."""
from __future__ import annotations

import math

LAWS = ("fixed", "adaptive", "lqg")
SHAPERS = ("none", "ei")
CANDIDATES = tuple((law, shaper) for law in LAWS for shaper in SHAPERS)
SETTLE_LIMIT = 1.0   # s after the motion: a scenario's default settle_time


def empty_row(law, shaper, error=None) -> dict:
    """A candidate's row before (or without) its synthesis and run."""
    return {"law": law, "shaper": shaper, "certified": False, "worst_spectral_radius": None,
            "slowest_decay_per_s": None, "settled": False, "settle_time_s": None,
            "residual_position_error_m": None, "max_torque_nm": None, "within_torque_limits": None,
            "verdict": None, "error": error, "scenario": None}


def evaluate(spec, base, law, shaper, sample_rate, payload_range, region, margin) -> dict:
    """One candidate (picklable in and out): its synthesis, certificate and simulated run, or
    why it has none. base: the user's scenario (its motion and sensing) or None."""
    from ..errors import FlexarmError
    from ..pipeline import model_of
    from ..sim.run import metrics, simulate
    from ..sim.setup import last_move_end
    from ..sim.sweep import position_size
    from ..spec.scenario import load_scenario_text
    from .certificate import CertificateError
    from .lqg_synthesis import tune_lqg
    from .report import scenario_text
    from .synthesis import NoCertifiedGains, tune

    row = empty_row(law, shaper)
    model = model_of(spec)
    trajectory = base.trajectory if base is not None else None
    sensing = base.sensing if base is not None else None
    try:
        if law == "lqg":
            tuned = tune_lqg(spec, model, sample_rate, payload_range, trajectory, None, sensing,
                             region, margin, shaper)
        else:
            tuned = tune(spec, model, sample_rate, law, payload_range, trajectory, None, sensing,
                         region, margin, shaper)
    except (NoCertifiedGains, CertificateError, FlexarmError) as exc:
        row["error"] = str(exc)
        return row
    cert = tuned.certificate
    row.update(certified=True, worst_spectral_radius=cert.max_spectral_radius,
               slowest_decay_per_s=cert.decay_rate_json)
    name = f"{model.name}_tuned_{law}" + ("" if shaper == "none" else f"_{shaper}")
    text = scenario_text(model, tuned, name, base)
    row["scenario"] = text
    try:
        run = simulate(model, load_scenario_text(text, f"{name}.yaml"), "c")
    except FlexarmError as exc:
        row["error"] = str(exc)
        return row
    m = metrics(run)
    verdict = run.verdict
    row["verdict"] = verdict.kind
    if verdict.kind == "settled":
        row["settled"] = True
        row["settle_time_s"] = max(0.0, float(verdict.t) - last_move_end(run.setup))
    row["residual_position_error_m"] = position_size(m["residual_error_after_motion"],
                                                     m["task_rows"], m["planar"])
    torques = m["max_torque"] or []
    if torques and all(v is not None for v in torques):     # None: not finite (a diverged run)
        torques = [abs(v) for v in torques]
        row["max_torque_nm"] = max(torques)
        limits = [j.torque_limit for j in spec.joints]
        row["within_torque_limits"] = all(not lim or t <= lim for t, lim in zip(torques, limits))
    if not run.completed:
        row["error"] = verdict.line()
    return row


def eligible(row, settle_limit=SETTLE_LIMIT) -> bool:
    """Settled within settle_limit (s) of the motion's end, within the torque limits, no error."""
    return bool(row["settled"] and row["within_torque_limits"] and row["error"] is None
                and row["settle_time_s"] is not None and row["settle_time_s"] <= settle_limit)


def why_not(row) -> str:
    """What keeps a candidate out, in words (or how it settled)."""
    if row["error"]:
        return row["error"] if len(row["error"]) <= 200 else row["error"][:197] + "..."
    if not row["settled"]:
        return row["verdict"] or "not simulated"
    if row["within_torque_limits"] is False:
        return "over a torque limit"
    return f"settled {row['settle_time_s']:.3g} s after the motion"


def preference(row, order: int, settle_limit=SETTLE_LIMIT):
    """The sort key of the module docstring (smaller is better)."""
    inf = math.inf
    return (0 if eligible(row, settle_limit) else 1,
            row["settle_time_s"] if row["settle_time_s"] is not None else inf,
            row["residual_position_error_m"] if row["residual_position_error_m"] is not None else inf,
            row["max_torque_nm"] if row["max_torque_nm"] is not None else inf,
            order)


def choose(rows, settle_limit=SETTLE_LIMIT) -> int | None:
    """The index of the row to keep, None where no candidate is eligible."""
    best = min(range(len(rows)), key=lambda i: preference(rows[i], i, settle_limit))
    return best if eligible(rows[best], settle_limit) else None


def compare(spec, base, sample_rate, payload_range, region, margin, workers=None,
            dask_address=None, progress=None, candidates=CANDIDATES) -> list:
    """Every candidate's row, in `candidates`' order, on sweep's executor."""
    from ..sim.sweep import run_jobs
    arguments = [(spec, base, law, shaper, sample_rate, payload_range, region, margin)
                 for law, shaper in candidates]
    rows = {}

    def finish(i, row):
        rows[i] = row
        if progress:
            progress(f"candidate {len(rows)} of {len(arguments)} done: {row['law']}, "
                     f"shaper {row['shaper']}")

    def failed(i, error):
        return empty_row(*candidates[i], error)

    run_jobs(evaluate, arguments, finish, failed, workers=workers, dask_address=dask_address)
    return [rows[i] for i in range(len(arguments))]


def table(rows, chosen) -> list:
    """The comparison as text lines (units in the header)."""
    def num(v, fmt):
        width = int(fmt.split(".")[0]) if fmt[0].isdigit() else 0
        return f"{'-':>{width}s}" if v is None else format(v, fmt)
    lines = [f"  {'law':9s} {'shaper':6s} {'worst radius':>12s} {'decay 1/s':>10s} "
             f"{'settle s':>9s} {'residual mm':>12s} {'max torque N m':>15s}  verdict"]
    for i, r in enumerate(rows):
        residual = None if r["residual_position_error_m"] is None else 1e3 * r["residual_position_error_m"]
        verdict = r["verdict"] or "not certified"
        if r["within_torque_limits"] is False:
            verdict += ", over a torque limit"
        mark = "*" if i == chosen else " "
        lines.append(f"{mark} {r['law']:9s} {r['shaper']:6s} {num(r['worst_spectral_radius'], '12.6f')} "
                     f"{num(r['slowest_decay_per_s'], '10.3g')} {num(r['settle_time_s'], '9.3g')} "
                     f"{num(residual, '12.3g')} {num(r['max_torque_nm'], '15.4g')}  {verdict}")
    for r in rows:
        if r["error"]:
            words = r["error"] if len(r["error"]) <= 300 else r["error"][:297] + "..."
            lines.append(f"  {r['law']}/{r['shaper']}: {words}")
    return lines


def summary_json(rows, chosen) -> dict:
    return {"candidates": [{k: v for k, v in r.items() if k != "scenario"} for r in rows],
            "chosen": chosen}

