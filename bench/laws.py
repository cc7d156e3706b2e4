#!/usr/bin/env python3
"""The paper's arm under three controllers, side by side: `python bench/laws.py`.

The paper's own gains (robot_specs/scenarios/paper_fixed.yaml), the paper's fixed law with gains
`flexarm tune` chooses, and the elastic-state feedback (`tune --law lqg`), all on the paper's
fixed-gain motion at 200 Hz with ideal sensing. For each it certifies the loop over the default
region (flexarm.verify.controller.controller_certificate, the search of `flexarm verify`) and
runs it on the C backend. Writes docs/figures/residual_vibration.png (the tip's position error
against time, log scale) and prints the table that docs/laws.md shows; tests/test_lqg.py
recomputes the table and checks the page against it.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
SPEC = ROOT / "robot_specs" / "canterbury_arm.yaml"
PAPER = ROOT / "robot_specs" / "scenarios" / "paper_fixed.yaml"
FIGURE = ROOT / "docs" / "figures" / "residual_vibration.png"
LABELS = ("the paper's gains", "the paper's law, tuned", "lqg, tuned")


def scenarios(model):
    """The three scenarios (loaded), in LABELS' order."""
    from flexarm.spec.scenario import load_scenario, load_scenario_text
    from flexarm.tuning.lqg_synthesis import tune_lqg
    from flexarm.tuning.report import scenario_text
    from flexarm.tuning.synthesis import tune
    paper = load_scenario(PAPER)
    out = [paper]
    for law in ("fixed", "lqg"):
        if law == "fixed":
            tuned = tune(model.spec, model, paper.sample_rate, "fixed", (0.5, 2.0), paper.trajectory)
        else:
            tuned = tune_lqg(model.spec, model, paper.sample_rate, (0.5, 2.0), paper.trajectory)
        text = scenario_text(model, tuned, f"paper_tuned_{law}", paper)
        out.append(load_scenario_text(text, f"paper_tuned_{law}.yaml"))
    return out


def compare(model):
    """(rows, runs): per scenario its certificate's worst radius and slowest decay and its run's
    residual errors 1 s after the motion (m, the x and y rows) and largest torque (N m)."""
    from flexarm.sim.run import metrics, simulate
    from flexarm.verify.controller import controller_certificate
    rows, runs = [], []
    for label, scenario in zip(LABELS, scenarios(model)):
        cert = controller_certificate(model.spec, model, scenario)["certificate"]
        run = simulate(model, scenario, "c")
        m = metrics(run)
        rows.append({"label": label, "mode": scenario.controller.mode,
                     "worst_spectral_radius": cert["max_spectral_radius"],
                     "decay_rate_per_s": cert["decay_rate_per_s"],
                     "residual_m": m["residual_error_after_motion"][:2],
                     "max_torque_nm": max(abs(v) for v in m["max_torque"]),
                     "verdict": run.verdict.kind})
        runs.append(run)
    return rows, runs


def table(rows) -> str:
    """The markdown table of docs/laws.md."""
    lines = ["| controller | certified worst spectral radius | slowest decay (1/s) | residual error 1 s "
             "after the motion, x and y (mm) | largest torque (N m) | verdict |",
             "| --- | ---: | ---: | ---: | ---: | --- |"]
    for r in rows:
        x, y = (1e3 * v for v in r["residual_m"])
        lines.append(f"| {r['label']} | {r['worst_spectral_radius']:.6f} | {r['decay_rate_per_s']:.3g} | "
                     f"{x:.3g}, {y:.3g} | {r['max_torque_nm']:.3g} | {r['verdict']} |")
    return "\n".join(lines)


def plot(runs, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(7, 4))
    for label, run in zip(LABELS, runs):
        t = np.asarray(run.t)
        error = np.asarray(run["rho"])[:, :2] - np.asarray(run["rho_d"])[:, :2]
        ax.semilogy(t, 1e3 * np.maximum(np.hypot(error[:, 0], error[:, 1]), 1e-9), label=label)
    move_end = runs[0].setup.move_time
    ax.axvline(move_end, color="k", linestyle=":", linewidth=1)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("tip position error (mm; floored at 1e-6)")
    ax.set_title("The paper's arm after its 3 s move (end of the motion dotted)")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    from flexarm.pipeline import model_of
    from flexarm.spec import load_spec
    model = model_of(load_spec(SPEC))
    rows, runs = compare(model)
    plot(runs, FIGURE)
    print(table(rows))
    print(f"wrote {FIGURE.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
