"""Embedded targets: `--real float` emits single precision throughout (proved by -Wdouble-promotion),
the paper's arm cross-compiles for a Cortex-M4F with arm-none-eabi-gcc (installed by .ci/run) with
bounded stack use, and the float build tracks the double build in closed loop; and the measuring of
bench/embedded.py's embedded budget (stack summed along the call graph, frames from a disassembly)."""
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


# -- the measuring of bench/embedded.py (the budget itself is the benchmark's) ------------------

TINY_A = """
int leaf(volatile int *p);
int deep(int x);
static __attribute__((noinline)) int helper(int x)
{
    volatile int big[64];
    big[x & 63] = x;
    return big[(x + 1) & 63] + leaf(&big[0]);
}
__attribute__((noinline)) int shallow(int x)
{
    volatile int s[4];
    s[x & 3] = x;
    return s[0] + leaf(&s[1]);
}
int top(int x)
{
    volatile int t[8];
    t[x & 7] = x;
    return helper(x) + shallow(x) + deep(x) + t[1];
}
int rec(int n)
{
    volatile int r[2];
    r[0] = n;
    return n < 2 ? r[0] : rec(n - 1) + rec(n - 2) + r[1];
}
"""
TINY_B = """
#include <math.h>
int leaf(volatile int *p)
{
    volatile int l[16];
    l[*p & 15] = 1;
    return l[3] + (int)sinf((float)l[2]);
}
int deep(int x)
{
    volatile int d[32];
    d[x & 31] = x;
    return d[2] + leaf(&d[0]);
}
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """bench/embedded.py and the two tiny files cross-compiled with its flags: (module, work, .su)."""
    from helpers import ROOT, import_module
    embedded = import_module(ROOT / "bench" / "embedded.py", "bench_embedded")
    gcc = cross_compiler()
    work = tmp_path_factory.mktemp("callgraph")
    objects = []
    for stem, text in (("a", TINY_A), ("b", TINY_B)):
        (work / f"{stem}.c").write_text(text)
        subprocess.run([gcc, *embedded.CFLAGS, "-c", f"{stem}.c", "-o", f"{stem}.o"], cwd=work,
                       check=True, capture_output=True, text=True)
        objects.append(work / f"{stem}.o")
    return embedded, work, objects, embedded.stack_usage(sorted(work.glob("*.su")))


def test_call_graph_stack_is_the_su_frames_summed_along_the_deepest_path(tiny):
    embedded, work, _, su = tiny
    frame = {name: size for name, (size, kind) in su.items()}
    assert all(kind == "static" for _, kind in su.values()) and frame["helper"] > frame["shallow"]
    graph = embedded.CallGraph()
    for ci in sorted(work.glob("*.ci")):
        graph.add_ci(ci)
    size, path, problems = graph.deepest("top")
    chains = {"helper": ["top", "a.c:helper", "leaf", "sinf"], "shallow": ["top", "shallow", "leaf", "sinf"],
              "deep": ["top", "deep", "leaf", "sinf"]}
    sums = {k: frame["top"] + frame[k] + frame["leaf"] for k in chains}
    worst = max(sums, key=sums.get)
    # the static helper is resolved by its file-qualified title, leaf across the two files; sinf
    # (newlib's) has no frame in our .ci files, so the figure says it is a lower bound
    assert path == chains[worst] and size == sums[worst] == frame["top"] + frame["helper"] + frame["leaf"]
    assert [graph.name(t) for t in path] == ["top", "helper", "leaf", "sinf"]
    assert problems == ["no frame for sinf (counted as 0)"]
    _, _, problems = graph.deepest("rec")
    assert problems == ["recursion: rec -> rec"]
    ours, ours_path, _ = graph.deepest("top", sources={"su"})
    assert ours == size and ours_path == path[:-1]


def test_disassembly_frames_match_su_and_extend_the_chain_into_libm(tiny):
    embedded, work, objects, su = tiny
    image, mapfile = embedded.link(objects, work, ["top"], work / "top.elf")
    frames = embedded.disassembly_frames(image)
    ours = {"top", "helper", "shallow", "deep", "leaf"}
    # the disassembly reads the same frame as GCC's .su for each of our functions, and their calls
    assert {f: frames[f][0] for f in ours} == {f: su[f][0] for f in ours}
    assert frames["top"][1] >= {"helper", "shallow", "deep"} and "sinf" in frames["leaf"][1]
    assert "rec" not in frames   # --gc-sections kept only what top reaches
    graph = embedded.CallGraph()
    for ci in sorted(work.glob("*.ci")):
        graph.add_ci(ci)
    graph.add_disassembled(frames)
    size, path, problems = graph.deepest("top")
    names = [graph.name(t) for t in path]
    assert names[:4] == ["top", "helper", "leaf", "sinf"] and not problems
    assert size == sum(graph.frames[t][0] for t in path)
    assert all(graph.frames[t][2] == "disassembly" for t in path[3:]) and frames["sinf"][0] > 0
    origin = embedded.map_breakdown(mapfile, {o.name for o in objects})
    assert origin["ours"] > 0 and origin["libm"] > 0
    assert abs(sum(origin.values()) - embedded.text_bytes([image])["top.elf"]) < 16   # alignment fill
