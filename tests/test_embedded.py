"""Embedded targets: `--real float` emits single precision throughout (proved by -Wdouble-promotion),
the paper's arm cross-compiles for a Cortex-M4F with arm-none-eabi-gcc (installed by .ci/run) with
bounded stack use, and the float build tracks the double build in closed loop."""
from __future__ import annotations

import re
import shutil
import subprocess
from functools import lru_cache

import numpy as np
import pytest

from helpers import STRICT, closed_loop_driver, generate
from helpers import model_of

CORTEX_M4 = ["-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"]
PAPER_ALPHA = ["link2.m", "link3.m", "link1.Izz", "link2.Izz", "link3.Izz", "link2.mx", "link3.mx",
               "rotor1.I", "rotor2.I", "rotor3.I"]
PAPER_GAMMA = [14, 10, 8, 0.7, 0.05, 15, 1, 8, 7, 2]
FLOAT_AGREEMENT = 1e-4


@lru_cache(maxsize=None)
def build(root, real):
    m = model_of("canterbury_arm")
    made = generate(m, f"{root}/canterbury_{real}", real=real)
    out, ks = made.outdir, made.kernels
    (out / "driver.c").write_text(closed_loop_driver(ks, real, PAPER_ALPHA, PAPER_GAMMA))
    exe = out / "driver"
    flags = ["-Wdouble-promotion"] if real == "float" else []
    subprocess.run(["cc", *STRICT, *flags, "-I", str(out), str(out / "driver.c"),
                    str(out / "canterbury_arm_model.c"), str(out / "canterbury_arm_control.c"),
                    "-o", str(exe), "-lm"], check=True, capture_output=True, text=True)
    return out, exe


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return str(tmp_path_factory.mktemp("embedded"))


def run(exe, mode, duration):
    out = subprocess.run([str(exe), str(mode), str(duration)], check=True, capture_output=True,
                         text=True).stdout
    return np.array([[float(v) for v in line.split()] for line in out.splitlines()])


@pytest.mark.parametrize("mode,duration", [(0, 6.0), (2, 6.0)], ids=["fixed", "adaptive"])
def test_float_build_tracks_the_double_build_in_closed_loop(root, mode, duration):
    _, exe_d = build(root, "double")
    _, exe_f = build(root, "float")
    d, f = run(exe_d, mode, duration), run(exe_f, mode, duration)
    assert d.shape == f.shape and d.shape[0] == int(duration / 0.005)
    nj = 3
    tau_d, tau_f = d[:, 1:1 + nj], f[:, 1:1 + nj]
    # per joint, relative to that joint's peak torque over the run
    error = np.abs(tau_f - tau_d).max(axis=0) / np.abs(tau_d).max(axis=0)
    assert np.all(error < FLOAT_AGREEMENT), error
    angles_d, angles_f = d[:, 1 + nj:1 + 2 * nj], f[:, 1 + nj:1 + 2 * nj]
    assert np.abs(angles_f - angles_d).max() / np.abs(angles_d).max() < FLOAT_AGREEMENT


def test_float_sources_have_no_double_arithmetic(root):
    out, _ = build(root, "float")
    for name in ("canterbury_arm_model.c", "canterbury_arm_control.c"):
        subprocess.run(["cc", *STRICT, "-Wdouble-promotion", "-Wfloat-conversion", "-I", str(out), "-c",
                        str(out / name), "-o", str(out / (name + ".o"))], check=True, capture_output=True,
                       text=True)
        text = (out / name).read_text()
        assert "double" not in text.replace("(double)", "")


def cross_compiler():
    path = shutil.which("arm-none-eabi-gcc")
    assert path, "arm-none-eabi-gcc is missing: .ci/run installs Debian's gcc-arm-none-eabi"
    return path


def test_paper_arm_cross_compiles_for_cortex_m4(root):
    out, _ = build(root, "float")
    gcc = cross_compiler()
    objects = []
    for name in ("canterbury_arm_model.c", "canterbury_arm_control.c"):
        obj = out / (name[:-2] + ".arm.o")
        subprocess.run([gcc, *CORTEX_M4, *STRICT, "-Wdouble-promotion", "-fstack-usage",
                        "-I", str(out), "-c", str(out / name), "-o", str(obj)],
                       check=True, capture_output=True, text=True, cwd=out)
        objects.append(obj)
    usage = {}
    for su in out.glob("*.arm.su"):
        for line in su.read_text().splitlines():
            where, size, kind = line.split("\t")
            usage[where.rsplit(":", 1)[-1]] = (int(size), kind)
    assert usage, "no stack-usage report"
    assert all(kind == "static" for _, kind in usage.values()), usage   # no VLA, no alloca
    worst = max(size for size, _ in usage.values())
    assert worst < 8192, usage
    sizes = subprocess.run([gcc.replace("gcc", "size"), *map(str, objects)], check=True,
                           capture_output=True, text=True).stdout
    assert re.search(r"canterbury_arm_control\.arm\.o", sizes)
