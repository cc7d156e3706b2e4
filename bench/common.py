"""What the benchmark scripts share (bench/run.py and its sections in their own files): the
compiler, the harness folder, the spread of repeated timings, the printed tables, the C
initialisers and bench_config.h a harness reads, the round robin of harness runs, the compile of
an emitted model."""
from __future__ import annotations

import json
import os
import statistics
import subprocess
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CC = os.environ.get("CC", "cc")


def spread(values):
    return {"median": statistics.median(values), "min": min(values), "max": max(values), "n": len(values)}


def table(title, header, rows):
    print(f"\n{title}")
    widths = [max(len(str(h)), *(len(str(r[i])) for r in rows)) for i, h in enumerate(header)]
    print("  " + "  ".join(str(h).ljust(w) for h, w in zip(header, widths)))
    for r in rows:
        print("  " + "  ".join(str(c).ljust(w) for c, w in zip(r, widths)))


HARNESS_DIR = ROOT / "bench" / "harness"   # the C and C++ timing harnesses, read by the compiler
SETS = 64   # sample states per harness (a power of two: the harnesses index them by a mask)


def c_initialiser(value) -> str:
    """A C initialiser of `value`: a number, a string, or nested sequences of them (one row a
    line at the outer level). Floats print by repr, which reads back as the same double."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))   # numpy 2 would print np.float64(...)
    rows = [c_initialiser(v) for v in value]
    if any(isinstance(v, (list, tuple, np.ndarray)) for v in value):
        return "{\n    " + ",\n    ".join(rows) + "}"
    return "{" + ", ".join(rows) + "}"


def write_bench_config(out, name, header, defines, arrays):
    """out/bench_config.h, the per-arm values of a harness in bench/harness/: the arm's prefixes
    (BENCH_ARM, BENCH_ARM_UPPER, for its token-pasting ARM(name) and ARM_MACRO(name)), the
    header to include (BENCH_HEADER), `defines` {macro: value} and `arrays`
    [(declaration, value)] as static const initialisers."""
    lines = [f"/* bench_config.h: written by bench/run.py for the arm {name}; read by the harness",
             "   in bench/harness/ compiled with -I this folder. */",
             "#ifndef BENCH_CONFIG_H", "#define BENCH_CONFIG_H", "",
             f"#define BENCH_ARM {name}", f"#define BENCH_ARM_UPPER {name.upper()}",
             f"#define BENCH_HEADER {json.dumps(header)}"]
    lines += [f"#define {macro} {value}" for macro, value in defines.items()]
    for declaration, value in arrays:
        lines += ["", f"static const {declaration} = {c_initialiser(value)};"]
    lines += ["", "#endif", ""]
    (Path(out) / "bench_config.h").write_text("\n".join(lines))


def run_round_robin(binaries, repeats):
    """{name: {timing: [ns per repeat]}} of C/C++ timing harnesses (each prints `name ns` lines
    for one repeat), run in turn `repeats` times: on a shared machine the load drifts by tens of
    percent over a minute, and interleaving spreads that drift over every arm and peer alike."""
    timings = {name: {} for name in binaries}
    for _ in range(repeats):
        for name, binary in binaries.items():
            lines = subprocess.run([str(binary)], check=True, capture_output=True, text=True).stdout
            for line in lines.splitlines():
                key, ns = line.split()
                timings[name].setdefault(key, []).append(float(ns))
    return timings


def compile_model(out, name) -> float:
    """cc -O2 of the emitted NAME_model.c in `out` into out/model.o; returns the seconds taken."""
    t0 = time.perf_counter()
    subprocess.run([CC, "-std=c99", "-O2", "-c", str(out / f"{name}_model.c"), "-o",
                    str(out / "model.o")], check=True)
    return time.perf_counter() - t0


