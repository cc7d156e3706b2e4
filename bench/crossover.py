#!/usr/bin/env python3
"""Where the articulated-body recursion beats the mass matrix: `python bench/crossover.py [--quick]`.

For chains of n = 4 to 65 coordinates, planar and spatial, each joint followed by a hub and a
flexible link of 1 to 4 modes per deformation family (planar: one bending family, n = nj (1 + m);
spatial: bending in two planes and torsion, n = nj (1 + 3 m)), both forward dynamics routes are
lowered exactly as `flexarm generate` lowers them (lower.choose_forward_dynamics), their
operations counted, emitted to C, compiled with cc -O2 and timed in interleaved rounds (the two
routes alternately over 64 varied states). Writes bench/crossover.json and the figure
docs/figures/crossover.png (plot_crossover), which the README shows and tests/test_figures.py
checks against the JSON. The figures hold for this machine; the operation counts for any.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
CC = os.environ.get("CC", "cc")
RESULTS = ROOT / "bench" / "crossover.json"
FIGURE = ROOT / "docs" / "figures" / "crossover.png"
SETS = 64
TARGETS = (4, 6, 8, 12, 16, 24, 32, 60)   # n, about; each family from its smallest chain


def joint_counts(kind, modes) -> list:
    """Joint counts whose chains come nearest the TARGETS sizes (n = nj (1 + m) planar,
    nj (1 + 3 m) spatial), the last at least 60 coordinates."""
    per_joint = 1 + modes if kind == "planar" else 1 + 3 * modes
    return sorted({max(1, round(t / per_joint)) for t in TARGETS} | {-(-60 // per_joint)})


FULL = {(kind, m): joint_counts(kind, m) for kind in ("planar", "spatial") for m in (1, 2, 3, 4)}
QUICK = {("planar", 1): [2, 4], ("planar", 3): [1, 3], ("spatial", 1): [1, 2]}


def chain_spec(kind, joints, modes) -> str:
    """A chain of `joints` revolute joints, each followed by a rigid hub and a flexible link of
    `modes` modes per family (clamped-free shapes), and a payload; spatial joints alternate
    their axes z, y, y, x so that the chain moves in three dimensions."""
    lines = [f"name: {kind}_{joints}x{modes}", "chain:"]
    axes = ([0, 0, 1], [0, 1, 0], [0, 1, 0], [1, 0, 0])
    for j in range(joints):
        length, mass = 0.5 - 0.2 * j / max(joints, 1), 0.4 - 0.2 * j / max(joints, 1)
        if kind == "planar":
            lines += [f"  - joint: {{name: j{j + 1}, rotor_inertia: 0.05}}",
                      f"  - body: {{name: hub{j + 1}, length: 0.04, mass: 0.8, first_moment: 0.016, inertia: 0.001}}",
                      f"  - body: {{name: link{j + 1}, length: {length:.3f}, mass: {mass:.3f}, "
                      f"flexible: {{EI: 60, modes: {modes}, shape: clamped_free, damping_ratio: 0.01}}}}"]
        else:
            lines += [f"  - joint: {{name: j{j + 1}, axis: {axes[j % 4]}, rotor_inertia: 0.05}}",
                      f"  - body: {{name: hub{j + 1}, length: 0.04, mass: 0.8, first_moment: [0.016, 0, 0], "
                      f"inertia: {{xx: 0.0008, yy: 0.001, zz: 0.001}}}}",
                      "  - body:", f"      name: link{j + 1}", f"      length: {length:.3f}",
                      f"      mass: {mass:.3f}",
                      f"      flexible: {{EI: 60, modes: {modes}, shape: clamped_free, damping_ratio: 0.01}}",
                      f"      bending_z: {{EI: 90, modes: {modes}, shape: clamped_free}}",
                      f"      torsion: {{GJ: 40, polar_inertia: 0.0001, modes: {modes}, shape: clamped_free}}"]
    if kind == "planar":
        lines.append("payload: {mass: 1.0, first_moment: 0.05, inertia: 0.01}")
    else:
        lines.append("payload: {mass: 1.0, first_moment: [0.05, 0, 0], inertia: {xx: 0.004, yy: 0.01, zz: 0.01}}")
    return "\n".join(lines) + "\n"


def c_source(model, kernels, calls, rounds) -> str:
    """Both kernels as C functions (the emitter's printer) and a main timing them in turn."""
    from flexarm.emit.printer import RealType, c_arguments, c_sections, c_statements
    real, prefix = RealType(), "arm"
    rng = np.random.default_rng(0)
    Q = np.hstack([rng.uniform(-1, 1, (SETS, model.nj)), 0.01 * rng.standard_normal((SETS, model.ne))])
    QD, TAU = rng.standard_normal((SETS, model.n)), rng.standard_normal((SETS, model.nj))

    def table(name, a):
        return f"static const double {name}[{SETS}][{a.shape[1]}] = {{" + ",".join(
            "{" + ",".join(repr(float(x)) for x in row) + "}" for row in a) + "};"

    lines = ["#define _POSIX_C_SOURCE 199309L", "#include <math.h>", "#include <stdio.h>",
             "#include <time.h>", "#define FLEXARM_NOINLINE __attribute__((noinline))",
             f"#define ARM_NQ {model.n}", f"#define ARM_NJ {model.nj}",
             f"#define ARM_NR {max(1, len(model.runtime_defaults))}",
             "static const double params[ARM_NR] = {" + ",".join(
                 repr(float(v)) for v in (list(model.runtime_defaults) or [0.0])) + "};",
             table("Q", Q), table("QD", QD), table("TAU", TAU)]
    for route, k in kernels.items():
        k = _renamed(k, f"fd_{route}")
        sectioned = c_sections(k, real, prefix)
        if sectioned:
            for head, body in sectioned[0]:
                lines += [head + " {", *body, "}"]
        lines += [f"FLEXARM_NOINLINE void {prefix}_{k.name}({', '.join(c_arguments(k, prefix, real))}) {{",
                  *(sectioned[1] if sectioned else c_statements(k, real)), "}"]
    timed = "\n".join(
        f"""    clock_gettime(CLOCK_MONOTONIC, &a);
    for (long i = 0; i < {calls}L; ++i) {{ arm_fd_{route}(params, Q[i & {SETS - 1}], QD[i & {SETS - 1}], TAU[i & {SETS - 1}], qdd, piv); sink += qdd[i % ARM_NQ]; }}
    clock_gettime(CLOCK_MONOTONIC, &b);
    printf("{route} %.3f\\n", ((b.tv_sec - a.tv_sec) * 1e9 + (b.tv_nsec - a.tv_nsec)) / {calls}.0);"""
        for route in kernels)
    lines.append(f"""int main(void) {{
  double qdd[ARM_NQ], piv[ARM_NQ]; volatile double sink = 0; struct timespec a, b;
  for (int r = 0; r < {rounds}; ++r) {{
{timed}
  }}
  return sink == 12345.0;
}}""")
    return "\n".join(lines) + "\n"


def _renamed(kernel, name):
    import dataclasses
    return dataclasses.replace(kernel, name=name)


def measure(kind, joints, modes, work, calls, rounds) -> dict:
    import flexarm
    from flexarm.lower.lower import forward_dynamics_kernels
    t0 = time.perf_counter()
    model = flexarm.derive(flexarm.load_spec_text(chain_spec(kind, joints, modes), f"{kind}.yaml"))
    kernels = forward_dynamics_kernels(model)
    lowered = time.perf_counter() - t0
    source = work / f"{kind}_{joints}x{modes}.c"
    source.write_text(c_source(model, kernels, calls, rounds))
    exe = source.with_suffix("")
    subprocess.run([CC, "-std=c99", "-O2", str(source), "-o", str(exe), "-lm"], check=True)
    times = {}
    for line in subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.splitlines():
        route, ns = line.split()
        times.setdefault(route, []).append(float(ns))
    ratio = statistics.median(m / a for m, a in zip(times["mass_matrix"], times["articulated"]))
    return {"kind": kind, "modes": modes, "joints": joints, "n": model.n,
            "operations": {r: k.n_operations for r, k in kernels.items()},
            "ns": {r: statistics.median(v) for r, v in times.items()},
            "ratio_mass_matrix_over_articulated": ratio, "lower_seconds": lowered}


def crossovers(rows) -> dict:
    """Per (kind, modes): the smallest n from which the recursion stays faster (by time), and
    the same by operation count; None where it never is (or is from the first point)."""
    out = {}
    for key in sorted({(r["kind"], r["modes"]) for r in rows}):
        series = sorted((r for r in rows if (r["kind"], r["modes"]) == key), key=lambda r: r["n"])
        found = {}
        for what, faster in (("time", lambda r: r["ns"]["articulated"] < r["ns"]["mass_matrix"]),
                             ("operations", lambda r: r["operations"]["articulated"] < r["operations"]["mass_matrix"])):
            n = None
            for r in reversed(series):
                if not faster(r):
                    break
                n = r["n"]
            found[what] = n
        out[f"{key[0]} {key[1]}"] = found
    return out


def plot_crossover(results, path):
    """Two panels (planar, spatial): time per call against n, one line per route and modes per
    family, log-log; the operation counts are in the table."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker
    rows = results["rows"]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    colors = {1: "tab:blue", 2: "tab:orange", 3: "tab:green", 4: "tab:red"}
    for ax, kind in zip(axes, ("planar", "spatial")):
        for modes in (1, 2, 3, 4):
            series = sorted((r for r in rows if r["kind"] == kind and r["modes"] == modes),
                            key=lambda r: r["n"])
            if not series:
                continue
            n = [r["n"] for r in series]
            ax.plot(n, [r["ns"]["articulated"] / 1000 for r in series], "-o", ms=3,
                    color=colors[modes], label=f"{modes} mode{'s' if modes > 1 else ''}: articulated")
            ax.plot(n, [r["ns"]["mass_matrix"] / 1000 for r in series], "--s", ms=3,
                    color=colors[modes], alpha=0.7, label=f"{modes} mode{'s' if modes > 1 else ''}: mass matrix")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ticks = [4, 8, 16, 32, 64]
        ax.set_xticks(ticks, [str(t) for t in ticks])
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_title(f"{kind} chains" + (" (bending)" if kind == "planar" else
                                         " (bending in two planes, torsion)"))
        ax.set_xlabel("coordinates n")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_ylabel("forward dynamics per call (us, cc -O2)")
    fig.suptitle("Forward dynamics: the articulated-body recursion (solid) against the mass "
                 "matrix's LDL^T (dashed)", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return fig


def readme_table(results) -> str:
    """The README's table: per chain family, the sizes measured, the size from which the
    recursion stays the faster (by time and by operations), and both routes at about 16
    coordinates and at the largest chain."""
    lines = ["| chain | modes per family | n measured | recursion faster from n (time / operations) "
             "| at n ~ 16: ns articulated / mass matrix | largest n: ns articulated / mass matrix (ratio) |",
             "| --- | --- | --- | --- | --- | --- |"]
    found = results["crossover_n"]
    for key in sorted({(r["kind"], r["modes"]) for r in results["rows"]}):
        rows = sorted((r for r in results["rows"] if (r["kind"], r["modes"]) == key), key=lambda r: r["n"])
        mid = min(rows, key=lambda r: abs(r["n"] - 16))
        big = rows[-1]
        f = found[f"{key[0]} {key[1]}"]
        lines.append(f"| {key[0]} | {key[1]} | {rows[0]['n']}-{big['n']} ({len(rows)} chains) | "
                     f"{f['time'] if f['time'] is not None else 'never'} / "
                     f"{f['operations'] if f['operations'] is not None else 'never'} | "
                     f"{mid['ns']['articulated']:.0f} / {mid['ns']['mass_matrix']:.0f} (n = {mid['n']}) | "
                     f"{big['ns']['articulated']:.0f} / {big['ns']['mass_matrix']:.0f} "
                     f"({big['ratio_mass_matrix_over_articulated']:.1f}x, n = {big['n']}) |")
    return "\n".join(lines)


def run(quick=False, output=RESULTS, figure=FIGURE) -> dict:
    grid = QUICK if quick else FULL
    calls, rounds = (2000, 3) if quick else (20000, 7)
    work = Path(tempfile.mkdtemp(prefix="flexarm-crossover-"))
    rows = []
    for (kind, modes), joint_counts in grid.items():
        for joints in joint_counts:
            row = measure(kind, joints, modes, work, max(200, calls // (joints * modes)), rounds)
            rows.append(row)
            print(f"  {kind:7s} m={modes} nj={joints:2d} n={row['n']:2d}  operations "
                  f"{row['operations']['articulated']:6d} / {row['operations']['mass_matrix']:6d}  "
                  f"ns {row['ns']['articulated']:8.0f} / {row['ns']['mass_matrix']:8.0f}  "
                  f"{row['ratio_mass_matrix_over_articulated']:.2f}x", flush=True)
    results = {"quick": quick, "rows": rows, "crossover_n": crossovers(rows)}
    if not quick:
        output.write_text(json.dumps(results, indent=1, sort_keys=True) + "\n")
        plot_crossover(results, figure)
    return results


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a few small chains, nothing written")
    parser.add_argument("--plot", action="store_true",
                        help="only draw the figure again from bench/crossover.json")
    args = parser.parse_args(argv)
    if args.plot:
        plot_crossover(json.loads(RESULTS.read_text()), FIGURE)
        return 0
    results = run(args.quick)
    print(json.dumps(results["crossover_n"], indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
