#!/usr/bin/env python3
"""flexarm benchmarks: `python bench/run.py [--quick]`.

Prints one table per measurement, each figure beside its peer measured in the same run, checks
the goals of the performance issue, and writes bench/results.json (machine, versions, medians and
min-max spreads). The figures hold for this machine only; the ratios are the claim. --quick is a
smoke test (fewer repeats and calls, C timings of the small arms only, no Pinocchio C++ build);
no time is asserted anywhere.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))
from common import (CC, HARNESS_DIR, SETS, compile_model, run_round_robin, spread,  # noqa: E402
                    table, write_bench_config)
import casadi_peer          # noqa: E402  (the bench's sections in their own files)
import crossover            # noqa: E402
import embedded             # noqa: E402
import pinocchio_spatial    # noqa: E402
import startup              # noqa: E402
ARMS = {
    "paper (7)": ROOT / "robot_specs" / "canterbury_arm.yaml",
    "five_joint (14)": ROOT / "robot_specs" / "five_joint_arm.yaml",
    "six_joint (24)": ROOT / "bench" / "specs" / "six_joint_24.yaml",
    "six_joint (33)": ROOT / "bench" / "specs" / "six_joint_33.yaml",
    "planar_4r (4)": ROOT / "bench" / "specs" / "planar_4r.yaml",
    "paper rigid 3R (3)": ROOT / "bench" / "specs" / "canterbury_rigid.yaml",
}


# -- generation ---------------------------------------------------------------------------------

GENERATE = """
import resource, sys, tempfile, time
import flexarm
t0 = time.perf_counter()
if sys.argv[2] == "all":   # the one pipeline: spec, model, kernels, every file written
    flexarm.generate(sys.argv[1], tempfile.mkdtemp() + "/out", real="double")
else:                      # T, M, h, C, Y, base parameters (CasADi)
    flexarm.derive(flexarm.load_spec(sys.argv[1]))
