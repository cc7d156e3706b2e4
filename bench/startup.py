#!/usr/bin/env python3
"""How long a user waits for a command (issue 27, item 3).

`python bench/startup.py [--quick] [--json FILE]`.

Every command runs in a fresh process (`python -m flexarm ...`, the interpreter's start and every
import included), in turn with its peers so that the machine's drift falls on all alike:

* `flexarm --help` and `flexarm check` of the pendulum (one joint, rigid), against the floor of a
  bare interpreter (`python -c pass`) and of importing the libraries a derivation needs (NumPy and
  CasADi: `python -c "import numpy, casadi"`);
* `flexarm generate` of the paper's arm and of a 4-joint flexible arm (bench/specs/planar_4f.yaml,
  12 coordinates) with a warm cache (the arm generated once before: its lowered kernels, tuned
  default gains and formatted C are read back; the goal's condition) and with a cold one (a
  fresh, empty cache each run: what a changed geometry costs).

The medians are the figures; nothing is asserted here (bench/run.py's goals table judges them).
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

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import ROOT, spread, table  # noqa: E402  (bench/common.py)

PAPER = ROOT / "robot_specs" / "canterbury_arm.yaml"
FOUR_JOINT = ROOT / "bench" / "specs" / "planar_4f.yaml"
SMALL = ROOT / "robot_specs" / "pendulum.yaml"
GOALS = {"help": 0.3, "check": 0.3, "generate paper warm": 1.0, "generate planar_4f warm": 2.0}


def _wall(argv, env) -> float:
    start = time.perf_counter()
    subprocess.run(argv, check=True, cwd=ROOT, env=env, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def bench_startup(quick=False) -> dict:
    repeats = 1 if quick else 7
    work = Path(tempfile.mkdtemp(prefix="flexarm-bench-startup-"))
    warm = dict(os.environ, FLEXARM_CACHE=str(work / "cache"))
    py = [sys.executable]
    flexarm = [*py, "-m", "flexarm"]

    def generate(spec):
        out = work / f"out-{spec.stem}"
        return [*flexarm, "generate", str(spec), "-o", str(out)]

    jobs = {
        "python -c pass": ([*py, "-c", "pass"], False),
        "python -c 'import numpy, casadi'": ([*py, "-c", "import numpy, casadi"], False),
        "help": ([*flexarm, "--help"], False),
        "check": ([*flexarm, "check", str(SMALL)], False),
        "generate paper warm": (generate(PAPER), False),
        "generate planar_4f warm": (generate(FOUR_JOINT), False),
        "generate paper cold": (generate(PAPER), True),
        "generate planar_4f cold": (generate(FOUR_JOINT), True),
    }
    for argv, cold in jobs.values():      # warms the cache (and the OS's file cache) once
        if not cold:
            _wall(argv, warm)
    times = {name: [] for name in jobs}
    for _ in range(repeats):
        for name, (argv, cold) in jobs.items():
            env = dict(os.environ, FLEXARM_CACHE=tempfile.mkdtemp(dir=work)) if cold else warm
            times[name].append(_wall(argv, env))
    results = {name: spread(t) for name, t in times.items()}
    rows = [[name, f"{statistics.median(t):.3f} s", f"{min(t):.3f}-{max(t):.3f}",
             f"<= {GOALS[name]:g} s" if name in GOALS else ""] for name, t in times.items()]
    table(f"Commands in a fresh process, wall time, median of {repeats} (warm: the cache holds the "
          "arm's lowered kernels, tuned gains and formatted C; cold: an empty cache)",
          ["command", "median", "min-max", "goal"], rows)
    return results


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    results = bench_startup(args.quick)
    if args.json:
        Path(args.json).write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
