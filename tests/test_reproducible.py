"""Byte-identical generation whatever BLAS kernel the machine's CPU selects (issue 27, item 5).

OpenBLAS picks its kernels by CPU when it loads, and OPENBLAS_CORETYPE overrides the pick: two
child processes, one on the Haswell kernels (FMA, AVX2) with OpenBLAS's default threads and one
on the Prescott kernels (SSE3, no FMA) on one thread, each with a fresh FLEXARM_CACHE, generate
the same specs; every file must be the same bytes. The specs: the paper's arm, the two spatial
arms with beams (bending in two planes, twist, foreshortening) and a four-joint arm with
several modes of both hyperbolic families, all damped. A probe first shows that the variable
does change the kernel here (the bits of a few BLAS products differ); where it does not (no
OpenBLAS, another architecture), the test is skipped, since it could show nothing."""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SPECS = [ROOT / "robot_specs" / "canterbury_arm.yaml", ROOT / "robot_specs" / "spatial_3dof.yaml",
         ROOT / "robot_specs" / "spinning_beam.yaml"]

FOUR_JOINT = """\
name: four_joint_arm
chain:
  - joint: {name: j1, rotor_inertia: 0.3}
  - body: {name: hub1, length: 0.06, mass: 2.0, first_moment: 0.06, inertia: 0.004}
  - body:
      name: beam1
      length: 0.6
      mass: 0.35
      flexible: {EI: 80.0, modes: 3, shape: clamped_free, damping_ratio: 0.01}
  - joint: {name: j2, rotor_inertia: 0.2}
  - body:
      name: beam2
      length: 0.5
      mass: 0.25
      flexible: {EI: 50.0, modes: 3, shape: clamped_mass, damping_ratio: 0.02}
  - joint: {name: j3, rotor_inertia: 0.1}
  - body: {name: link3, length: 0.2, mass: 1.0, first_moment: 0.1, inertia: 0.015}
  - joint: {name: j4, rotor_inertia: 0.05}
  - body: {name: wrist, length: 0.08, mass: 0.5, first_moment: 0.02, inertia: 0.0012}
payload: {mass: 3.0, first_moment: 0.15, inertia: 0.04}
"""

# Products of small and medium matrices, dot products and norms: the BLAS calls the model's
# routines made before they were made reproducible; their bits show which kernel ran.
PROBE = """
import hashlib, numpy as np
rng = np.random.default_rng(27)
h = hashlib.sha256()
for n in (3, 6, 40):
    for _ in range(200):
        a, b = rng.standard_normal((n, n)), rng.standard_normal((n, n))
        h.update((a @ b).tobytes())
        h.update(np.array([a[0] @ b[0], np.linalg.norm(a[1])]).tobytes())
print(h.hexdigest())
"""

GENERATE = """
import sys
import flexarm
for spec, out in zip(sys.argv[1::2], sys.argv[2::2]):
    flexarm.generate(spec, out)
"""

# (core type, OpenBLAS threads: None for its default)
KERNELS = (("Haswell", None), ("Prescott", "1"))


def _environment(core, threads, cache):
    env = dict(os.environ, OPENBLAS_CORETYPE=core, FLEXARM_CACHE=str(cache))
    env.pop("OPENBLAS_NUM_THREADS", None)
    if threads is not None:
        env["OPENBLAS_NUM_THREADS"] = threads
    return env


def _probe(core, threads, tmp_path):
    result = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True,
                            env=_environment(core, threads, tmp_path / "probe-cache"), timeout=120)
    return result.stdout.strip() if result.returncode == 0 else None


def _digests(folder: Path) -> dict:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_generation_is_byte_identical_across_blas_kernels(tmp_path):
    probes = [_probe(core, threads, tmp_path) for core, threads in KERNELS]
    if None in probes or probes[0] == probes[1]:
        pytest.skip("OPENBLAS_CORETYPE does not change numpy's BLAS kernel on this machine "
                    f"(probe digests {probes}): nothing to compare")
    four = tmp_path / "four_joint_arm.yaml"
    four.write_text(FOUR_JOINT)
    specs = SPECS + [four]
    children = []
    for core, threads in KERNELS:
        args = []
        for spec in specs:
            args += [str(spec), str(tmp_path / core / Path(spec).stem)]
        # a fresh cache per child: nothing compiled or rendered by the other is reused
        env = _environment(core, threads, tmp_path / f"cache-{core}")
        children.append(subprocess.Popen([sys.executable, "-c", GENERATE, *args], env=env,
                                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True))
    for child, (core, _) in zip(children, KERNELS):
        _, err = child.communicate(timeout=600)
        assert child.returncode == 0, f"generation on the {core} kernels failed:\n{err[-3000:]}"
    (a, _), (b, _) = KERNELS
    for spec in specs:
        name = Path(spec).stem
        left, right = _digests(tmp_path / a / name), _digests(tmp_path / b / name)
        assert left.keys() == right.keys(), name
        differ = sorted(f for f in left if left[f] != right[f])
        assert not differ, (f"{name}: {len(differ)} of {len(left)} files differ between the {a} and "
                            f"{b} kernels: {differ}")
        manifest = json.loads((tmp_path / a / name / "manifest.json").read_text())
        assert set(manifest["files"]) | {"manifest.json"} == set(left)