print(time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""

PYDY_4R = """
import resource, time
import sympy as sp
import sympy.physics.mechanics as me
t0 = time.perf_counter()
n = 4
q, u = me.dynamicsymbols("q:4"), me.dynamicsymbols("u:4")
lengths, masses = [0.4, 0.35, 0.3, 0.25], [2.0, 1.6, 1.2, 0.8]
N = me.ReferenceFrame("N")
O = me.Point("O"); O.set_vel(N, 0)
frames, bodies, point, frame = [], [], O, N
for i in range(n):
    F = frame.orientnew(f"F{i}", "Axis", [q[i], N.z])
    F.set_ang_vel(frame, u[i] * N.z)
    com = point.locatenew(f"G{i}", lengths[i] / 2 * F.x)
    com.v2pt_theory(point, N, F)
    inertia = me.inertia(F, 0, 0, masses[i] * lengths[i] ** 2 / 12)
    bodies.append(me.RigidBody(f"B{i}", com, F, masses[i], (inertia, com)))
    nxt = point.locatenew(f"P{i}", lengths[i] * F.x)
    nxt.v2pt_theory(point, N, F)
    point, frame = nxt, F
kane = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=[qi.diff() - ui for qi, ui in zip(q, u)])
kane.kanes_equations(bodies, [])
M, f = kane.mass_matrix, kane.forcing
print(time.perf_counter() - t0, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)
"""


def run_python(code, *args, env=None):
    out = subprocess.run([sys.executable, "-c", code, *args], check=True, capture_output=True,
                         text=True, cwd=ROOT, env=env).stdout.split()
    return float(out[-2]), float(out[-1])


def bench_generation(repeats):
    """Each arm generated in a fresh process, and PyDy's 4R, in turn `repeats` times (so that
    the machine's drift falls on all alike). The template cache (compiled Jinja2 templates,
    emit.py) starts empty: the first run of all is reported apart as the cold start; every later
    run starts from a cache holding those templates alone, so each is a whole generation."""
    cache = Path(tempfile.mkdtemp(prefix="flexarm-bench-cache-"))
    env = dict(os.environ, FLEXARM_CACHE=str(cache / "first"))
    cold, _ = run_python(GENERATE, str(ARMS["planar_4r (4)"]), "all", env=env)
    jobs = {arm: (GENERATE, str(path), "all") for arm, path in ARMS.items()}
    jobs["planar_4r (4) derivation only"] = (GENERATE, str(ARMS["planar_4r (4)"]), "derive")
    jobs["pydy planar_4r (M, forcing)"] = (PYDY_4R,)
    measured = {name: [] for name in jobs}
    for k in range(repeats):
        for i, (name, job) in enumerate(jobs.items()):
            # every run a new arm to flexarm: a cache holding only the compiled templates (the
            # lowered kernels, tuned gains and formatted C that it keeps by content would make a
            # second run a read-back: bench/startup.py times that)
            fresh = cache / f"run-{k}-{i}"
            shutil.copytree(cache / "first" / "templates", fresh / "templates")
            measured[name].append(run_python(*job, env=dict(os.environ, FLEXARM_CACHE=str(fresh))))
    results = {"planar_4r (4) cold template cache": {"seconds": cold}}
    rows = []
    for name, runs in measured.items():
        times, mem = zip(*runs)
        results[name] = {"seconds": spread(times), "peak_rss_mib": max(mem)}
        label = {"planar_4r (4) derivation only": "planar_4r (4): derivation only (M, h, C, Y, base parameters)",
                 "pydy planar_4r (M, forcing)": "PyDy/sympy.mechanics 4R (M, forcing only)"}.get(name, name)
        rows.append([label, f"{statistics.median(times):.3f} s", f"{min(times):.3f}-{max(times):.3f}",
                     f"{max(mem):.0f} MiB"])
    pydy = results["pydy planar_4r (M, forcing)"]["seconds"]["median"]
    results["ratio_pydy_over_flexarm_4r"] = pydy / results["planar_4r (4)"]["seconds"]["median"]
    results["ratio_pydy_over_flexarm_4r_derivation"] = \
        pydy / results["planar_4r (4) derivation only"]["seconds"]["median"]
    table("Generation: spec to every file written (subprocess, imports excluded)",
          ["arm (coordinates)", "median", "min-max", "peak memory"], rows)
    print(f"  rigid 4R: flexarm is {results['ratio_pydy_over_flexarm_4r']:.1f}x faster than PyDy "
          f"deriving only M and the forcing ({results['ratio_pydy_over_flexarm_4r_derivation']:.1f}x "
          f"for the derivation alone); the first generation of all, compiling the templates, took "
          f"{cold:.3f} s")
    return results


# -- emitted C: compile, call times ----------------------------------------------------------

QUICK_ARMS = ("paper (7)", "planar_4r (4)", "paper rigid 3R (3)")
# the arms timed a second time with every value folded (`runtime: []`): the cost of the payload
# as runtime parameters (the default) against code with it written in
FOLDED = " folded"
OVERHEAD_ARMS = ("paper (7)", "five_joint (14)", "six_joint (24)")
OVERHEAD_KERNELS = ("mass_matrix", "bias", "forward_dynamics")


def build_emitted_c(calls, arms=tuple(ARMS), folded=()):
    """Emit, compile (timed) and build the timing harness (bench/harness/emitted_kernels.c) of
    each arm, and of the arms `folded` once more with every value folded (named arm + FOLDED);
    returns (compile results, {arm: harness binary}, work directory)."""
    import flexarm
    from flexarm.spec.runtime import with_values
    rows, results, binaries = [], {}, {}
    work = Path(tempfile.mkdtemp(prefix="flexarm-bench-"))
    for arm in list(arms) + [a + FOLDED for a in folded]:
        spec = flexarm.load_spec(ARMS[arm.removesuffix(FOLDED)])
        where = spec.name
        if arm.endswith(FOLDED):
            spec, where = with_values(spec, {}, runtime=()), spec.name + "_folded"
        made = flexarm.generate(spec, work / where, real="double")
        model, out = made.model, made.outdir
        compile_s = compile_model(out, model.name)
        size = subprocess.run(["size", str(out / "model.o")], check=True, capture_output=True,
                              text=True).stdout.splitlines()[1].split()[0]
        rows.append([arm, f"{compile_s:.2f} s", f"{int(size) / 1024:.1f} KiB"])
        rng = np.random.default_rng(0)
        Q = np.hstack([rng.uniform(-1, 1, (SETS, model.nj)) + np.r_[0.0, [0.8] * (model.nj - 1)],
                       0.01 * rng.standard_normal((SETS, model.ne))])
        QD = rng.standard_normal((SETS, model.n))
        write_bench_config(out, model.name, f"{model.name}_control.h",
                           {"BENCH_CALLS": f"{calls}L", "BENCH_SETS": SETS, "BENCH_NQ": model.n,
                            "BENCH_NJ": model.nj},
                           [("double bench_q[BENCH_SETS][BENCH_NQ]", Q),
                            ("double bench_qd[BENCH_SETS][BENCH_NQ]", QD),
                            ("double bench_theta[BENCH_SETS][BENCH_NJ]", Q[:, :model.nj])])
        subprocess.run([CC, "-std=c99", "-O2", "-I", str(out), str(HARNESS_DIR / "emitted_kernels.c"),
                        str(out / "model.o"), str(out / f"{model.name}_control.c"), "-o",
                        str(out / "harness"), "-lm"], check=True)
        binaries[arm] = out / "harness"
        results[arm] = {"compile_seconds": compile_s, "object_bytes": int(size),
                        "operations": {k.name: k.n_operations for k in made.kernels.kernels}}
    table("Compile time (cc -O2) and object size of NAME_model.c", ["arm", "compile", "text"], rows)
    return results, binaries, work


def report_emitted_c(results, timings, calls, repeats):
    rows = []
    for arm, measured in timings.items():
        results[arm]["ns"] = {k: spread(v) for k, v in measured.items()}
        rows.append([arm] + [f"{statistics.median(v):.0f}" for v in measured.values()])
        names = list(measured)
    table(f"Emitted C call time, ns (median of {repeats} runs of {calls} calls, inputs varied, "
          "arms and peers in turn)", ["arm"] + names, rows)
    return results


def runtime_overhead(timings, compiled):
    """{arm: {kernel: {...}}}: the payload as runtime parameters (the default build) against
    every value folded. `timings` come from a round robin of the pairs alone: the ratio is the
    median over the rounds of each round's ratio (the two builds timed back to back, so the
    machine's drift cancels), beside the medians and the fastest runs of each build and the
    operation counts of both."""
    out, rows = {}, []
    for arm in timings:
        if not arm.endswith(FOLDED):
            continue
        base = arm.removesuffix(FOLDED)
        out[base] = {}
        for kernel in OVERHEAD_KERNELS:
            runtime, folded = timings[base][kernel], timings[arm][kernel]
            ratio = statistics.median(r / f for r, f in zip(runtime, folded))
            name = "forward_dynamics_kernel" if kernel == "forward_dynamics" else kernel
            ops = [compiled[a]["operations"][name] for a in (base, arm)]
            out[base][kernel] = {"ratio": ratio, "runtime_ns": spread(runtime),
                                 "folded_ns": spread(folded), "runtime_operations": ops[0],
                                 "folded_operations": ops[1], "rounds": len(runtime)}
            rows.append([base, kernel, f"{100 * (ratio - 1):+.1f} %",
                         f"{statistics.median(runtime):.0f} / {statistics.median(folded):.0f}",
                         f"{min(runtime):.0f} / {min(folded):.0f}",
                         f"{ops[0]} / {ops[1]} ({100 * (ops[0] / ops[1] - 1):+.1f} %)"])
    table("The payload as runtime parameters (the default build) against every value folded "
          "(runtime: []): the median over interleaved rounds of the time ratio",
          ["arm", "kernel", "overhead", "median ns runtime / folded", "fastest ns",
           "operations runtime / folded"], rows)
    return out


# -- operation counts against CasADi's own AD graph -------------------------------------------

def bench_operations(arms=("paper (7)", "five_joint (14)", "six_joint (24)")):
    import casadi as ca
    import flexarm
    rows, results = [], {}
    work = Path(tempfile.mkdtemp(prefix="flexarm-bench-operations-"))

    def count(f):
        arithmetic = 0
        for k in range(f.n_instructions()):
            if f.instruction_id(k) not in (ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST):
                arithmetic += 1
        return arithmetic

    for arm in arms:
        spec = flexarm.load_spec(ARMS[arm])
        made = flexarm.generate(spec, work / spec.name, real="double")
        model = made.model
        sx = model.sx
        q, qd, T = sx.q, sx.qd, sx.T
        p = ca.gradient(T, qd)
        casadi_M = count(ca.Function("M", [q], [ca.hessian(T, qd)[0]]))
        casadi_h = count(ca.Function("h", [q, qd], [ca.jtimes(p, q, qd) - ca.gradient(T, q)]))
        christoffel_h = count(ca.Function("hC", [q, qd], [sx.C @ qd]))
        ours = {k.name: k.n_operations for k in made.kernels.kernels}
        results[arm] = {"mass_matrix": ours["mass_matrix"], "casadi_hessian_M": casadi_M,
                        "bias": ours["bias"], "casadi_ad_h": casadi_h, "christoffel_C_qd": christoffel_h}
        rows.append([arm, ours["mass_matrix"], casadi_M, ours["bias"], casadi_h, christoffel_h])
    table("Arithmetic operations per call (after CSE) against CasADi's own AD graph of the same T",
          ["arm", "M", "CasADi hessian(T)", "h", "CasADi AD of T", "C(q,qd) qd (Christoffel)"], rows)
    return results


# -- Pinocchio peer -----------------------------------------------------------------------------

# Pinocchio's algorithm -> flexarm's kernel computing the same (the harness times them in turn)
PINOCCHIO_PEERS = {"crba": "mass_matrix", "nonLinearEffects": "bias", "aba": "forward_dynamics",
                   "computeJointTorqueRegressor": "rigid_regressor"}


def pinocchio_chain(spec):
    """The spec's rigid chain as bench/harness/pinocchio_3r.cpp builds it in Pinocchio (one body
    per spec body): {"joints": [(name, placement x, y in the parent joint's frame)], "armature":
    [rotor inertia], "bodies": [(joint appended to, 1-based, 0 the universe; mass, centre of mass
    x, y, inertia about it, placement x, y in the joint's frame)]}, in chain order."""
    from flexarm.spec import FlexibleBody, Joint
    joints, armature, bodies = [], [], []
    offset, k = np.zeros(2), 0

    def body(m, c, inertia):
        com = np.array(c) / m
        bodies.append((k, [m, com[0], com[1], inertia - m * com @ com, offset[0], offset[1]]))

    for e in spec.chain:
        if isinstance(e, Joint):
            k += 1
            joints.append((e.name, [offset[0], offset[1]]))
            offset = np.zeros(2)
            armature.append(e.rotor_inertia)
            continue
        if isinstance(e, FlexibleBody):
            m, c, inertia, attach = e.mass, (e.mass * e.length / 2, 0.0), e.mass * e.length ** 2 / 3, (e.length, 0.0)
        else:
            m, c, inertia, attach = e.mass, (e.first_moment, e.first_moment_y), e.inertia, e.attachment
        if k > 0 and m > 0:
            body(m, c, inertia)
        offset = offset + np.array(attach)
    p = spec.payload
    if p.mass > 0:
        body(p.mass, (p.first_moment, p.first_moment_y), p.inertia)
    return {"joints": joints, "armature": armature, "bodies": bodies}


def bench_pinocchio(calls, repeats, work):
    """Pinocchio's C++ algorithms on the paper's arm held rigid (built from the spec, against
    the pin wheel) and flexarm's emitted C kernels of the same arm, timed alternately in one
    process (bench/harness/pinocchio_3r.cpp). Returns ({timing: spread}, {Pinocchio algorithm:
    median over rounds of the ratio Pinocchio / flexarm})."""
    import cmeel
    import flexarm
    prefix = Path(cmeel.__file__).resolve().parents[1] / "cmeel.prefix"
    spec = flexarm.load_spec(ARMS["paper rigid 3R (3)"])
    out = flexarm.generate(spec, work / "pinocchio", real="double").outdir
    chain = pinocchio_chain(spec)
    write_bench_config(out, spec.name, f"{spec.name}_model.h",
                       {"BENCH_CALLS": f"{calls}L", "BENCH_ROUNDS": repeats,
                        "BENCH_JOINTS": len(chain["joints"]), "BENCH_BODIES": len(chain["bodies"])},
                       [("char *const bench_joint_name[BENCH_JOINTS]", [n for n, _ in chain["joints"]]),
                        ("double bench_joint_offset[BENCH_JOINTS][2]", [x for _, x in chain["joints"]]),
                        ("double bench_armature[BENCH_JOINTS]", chain["armature"]),
                        ("int bench_body_joint[BENCH_BODIES]", [j for j, _ in chain["bodies"]]),
                        ("double bench_body[BENCH_BODIES][6]", [b for _, b in chain["bodies"]])])
    compile_model(out, spec.name)
    flags = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
             "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
             "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", "-DNDEBUG"]
    subprocess.run(["g++", "-std=c++17", "-O3", *flags, "-I", str(prefix / "include"),
                    "-I", str(prefix / "include" / "eigen3"), "-I", str(out),
                    str(HARNESS_DIR / "pinocchio_3r.cpp"), str(out / "model.o"), "-o",
                    str(out / "pinocchio"), "-L", str(prefix / "lib"), "-lpinocchio_default",
                    f"-Wl,-rpath,{prefix / 'lib'}"], check=True)
    lines = subprocess.run([str(out / "pinocchio")], check=True, capture_output=True, text=True).stdout
    rounds = {}
    for line in lines.splitlines():
        r, name, ns = line.split()
        rounds.setdefault(name, {})[int(r)] = float(ns)
    timings = {name: spread(list(v.values())) for name, v in rounds.items()}
    ratios = {peer: statistics.median(rounds[peer][r] / rounds["flexarm_" + ours][r]
                                      for r in rounds[peer])
              for peer, ours in PINOCCHIO_PEERS.items()}
    return timings, ratios


