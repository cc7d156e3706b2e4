#!/usr/bin/env python3
"""CasADi's own C code generator as a peer of flexarm's kernels (issue 17, item 3):
`python bench/casadi_peer.py [--quick]`.

For every bundled arm (robot_specs/*.yaml) the SX expressions flexarm lowers -- the mass matrix
M(p, q), the bias h(p, q, qd) and the forward dynamics qdd(p, q, qd, tau), all of the runtime
parameters p first as in flexarm's kernels -- are handed to CasADi's CodeGenerator as three
ca.Functions, written into one .c per arm and compiled with exactly the flags of flexarm's
NAME_model.c (cc -std=c99 -O2). A C harness (bench/harness/casadi_peer.c) first checks that both
give the same numbers on 64 sample states and then times each flexarm kernel right after its
CasADi peer; the harness binaries of all arms run in turn, `repeats` times (bench/run.py,
run_round_robin), so that the machine's drift falls on every arm and both peers alike. The claim
is the ratio: the median over the rounds of each round's CasADi ns / flexarm ns.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import CC, HARNESS_DIR, ROOT, SETS, compile_model, run_round_robin, spread, table, \
    write_bench_config   # noqa: E402  (bench/common.py: the shared harness plumbing)

ARMS = {p.stem: p for p in sorted((ROOT / "robot_specs").glob("*.yaml"))}
QUICK_ARMS = ("pendulum", "planar_2r", "clamped_beam", "two_link_flexible", "canterbury_arm")
# flexarm's kernel -> (its CasADi peer, the kernel whose operation count flexarm reports)
KERNELS = {"mass_matrix": ("M", "mass_matrix"), "bias": ("h", "bias"),
           "forward_dynamics": ("FD", "forward_dynamics_kernel")}
GOAL = 1.5           # flexarm at least this many times faster, every arm and kernel
TOLERANCE = 1e-10    # the largest relative difference the harness accepts between the two
# `calls` are the calls per timing of a kernel of up to CALLS_OPS operations; a larger kernel
# gets proportionally fewer (at least 4 passes through the sample states), so that every timing
# takes about as long
CALLS_OPS = 200


def casadi_functions(model, route):
    """{peer: ca.Function} of the arm's M, h and forward dynamics, inputs in flexarm's order
    (p, q[, qd[, tau]]), from the model's expressions in the runtime parameters: the qdd of
    the forward dynamics route `route` flexarm chose for the arm (made.kernels.forward_dynamics),
    the very expression its forward dynamics kernel lowers (lower.forward_dynamics_expression),
    so that both generators start from one SX graph. The Functions get CasADi's default
    options: in particular no `cse` (CasADi's SX Functions share only the nodes the expression
    graph shares as built; flexarm runs ca.cse over every kernel)."""
    import casadi as ca
    from flexarm.lower.lower import forward_dynamics_expression
    sx = model.sx_runtime
    qdd, _pivots = forward_dynamics_expression(model, route)
    P, q, qd, tau = sx.P, sx.q, sx.qd, sx.tau
    return {"M": ca.Function("ca_M", [P, q], [sx.M], ["p", "q"], ["M"]),
            "h": ca.Function("ca_h", [P, q, qd], [sx.h], ["p", "q", "qd"], ["h"]),
            "FD": ca.Function("ca_FD", [P, q, qd, tau], [qdd],
                              ["p", "q", "qd", "tau"], ["qdd"])}


def arithmetic(f) -> int:
    """The arithmetic instructions of an SX Function (inputs, outputs and constants aside), as
    bench/run.py counts CasADi's operations."""
    import casadi as ca
    return sum(1 for k in range(f.n_instructions())
               if f.instruction_id(k) not in (ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST))


def write_casadi_c(functions, out) -> Path:
    """CasADi's C of `functions` as out/casadi_peer.c and .h. Options: {"with_header": True}
    only -- everything else CasADi's defaults (casadi_real double, casadi_int long long, no
    `cse`, live-variable reuse on): the peer is CasADi's code generator as users run it."""
    import casadi as ca
    cg = ca.CodeGenerator("casadi_peer.c", {"with_header": True})
    for f in functions.values():
        cg.add(f)
    cg.generate(str(out) + "/")
    return out / "casadi_peer.c"


def nonzero_index(sparsity, cols) -> list:
    """The row-major index in flexarm's dense output of each structural nonzero of CasADi's
    (column-compressed) output, in CasADi's order: the harness scatters CasADi's nonzeros into a
    dense array by it before comparing."""
    rows, columns = sparsity.get_triplet()
    return [int(r) * cols + int(c) for r, c in zip(rows, columns)] or [-1]   # C has no [0]


