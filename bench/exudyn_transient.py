#!/usr/bin/env python3
"""flexarm against Exudyn on a large-motion transient: `python bench/exudyn_transient.py`.

The run of tests/test_exudyn.py::test_transient_matches_exudyn: the bundled arm with
foreshortening on both beams, undamped, flexarm on the clamped_mass basis (4 modes a link), from
rest at theta = 0 under the open-loop joint torques (3, 2, 0.5) sin(pi t / 0.5) N m for 0.5 s and
none after, 2 s in all. flexarm integrates M qdd = [tau; 0] - h - K q with scipy's DOP853 (rtol
1e-10, atol 1e-12) on model.numeric(); Exudyn is the independent model of tests/exudyn_arm.py
(ANCF cable elements clamped to rigid bodies, generalized-alpha). Writes
docs/figures/exudyn_transient.png (joint angles and tip deflections of both codes over time, and
their differences) and prints the largest differences, and those of flexarm's run without
foreshortening.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

FIGURE = ROOT / "docs" / "figures" / "exudyn_transient.png"


def plot(fa, exu, labels, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from matplotlib.lines import Line2D

    fa_label, exu_label = labels
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), sharex=True, constrained_layout=True)
    t = exu["t"]
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = [Line2D([], [], color="0.4", lw=1.6, label=f"solid: {fa_label}"),
              Line2D([], [], color="k", lw=0.9, ls="--", label=f"dashed: {exu_label}")]

    def panel(ax, curves, ylabel, title, both):
        for k, (name, mine, theirs) in enumerate(curves):
            ax.plot(t, mine, color=colours[k], lw=1.6 if both else 1.0, label=name)
            if both:
                ax.plot(t, theirs, color="k", lw=0.9, ls="--")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        handles, _ = ax.get_legend_handles_labels()
        ax.legend(handles=handles + (styles if both else []), fontsize=7)

    joints = [f"j{j + 1}" for j in range(exu["theta"].shape[1])]
    panel(axes[0, 0], [(n, fa["theta"][:, j], exu["theta"][:, j]) for j, n in enumerate(joints)],
          "joint angle (rad)", "joint angles", True)
    panel(axes[1, 0], [(n, 1e6 * (fa["theta"][:, j] - exu["theta"][:, j]), None)
                       for j, n in enumerate(joints)],
          "flexarm - Exudyn (µrad)", "joint angle difference", False)
    beams = list(exu["tip"])
    panel(axes[0, 1], [(n, 1e3 * fa["tip"][n], 1e3 * exu["tip"][n]) for n in beams],
          "tip deflection v(L) (mm)", "tip deflections in each beam's root frame", True)
    panel(axes[1, 1], [(n, 1e6 * (fa["tip"][n] - exu["tip"][n]), None) for n in beams],
          "flexarm - Exudyn (µm)", "tip deflection difference", False)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    fig.suptitle("Bundled arm, open-loop torques (3, 2, 0.5) sin(pi t / 0.5) N m for 0.5 s, "
                 "foreshortening on, undamped", fontsize=10)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--elements", type=int, default=16, help="cable elements a beam (16)")
    parser.add_argument("--step", type=float, default=5e-4, help="Exudyn's time step, s (5e-4)")
    parser.add_argument("--modes", type=int, default=4, help="flexarm's clamped_mass modes a link (4)")
    parser.add_argument("--output", type=Path, default=FIGURE, help="the figure (%(default)s)")
    args = parser.parse_args(argv)

    import exudyn_arm as ea
    start = time.perf_counter()
    fa, exu, spec = ea.transient_comparison(elements=args.elements, step=args.step, modes=args.modes)
    elapsed = time.perf_counter() - start
    labels = (f"flexarm (clamped_mass, {args.modes} modes a link)",
              f"Exudyn ({args.elements} ANCF cable elements a beam, step {args.step * 1e3:g} ms)")
    plot(fa, exu, labels, args.output)

    print(f"{spec.name}: {labels[0]} against {labels[1]}, {exu['t'][-1]:.3f} s "
          f"({exu['t'].size} samples), both runs {elapsed:.1f} s")
    for j, joint in enumerate(spec.joints):
        diff = np.abs(fa["theta"][:, j] - exu["theta"][:, j])
        k = int(np.argmax(diff))
        print(f"  joint {joint.name}: largest difference {diff[k]:.3e} rad at t = {exu['t'][k]:.3f} s "
              f"(its largest angle {np.abs(exu['theta'][:, j]).max():.4f} rad)")
    for name in exu["tip"]:
        diff = np.abs(fa["tip"][name] - exu["tip"][name])
        peak = np.abs(exu["tip"][name]).max()
        k = int(np.argmax(diff))
        print(f"  beam {name}: largest tip difference {diff[k] * 1e6:.3f} um at t = {exu['t'][k]:.3f} s, "
              f"{100 * diff[k] / peak:.3f} % of its peak {peak * 1e3:.3f} mm")
    # the same flexarm run without foreshortening: what the term is worth on this motion
    import flexarm
    plain_spec = flexarm.spec.load_spec_text(
        ea.transient_spec_text(args.modes).replace("      foreshortening: true\n", ""),
        f"{spec.name}_without_foreshortening.yaml")
    plain = ea.flexarm_transient(flexarm.derive(plain_spec), ea.transient_torques, ea.TRANSIENT_END,
                                 np.zeros(len(plain_spec.joints)), exu["t"])
    worst = np.abs(plain["theta"] - exu["theta"]).max(axis=0)
    print("  without foreshortening: largest joint angle differences "
          + ", ".join(f"{j.name} {w:.3e}" for j, w in zip(plain_spec.joints, worst)) + " rad")
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