# -- closed loop ------------------------------------------------------------------------------

def median_run(model, scenario, backend, duration, repeats, forward_dynamics="auto"):
    """The run of median wall time among `repeats` identical runs."""
    from flexarm.sim.run import simulate
    runs = sorted((simulate(model, scenario, backend, duration=duration,
                            forward_dynamics=forward_dynamics) for _ in range(repeats)),
                  key=lambda r: r.wall_time_s)
    return runs[len(runs) // 2]


# the closed loop's configurations, (label, forward dynamics route, integrator, substeps): the
# previous release's (the mass matrix, RK4 at 1 kHz), each change alone, and both (the default)
CLOSED_LOOP_CONFIGURATIONS = (
    ("mass matrix, RK4 x 5 (the previous release)", "mass_matrix", "rk4", 5),
    ("articulated, RK4 x 5", "articulated", "rk4", 5),
    ("mass matrix, DOP853 x 1", "mass_matrix", "dop853", 1),
    ("articulated, DOP853 x 1 (the scenarios' default)", "auto", "dop853", 1),
)


def bench_closed_loop(quick):
    """The paper's experiments in closed loop: each configuration of CLOSED_LOOP_CONFIGURATIONS,
    its real-time factor (median of 5 runs, C backend) and its tip path against the same run with
    a 4x finer plant step (the accuracy goal: within 1e-9 m, as RK4's 1 kHz step); the Python
    backend of the default once."""
    import dataclasses
    import flexarm
    from flexarm.sim.run import simulate
    from flexarm.spec.scenario import load_scenario
    model = flexarm.derive(flexarm.load_spec(ARMS["paper (7)"]))
    rows, results = [], {}
    for name in ("paper_fixed",) if quick else ("paper_fixed", "paper_adaptive"):
        scenario = load_scenario(ROOT / "robot_specs" / "scenarios" / f"{name}.yaml")
        for label, route, integrator, substeps in CLOSED_LOOP_CONFIGURATIONS:
            variant = dataclasses.replace(scenario, integrator=integrator, substeps=substeps)
            finer = dataclasses.replace(variant, substeps=4 * substeps)
            simulate(model, variant, "c", duration=1.0, forward_dynamics=route)   # build, warm up
            run = median_run(model, variant, "c", None, 1 if quick else 5, route)
            fine = simulate(model, finer, "c", forward_dynamics=route)
            simulated = len(run.t) * run.setup.dt
            factor = simulated / run.wall_time_s
            tip = float(np.max(np.abs(run["rho"][:, :2] - fine["rho"][:, :2])))
            calls = substeps * {"rk4": 4, "dop853": 12}[integrator]
            results[f"{name}: {label}"] = {
                "scenario": name, "forward_dynamics": route, "integrator": integrator,
                "substeps": substeps, "dynamics_calls_per_sample": calls, "simulated_s": simulated,
                "wall_s": run.wall_time_s, "realtime_factor": factor,
                "ns_per_sample": run.wall_time_s / len(run.t) * 1e9,
                "max_tip_deviation_from_4x_finer_m": tip, "default": route == "auto"}
            rows.append([name, label, calls, f"{run.wall_time_s / len(run.t) * 1e6:.2f} us",
                         f"{factor:.0f}x", f"{tip:.1e}"])
        if not quick:
            simulate(model, scenario, "python", duration=0.5)
            run = median_run(model, scenario, "python", 2.0, 1)
            factor = len(run.t) * run.setup.dt / run.wall_time_s
            results[f"{name}: python backend"] = {"realtime_factor": factor, "simulated_s": 2.0}
            rows.append([name, "the default, Python backend", "", "", f"{factor:.1f}x", ""])
    table(f"Closed loop: the paper's experiments (200 Hz control, C backend, median of "
          f"{1 if quick else 5} runs): each change alone and both",
          ["scenario", "forward dynamics, plant integrator x steps a period", "dynamics calls a sample",
           "per sample", "real-time factor", "tip vs a 4x finer step (m)"], rows)
    return results


def bench_forward_dynamics(quick):
    """Per bundled arm: the route `flexarm generate` picks and both routes' operations, and how
    closely they agree: their emitted kernels run in 34-digit arithmetic at random states (the
    algebra, apart from M's conditioning) and, in double, the recursion's residual
    |M qdd - f| / (|M| |qdd| + |f|)."""
    import casadi as ca
    import mpmath
    import flexarm
    from flexarm.lower.kernels import evaluate
    from flexarm.lower.lower import forward_dynamics_expression, forward_dynamics_kernels
    from flexarm.model.forward_dynamics import ROUTES, generalized_forces
    functions = {k: getattr(mpmath, k) for k in ("sqrt", "sin", "cos", "tan", "exp", "log",
                                                 "atan", "asin", "acos", "atan2")}
    specs = sorted((ROOT / "robot_specs").glob("*.yaml"))
    if quick:
        specs = [p for p in specs if p.stem in ("canterbury_arm", "planar_2r", "two_link_flexible")]
    rows, results = [], {}
    for path in specs:
        model = flexarm.derive(flexarm.load_spec(path))
        sx = model.sx_runtime
        lowered = forward_dynamics_kernels(model)
        ops = {r: k.n_operations for r, k in lowered.items()}
        qdd, _ = forward_dynamics_expression(model, "articulated")
        f = ca.Function("f", [sx.P, sx.q, sx.qd, sx.tau], [qdd, sx.M, generalized_forces(sx, model.nj, model.ne)])
        rng = np.random.default_rng(0)
        exact, residual, cond = 0.0, 0.0, 0.0
        for _ in range(2):
            args = [np.asarray(model.runtime_defaults, float),
                    np.r_[rng.uniform(-np.pi, np.pi, model.nj), 0.02 * rng.standard_normal(model.ne)],
                    rng.standard_normal(model.n), 3 * rng.standard_normal(model.nj)]
            with mpmath.workdps(34):
                a, m = (evaluate(lowered[r], args, mpmath.mpf, functions)[0] for r in ROUTES)
                exact = max(exact, float(max(abs(x - y) for x, y in zip(a, m)) / max(abs(y) for y in m)))
            x, M, rhs = (np.array(v, float) for v in f(*args))
            x, rhs = x.ravel(), rhs.ravel()
            residual = max(residual, np.linalg.norm(M @ x - rhs, np.inf) / (
                np.linalg.norm(M, np.inf) * np.linalg.norm(x, np.inf) + np.linalg.norm(rhs, np.inf)))
            cond = max(cond, np.linalg.cond(M))
        chosen = min(ops, key=lambda r: (ops[r], ROUTES.index(r)))
        results[path.stem] = {"n": model.n, "operations": ops, "route": chosen,
                              "max_relative_difference_34_digits": exact,
                              "max_residual_double": float(residual), "max_cond_M": float(cond)}
        rows.append([f"{path.stem} ({model.n})", chosen, f"{ops['articulated']} / {ops['mass_matrix']}",
                     f"{exact:.1e}", f"{residual:.1e}", f"{cond:.0e}"])
    table("Forward dynamics routes of every bundled arm: the route flexarm generate picks, the "
          "operations of each, their agreement in 34-digit arithmetic and the recursion's "
          "residual in double", ["arm (coordinates)", "picked", "operations articulated / mass matrix",
                                "difference (34 digits)", "residual (double)", "cond(M)"], rows)
    return results


# -- FMUs -------------------------------------------------------------------------------------

FMU_SCENARIOS = {"paper_fixed": "canterbury_arm", "paper_adaptive": "canterbury_arm",
                 "paper_pickup": "canterbury_arm", "spatial_fixed": "spatial_3dof",
                 "spatial_adaptive": "spatial_3dof", "ur5_pose": "ur5_flexible"}


def _median_wall(run, repeats):
    walls = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        walls.append(time.perf_counter() - start)
    return statistics.median(walls)


def bench_fmu(quick):
    """Each FMU's size and FMPy's run time: the Co-Simulation FMU of every bundled scenario
    against `flexarm simulate` of the same scenario (C backend), and the Model Exchange FMU of
    every bundled arm under FMPy's CVode (1 s from the arm's start at rest, no torque)."""
    import fmpy
    import flexarm
    from flexarm.fmu import build_fmu, write_fmu
    from flexarm.sim.run import simulate
    from flexarm.spec.scenario import load_scenario

    work = Path(tempfile.mkdtemp(prefix="flexarm-bench-fmu-"))
    repeats = 1 if quick else 3
    scenarios = {"paper_fixed": "canterbury_arm"} if quick else FMU_SCENARIOS
    models, rows, results = {}, [], {"co_simulation": {}, "model_exchange": {}}
    for name, arm in scenarios.items():
        model = models.setdefault(arm, flexarm.derive(flexarm.load_spec(ROOT / "robot_specs" / f"{arm}.yaml")))
        scenario = load_scenario(ROOT / "robot_specs" / "scenarios" / f"{name}.yaml")
        simulate(model, scenario, duration=1.0)                  # build and warm up
        ours = statistics.median(simulate(model, scenario).wall_time_s for _ in range(repeats))
        for version in ("2", "3"):
            path = write_fmu(build_fmu(model, "cs", version, scenario), work / f"{name}_{version}.fmu")
            dt = 1 / scenario.sample_rate
            wall = _median_wall(lambda: fmpy.simulate_fmu(str(path), stop_time=scenario.duration,
                                                          output_interval=dt, output=["tip.x"]),
                                repeats)
            size = path.stat().st_size
            results["co_simulation"][f"{name} fmi{version}"] = {
                "arm": arm, "bytes": size, "simulated_s": scenario.duration, "fmpy_wall_s": wall,
                "flexarm_simulate_run_wall_s": ours}
            rows.append([name, f"FMI {version}.0", f"{size / 1024:.0f} KiB", f"{scenario.duration:g} s",
                         f"{wall:.3f} s", f"{ours:.3f} s", f"{wall / ours:.2f}"])
    table(f"Co-Simulation FMUs (the closed loop of each scenario) stepped by FMPy {fmpy.__version__} "
          "at the control rate (the whole simulate_fmu: unpack, load, step, record one output), "
          f"against flexarm simulate's C run of the same scenario, median of {repeats}",
          ["scenario", "FMI", "size", "simulated", "FMPy wall", "simulate's run", "ratio"], rows)
    rows = []
    arms = ["canterbury_arm"] if quick else sorted(p.stem for p in (ROOT / "robot_specs").glob("*.yaml"))
    for arm in arms:
        model = models.setdefault(arm, flexarm.derive(flexarm.load_spec(ROOT / "robot_specs" / f"{arm}.yaml")))
        path = write_fmu(build_fmu(model, "me", "2"), work / f"{arm}_me.fmu")
        wall = _median_wall(lambda: fmpy.simulate_fmu(str(path), stop_time=1.0, output_interval=1e-3,
                                                      output=["tip.x"]), repeats)
        results["model_exchange"][arm] = {"bytes": path.stat().st_size, "states": 2 * model.n,
                                          "fmpy_cvode_wall_s_per_simulated_s": wall}
        rows.append([arm, 2 * model.n, f"{path.stat().st_size / 1024:.0f} KiB", f"{wall:.3f} s"])
    table("Model Exchange FMUs (the plant, FMI 2.0) under FMPy's CVode (rtol 1e-6, 1 ms output "
          f"interval), 1 s from rest without torque, median of {repeats}",
          ["arm", "states", "size", "FMPy wall"], rows)
    return results


# -- goals ------------------------------------------------------------------------------------

def goals(r):
    gen, c = r["generation"], r["emitted_c"]
    ops = r["operations"]
    out = []

    def goal(text, value, target, ok):
        out.append({"goal": text, "measured": value, "target": target, "met": bool(ok)})

    paper_gen = gen["paper (7)"]["seconds"]["median"]
    goal("generation, paper's arm", f"{paper_gen:.2f} s", "<= 5 s", paper_gen <= 5)
    s = r["startup"]
    for key, text in (("generate paper warm", "`flexarm generate` of the paper's arm, fresh process, warm cache"),
                      ("generate planar_4f warm", "`flexarm generate` of a 4-joint flexible arm (12), fresh process, warm cache"),
                      ("help", "`flexarm --help`, fresh process"),
                      ("check", "`flexarm check` of the pendulum, fresh process")):
        wall, target = s[key]["median"], startup.GOALS[key]
        cold = s.get(key.replace("warm", "cold"), {}).get("median") if "warm" in key else None
        goal(text, f"{wall:.2f} s" + (f" ({cold:.2f} s with an empty cache)" if cold else ""),
             f"<= {target:g} s", wall <= target)
    big = gen["six_joint (33)"]["seconds"]["median"]
    goal("generation, 33-coordinate arm", f"{big:.2f} s", "<= 60 s", big <= 60)
    ratio = gen["ratio_pydy_over_flexarm_4r"]
    goal("generation, rigid 4R vs PyDy", f"{ratio:.1f}x faster", ">= 20x", ratio >= 20)
    ns = {arm: {k: v["median"] for k, v in c[arm]["ns"].items()} for arm in c}
    if "pinocchio_ratios" in r:
        m_ratio, h_ratio = r["pinocchio_ratios"]["crba"], r["pinocchio_ratios"]["nonLinearEffects"]
        goal("rigid 3R M vs Pinocchio crba", f"{m_ratio:.1f}x faster", ">= 5x", m_ratio >= 5)
        goal("rigid 3R h vs Pinocchio nonLinearEffects", f"{h_ratio:.1f}x faster", ">= 5x", h_ratio >= 5)
    paper = ns["paper (7)"]
    fastest = {arm: {k: v["min"] for k, v in c[arm]["ns"].items()} for arm in c}

    def timed(arm, name):   # goals are judged on the median; the fastest run is shown beside it
        return f"{ns[arm][name]:.0f} ns (fastest run {fastest[arm][name]:.0f})"

    goal("paper's arm M", timed("paper (7)", "mass_matrix"), "<= 150 ns", paper["mass_matrix"] <= 150)
    goal("paper's arm h", timed("paper (7)", "bias"), "<= 100 ns", paper["bias"] <= 100)
    goal("paper's arm forward dynamics", timed("paper (7)", "forward_dynamics"), "<= 400 ns",
         paper["forward_dynamics"] <= 400)
    h24 = ns["six_joint (24)"]["bias"]
    goal("24-coordinate arm h", timed("six_joint (24)", "bias"), "<= 500 ns", h24 <= 500)
    worst = max(ops[a]["bias"] / ops[a]["casadi_ad_h"] for a in ops)
    goal("h operations vs CasADi's AD of T", f"{worst:.2f}x at worst", "<= 1x", worst <= 1.0)
    slower = max(("control_step_fixed", "control_step_adaptive"), key=paper.get)
    goal("controller step, paper's arm", timed("paper (7)", slower), "<= 2000 ns", paper[slower] <= 2000)
    for arm, kernels in r["runtime_overhead"].items():
        worst = max(kernels, key=lambda k: kernels[k]["ratio"])
        ratio = kernels[worst]["ratio"]
        goal(f"{arm}: runtime payload vs folded, worst of M, h, forward dynamics",
             f"{100 * (ratio - 1):+.1f} % ({worst})", "<= +10 %", ratio <= 1.10)
    default = {k: v for k, v in r["closed_loop"].items() if v.get("default")}
    rtf = min(v["realtime_factor"] for v in default.values())
    tip = max(v["max_tip_deviation_from_4x_finer_m"] for v in default.values())
    goal("closed loop in C, the paper's experiments", f"{rtf:.0f}x real time, tip within "
         f"{tip:.1e} m of a 4x finer step", ">= 1000x, within 1e-9 m", rtf >= 1000 and tip <= 1e-9)
    slowest = max(c[a]["compile_seconds"] for a in c)
    goal("compile time of the largest model", f"{slowest:.1f} s", "<= 30 s", slowest <= 30)
    out.extend(forward_dynamics_goals(r))
    table("Goals", ["goal", "measured", "target", "met"],
          [[g["goal"], g["measured"], g["target"], "yes" if g["met"] else "NO"] for g in out])
    return out


def forward_dynamics_goals(r):
    """The goals of the second performance round (the recursion, its crossover, the peers, the
    embedded budget), each {goal, measured, target, met}."""
    out = []

    def goal(text, value, target, ok):
        out.append({"goal": text, "measured": value, "target": target, "met": bool(ok)})

    fd = r["forward_dynamics"]
    worst = max(v["max_relative_difference_34_digits"] for v in fd.values())
    goal("recursive forward dynamics = the mass-matrix route, every bundled arm",
         f"{worst:.1e} relative (34-digit arithmetic), residual in double "
         f"{max(v['max_residual_double'] for v in fd.values()):.0e}", "<= 1e-10", worst <= 1e-10)
    cross = r.get("crossover")
    if cross:
        rows = cross["rows"]
        ns = [row["n"] for row in rows]
        agree = sum((min(row["operations"], key=row["operations"].get)
                     == min(row["ns"], key=row["ns"].get)) for row in rows)
        close = all(max(row["ns"].values()) / min(row["ns"].values()) < 1.15 for row in rows
                    if min(row["operations"], key=row["operations"].get) != min(row["ns"], key=row["ns"].get))
        kinds = sorted({row["kind"] for row in rows})
        modes = sorted({row["modes"] for row in rows})
        goal("crossover published (bench/crossover.json, the README's table and figure)",
             f"{len(rows)} chains, n = {min(ns)}-{max(ns)}, {' and '.join(kinds)}, modes "
             f"{modes[0]}-{modes[-1]}", "n from 4 to >= 60, planar and spatial, 1-4 modes",
             min(ns) <= 4 and max(ns) >= 60 and kinds == ["planar", "spatial"] and modes == [1, 2, 3, 4])
        goal("the emitter's pick (fewer operations) is the faster route", f"{agree} of {len(rows)} "
             "crossover chains" + ("; the others within 15 % in time" if close else ""),
             "the faster route, or one within 15 %", close)
    casadi = r.get("casadi")
    if casadi:
        ratios = [(v[k]["ratio"], f"{arm} {k}") for arm, v in casadi["arms"].items()
                  for k in ("mass_matrix", "bias", "forward_dynamics") if k in v]
        low = min(ratios)
        goal("M, h, forward dynamics vs CasADi's C code of the same SX, every bundled arm",
             f"{low[0]:.2f}x at worst ({low[1]})", ">= 1.5x faster", low[0] >= 1.5)
    spatial = r.get("pinocchio_spatial")
    if spatial:
        for text, value, target, ok in spatial["goals"]:
            goal(text, value, target, ok)
    emb = r.get("embedded")
    if emb:
        text = emb.get("text_bytes_linked") or emb["text_bytes_objects"]
        goal("Cortex-M4F float build of the paper's arm: text", f"{text / 1024:.1f} KiB "
             "(control_step and what it reaches, linked)", "<= 48 KB", text <= 48 * 1024)
        goal("Cortex-M4F: stack of control_step's deepest call chain",
             f"{emb['stack_bytes']} B ({emb['stack_bytes_without_libraries']} B without libm)",
             "<= 1 KB", emb["stack_bytes"] <= 1024)
        count = emb.get("instructions_per_control_step")
        goal("Cortex-M4F: cost of control_step", f"{count} instructions (qemu)" if count else
             f"{emb['operations']} operations (no simulator)", "an instruction-set simulator's "
             "count, else the operation count", True)
    return out


def machine():
    cpu = ""
    try:
        cpu = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name"))
    except (OSError, StopIteration):
        cpu = platform.processor()
    import casadi
    import sympy
    cc = subprocess.run([CC, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    versions = {"python": platform.python_version(), "numpy": np.__version__, "sympy": sympy.__version__,
                "casadi": casadi.__version__, "cc": cc}
    try:
        import pinocchio
        versions["pinocchio"] = pinocchio.__version__
    except ImportError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "platform": platform.platform(), "versions": versions}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smoke test: fewer repeats and calls")
    parser.add_argument("--output", default=str(ROOT / "bench" / "results.json"))
    args = parser.parse_args(argv)
    repeats, calls = (1, 20000) if args.quick else (7, 200000)
    start = time.perf_counter()
    results = {"machine": machine(), "quick": args.quick}
    print(f"flexarm benchmarks on {results['machine']['cpu']} ({results['machine']['cores']} cores)"
          + (" -- quick smoke run" if args.quick else ""))
    results["generation"] = bench_generation(1 if args.quick else 5)
    results["startup"] = startup.bench_startup(args.quick)
    compiled, binaries, work = build_emitted_c(calls, QUICK_ARMS if args.quick else tuple(ARMS),
                                               OVERHEAD_ARMS[:1] if args.quick else OVERHEAD_ARMS)
    pairs = [a for a in binaries if a.endswith(FOLDED)]
    timings = run_round_robin({a: b for a, b in binaries.items() if a not in pairs}, repeats)
    results["emitted_c"] = report_emitted_c({a: compiled[a] for a in timings}, timings, calls,
                                            repeats)
    # the runtime-parameter pairs back to back, three times the rounds: a few per cent to see
    overhead = run_round_robin({a: binaries[n] for p in pairs
                                for a, n in ((p.removesuffix(FOLDED), p.removesuffix(FOLDED)),
                                             (p, p))}, 3 * repeats)
    results["runtime_overhead"] = runtime_overhead(overhead, compiled)
    results["operations"] = bench_operations(("paper (7)",) if args.quick else
                                             ("paper (7)", "five_joint (14)", "six_joint (24)"))
    if not args.quick:
        results["pinocchio"], results["pinocchio_ratios"] = bench_pinocchio(calls, 3 * repeats, work)
        pin, ratios = results["pinocchio"], results["pinocchio_ratios"]
        table("Rigid 3R (the paper's arm held rigid): emitted C against Pinocchio (C++, -O3), ns, "
              "timed alternately in one process",
              ["quantity", "flexarm", "Pinocchio", "ratio (median over rounds)"],
              [[ours, f"{pin['flexarm_' + ours]['median']:.0f}", f"{peer} {pin[peer]['median']:.0f}",
                f"{ratios[peer]:.1f}x"] for peer, ours in PINOCCHIO_PEERS.items()])
    else:
        print("\n(quick: the Pinocchio C++ harness (a 50 s build) and the large arms' C timings are "
              "left out)")
    results["forward_dynamics"] = bench_forward_dynamics(args.quick)
    results["casadi"] = casadi_peer.bench_casadi_codegen(
        calls, 3 * repeats, casadi_peer.QUICK_ARMS if args.quick else None)
    if not args.quick:
        results["pinocchio_spatial"] = pinocchio_spatial.bench_pinocchio_spatial(calls, 3 * repeats, work)
    results["closed_loop"] = bench_closed_loop(args.quick)
    results["fmu"] = bench_fmu(args.quick)
    results["embedded"] = embedded.bench_embedded(args.quick)
    if args.quick:   # a few small chains, to show the script runs; the full sweep is its own run
        results["crossover"] = crossover.run(quick=True)
    elif crossover.RESULTS.exists():
        results["crossover"] = json.loads(crossover.RESULTS.read_text())
        print(f"\n(the crossover: {crossover.RESULTS.relative_to(ROOT)}, written by "
              "python bench/crossover.py)")
    if not args.quick:
        results["goals"] = goals(results)
    results["bench_seconds"] = time.perf_counter() - start
    Path(args.output).write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    print(f"\nwrote {args.output} ({results['bench_seconds']:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