def build_arm(arm, work, calls):
    """Generate the arm (flexarm's C and CasADi's), compile both with cc -std=c99 -O2, write its
    bench_config.h and build the harness. Returns (harness binary, facts about the arm)."""
    import flexarm
    from flexarm.lower.lower import runtime_members
    t0 = time.perf_counter()
    made = flexarm.generate(ARMS[arm], work / arm, real="double")
    model, out = made.model, made.outdir
    generate_s = time.perf_counter() - t0
    flexarm_compile_s = compile_model(out, model.name)   # out/model.o
    t0 = time.perf_counter()
    route = made.kernels.forward_dynamics.route
    functions = casadi_functions(model, route)
    source = write_casadi_c(functions, out)
    casadi_generate_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    subprocess.run([CC, "-std=c99", "-O2", "-c", str(source), "-o", str(out / "casadi_peer.o")],
                   check=True)
    casadi_compile_s = time.perf_counter() - t0

    n, nj, ne = model.n, model.nj, model.ne
    ops = {k.name: k.n_operations for k in made.kernels.kernels}
    operations = {kernel: {"flexarm": ops[ours], "casadi": arithmetic(functions[peer])}
                  for kernel, (peer, ours) in KERNELS.items()}
    kernel_calls = {}   # a whole number of passes through the sample states, at least 4
    for kernel, o in operations.items():
        passes = -(-calls * CALLS_OPS // (max(CALLS_OPS, o["flexarm"]) * SETS))   # rounded up
        kernel_calls[kernel] = max(4, passes) * SETS
    rng = np.random.default_rng(0)   # the sample states of bench/run.py's emitted_kernels
    Q = np.hstack([rng.uniform(-1, 1, (SETS, nj)) + np.r_[0.0, [0.8] * (nj - 1)],
                   0.01 * rng.standard_normal((SETS, ne))])
    QD = rng.standard_normal((SETS, n))
    TAU = rng.standard_normal((SETS, nj))
    members = runtime_members(model.runtime)
    p = np.asarray(model.runtime_defaults, dtype=float)
    fill = " ".join(f"(P).{m} = (v)[{i}];" for i, m in enumerate(members))
    index = {peer: nonzero_index(functions[peer].sparsity_out(0), n if peer == "M" else 1)
             for peer in ("M", "h", "FD")}
    write_bench_config(
        out, model.name, f"{model.name}_model.h",
        {"BENCH_CALLS_M": f"{kernel_calls['mass_matrix']}L",
         "BENCH_CALLS_H": f"{kernel_calls['bias']}L",
         "BENCH_CALLS_FD": f"{kernel_calls['forward_dynamics']}L",
         "BENCH_SETS": SETS, "BENCH_NQ": n, "BENCH_NJ": nj, "BENCH_NR": len(p),
         "BENCH_TOLERANCE": repr(TOLERANCE),
         "BENCH_FILL_PARAMS(P, v)": fill or "((void)(v))",
         "BENCH_NNZ_M": functions["M"].nnz_out(0), "BENCH_NNZ_H": functions["h"].nnz_out(0),
         "BENCH_NNZ_FD": functions["FD"].nnz_out(0)},
        [("double bench_p[]", p.tolist() or [0.0]),
         ("double bench_q[BENCH_SETS][BENCH_NQ]", Q),
         ("double bench_qd[BENCH_SETS][BENCH_NQ]", QD),
         ("double bench_tau[BENCH_SETS][BENCH_NJ]", TAU),
         ("int bench_nz_M[]", index["M"]), ("int bench_nz_h[]", index["h"]),
         ("int bench_nz_FD[]", index["FD"])])
    subprocess.run([CC, "-std=c99", "-O2", "-I", str(out), str(HARNESS_DIR / "casadi_peer.c"),
                    str(out / "model.o"), str(out / "casadi_peer.o"), "-o",
                    str(out / "casadi_harness"), "-lm"], check=True)
    facts = {"coordinates": n, "joints": nj, "planar": bool(model.arm_data.planar),
             "forward_dynamics_route": route,
             "calls": kernel_calls, "operations": operations,
             "casadi_nonzeros": {peer: functions[peer].nnz_out(0) for peer in functions},
             "seconds": {"flexarm_generate": generate_s, "flexarm_compile": flexarm_compile_s,
                         "casadi_generate": casadi_generate_s, "casadi_compile": casadi_compile_s},
             "casadi_c_bytes": source.stat().st_size}
    return out / "casadi_harness", facts


def check(binary, arm):
    """Run the harness's check alone: {kernel: max relative difference over the sample states};
    raises with the harness's own message if flexarm and CasADi disagree."""
    run = subprocess.run([str(binary), "check"], capture_output=True, text=True)
    if run.returncode != 0:
        raise RuntimeError(f"{arm}: flexarm's kernels and CasADi's generated C disagree "
                           f"(harness {binary}):\n{run.stderr}{run.stdout}")
    return {key: float(value) for key, value in (line.split() for line in run.stdout.splitlines())}


def bench_casadi_codegen(calls, repeats, arms=None) -> dict:
    """Build, check and time `arms` (names of ARMS; all of them by default). Returns {"arms":
    {arm: the coordinates, forward dynamics route, operation counts, build times, the largest
    relative difference found by the check, and per kernel (mass_matrix, bias,
    forward_dynamics) flexarm's and CasADi's ns (spreads over `repeats` interleaved rounds of
    `calls` calls, fewer for large kernels) and `ratio`, the median over the rounds of CasADi /
    flexarm}, "goal_met": every ratio >= GOAL, the seconds taken, ...}. Prints two tables."""
    start = time.perf_counter()
    arms = tuple(ARMS) if arms is None else tuple(arms)
    work = Path(tempfile.mkdtemp(prefix="flexarm-bench-casadi-"))
    binaries, results = {}, {}
    for arm in arms:   # one build at a time (generation and both compiles)
        binaries[arm], results[arm] = build_arm(arm, work, calls)
        results[arm]["max_relative_difference"] = check(binaries[arm], arm)
    build_s = time.perf_counter() - start
    table("Builds, one at a time: flexarm.generate, cc -std=c99 -O2 of NAME_model.c, CasADi's "
          "Functions and CodeGenerator, cc -std=c99 -O2 of its casadi_peer.c",
          ["arm", "flexarm generate", "flexarm cc", "CasADi codegen", "CasADi cc", "CasADi C"],
          [[arm] + [f"{results[arm]['seconds'][k]:.1f} s" for k in
                    ("flexarm_generate", "flexarm_compile", "casadi_generate", "casadi_compile")]
           + [f"{results[arm]['casadi_c_bytes'] / 1024:.0f} KiB"] for arm in arms])
    timings = run_round_robin(binaries, repeats)
    rows, met = [], True
    for arm in arms:
        measured, facts = timings[arm], results[arm]
        for kernel, (peer, _) in KERNELS.items():
            ours, theirs = measured[f"flexarm_{kernel}"], measured[f"casadi_{peer}"]
            ratio = statistics.median(t / o for t, o in zip(theirs, ours))
            met &= ratio >= GOAL
            facts[kernel] = {"flexarm_ns": spread(ours), "casadi_ns": spread(theirs),
                             "ratio": ratio, "rounds": len(ours)}
            ops = facts["operations"][kernel]
            label = kernel if peer != "FD" else f"{kernel} ({facts['forward_dynamics_route']})"
            rows.append([f"{arm} ({facts['coordinates']})", label,
                         f"{statistics.median(ours):.0f}", f"{statistics.median(theirs):.0f}",
                         f"{ratio:.2f}x", "yes" if ratio >= GOAL else "NO",
                         f"{ops['flexarm']} / {ops['casadi']}",
                         f"{facts['max_relative_difference'][kernel]:.1e}"])
    table(f"CasADi's C code generator (default options, no CSE) on the same SX functions, both "
          f"cc -std=c99 -O2: ns per call, medians of {repeats} interleaved rounds; ratio = median "
          f"over the rounds of CasADi / flexarm (goal >= {GOAL}x)",
          ["arm (coordinates)", "kernel", "flexarm ns", "CasADi ns", "ratio", "goal",
           "operations flexarm / CasADi", "max rel. diff."], rows)
    seconds = time.perf_counter() - start
    print(f"  flexarm >= {GOAL}x faster on every arm and kernel: {'yes' if met else 'NO'} "
          f"({seconds:.0f} s: {build_s:.0f} s generating and compiling, "
          f"{seconds - build_s:.0f} s timing)")
    return {"arms": results, "goal_met": met, "goal_ratio": GOAL, "calls": calls,
            "repeats": repeats, "seconds": seconds, "build_seconds": build_s}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help=f"the small arms only ({', '.join(QUICK_ARMS)}), fewer rounds")
    parser.add_argument("--calls", type=int, default=None, help="calls per timing of a small kernel")
    parser.add_argument("--repeats", type=int, default=None, help="interleaved rounds")
    args = parser.parse_args(argv)
    calls = args.calls or (100000 if args.quick else 200000)
    repeats = args.repeats or (9 if args.quick else 15)
    bench_casadi_codegen(calls, repeats, QUICK_ARMS if args.quick else None)
    return 0   # as bench/run.py: the goal is reported, no time is asserted


if __name__ == "__main__":
    sys.exit(main())
