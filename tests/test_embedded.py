"""Embedded targets: `--real float` emits single precision throughout (proved by -Wdouble-promotion),
the paper's arm cross-compiles for a Cortex-M4F with arm-none-eabi-gcc (installed by .ci/run) with
bounded stack use, and the float build tracks the double build in closed loop; and the measuring of
bench/embedded.py's embedded budget (stack summed along the call graph, frames from a disassembly)."""
from __future__ import annotations

import ctypes
import re
import shutil
import subprocess
from functools import lru_cache

import numpy as np
import pytest

from helpers import STRICT, CControl, closed_loop_driver, compile_shared, generate, get
from helpers import import_module, model_of, set_fields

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


# -- the controller's workspace (NAME_control_work): the step's arrays, nothing between steps ---

@lru_cache(maxsize=None)
def host_controller(root):
    """The paper's arm in double through ctypes, and its Python module: (CControl, py, model)."""
    m = model_of("canterbury_arm")
    made = generate(m, f"{root}/canterbury_host")
    lib = compile_shared(made.outdir, ["canterbury_arm_model.c", "canterbury_arm_control.c"],
                         "canterbury_host")
    return CControl(lib, made.kernels), import_module(made.outdir / "canterbury_arm_control.py",
                                                      "canterbury_host_control"), m


def _controllers(c, py, m):
    """Two controllers of the paper's arm: the full form (the estimator: the most workspace) and
    the paper's adaptive law, each (params, theta0)."""
    full = set_fields(c.default_params(), mode=py.MODE_FIXED_FULL, mu=0.92, dt=0.005,
                      Kp=np.diag([420.0, 560.0, 16.8]), Kd=np.diag([12.0, 16.0, 0.48]))
    adapt = [1 if n in PAPER_ALPHA else 0 for n in m.parameter_names]
    gamma = [PAPER_GAMMA[PAPER_ALPHA.index(n)] if a else 0.0 for n, a in zip(m.parameter_names, adapt)]
    adaptive = set_fields(c.default_params(), mode=py.MODE_ADAPTIVE, mu=0.92, dt=0.005,
                          Kp=np.zeros((3, 3)), Kd=np.diag([22.7, 35.2, 0.97]), Lambda=np.eye(3),
                          Gamma=gamma, adapt=adapt,
                          alpha0=[0.0 if a else v for a, v in zip(adapt, m.parameter_values)])
    return [(full, np.array([-np.pi / 8, np.pi / 4, 0.0])), (adaptive, np.array([np.pi / 4, np.pi / 4, 0.0]))]


def _samples(c, py, theta0, n=120):
    """(t, measurement, desired) of a joint quintic from theta0, the arm a little behind it with
    its beams vibrating: the same inputs for every run of a controller."""
    delta, move = np.array([0.3, 0.25, 0.4]), 0.4
    traj = py.Trajectory(py.TRAJ_JOINT_QUINTIC, theta0, theta0 + delta, move)
    out = []
    for k in range(n):
        t = 0.005 * k
        _, des = py.trajectory_point(traj, t)
        u = min(max((t - 0.01) / move, 0.0), 1.0)
        theta = theta0 + (10 * u**3 - 15 * u**4 + 6 * u**5) * delta
        thetadot = (30 * u**2 - 60 * u**3 + 30 * u**4) / move * delta
        w = np.array([9.0, 14.0, 11.0, 17.0])
        x = np.concatenate([theta, 1e-3 * np.sin(w * t), thetadot, 1e-3 * w * np.cos(w * t)])
        meas = py.measure_ideal(x)
        out.append((t, set_fields(c.Measurement(), theta=meas.theta, thetadot=meas.thetadot,
                                  rho=meas.rho, rhodot=meas.rhodot, q_e=meas.q_e, q_edot=meas.q_edot),
                    set_fields(c.Desired(), rho=des.rho, rhodot=des.rhodot, rhoddot=des.rhoddot)))
    return out


def _run(c, runs, workspaces, before_step=None):
    """Step each controller of `runs` [(params, theta0, samples)] through its samples, the
    controllers taking turns sample by sample, controller i in workspaces[i]; the torques and
    the final estimates of each."""
    states = []
    for params, theta0, _ in runs:
        status, state = c.init(params, theta0)
        assert status == 0
        states.append(state)
    taus = [[] for _ in runs]
    for k in range(len(runs[0][2])):
        for i, (params, _, samples) in enumerate(runs):
            if before_step:
                before_step(workspaces[i])
            t, meas, des = samples[k]
            status, tau = c.step(params, states[i], t, meas, des, workspaces[i])
            assert status == 0, (i, k, status)
            taus[i].append(tau)
    return [np.array(t) for t in taus], [get(s.alpha_hat) for s in states]


def test_two_controllers_in_two_workspaces_interleaved_step_as_each_alone(tmp_path):
    """The workspace is scratch for one call: two controllers taking turns, each in its own
    workspace, give bit for bit the torques and estimates each gives alone; so do they sharing one
    (nothing is carried between calls), and so does a workspace filled with NaN before every
    step (nothing is read before the step writes it), which every step then overwrites (the
    step's arrays are there)."""
    c, py, m = host_controller(str(tmp_path))
    runs = [(params, theta0, _samples(c, py, theta0)) for params, theta0 in _controllers(c, py, m)]
    alone = [_run(c, [run], [c.Work()]) for run in runs]
    apart = _run(c, runs, [c.Work(), c.Work()])
    shared = c.Work()
    together = _run(c, runs, [shared, shared])
    nan = b"\xff" * ctypes.sizeof(c.Work)     # every double of it a NaN
    written = []

    def poison(work):
        if written and bytes(work) == nan:
            raise AssertionError("the step wrote nothing into its workspace")
        ctypes.memmove(ctypes.addressof(work), nan, len(nan))
        written.append(True)
    poisoned = _run(c, runs, [c.Work(), c.Work()], before_step=poison)
    for i in range(len(runs)):
        tau_alone, alpha_alone = alone[i][0][0], alone[i][1][0]
        assert np.abs(tau_alone).max() > 1.0    # the runs do work
        for taus, alphas in (apart, together, poisoned):
            assert np.array_equal(taus[i], tau_alone) and np.array_equal(alphas[i], alpha_alone)
    # and the C is the Python controller's law along the same samples (which needs no workspace)
    params, theta0, samples = runs[0]
    p_py = py.ControlParams()
    for name in ("mode", "mu", "dt"):
        setattr(p_py, name, getattr(params, name))
    p_py.Kp, p_py.Kd = get(params.Kp).reshape(3, 3), get(params.Kd).reshape(3, 3)
    s_py = py.ControlState()
    assert py.control_init(p_py, s_py, theta0) == 0
    for k, (t, meas, des) in enumerate(samples):
        _, tau_py = py.control_step(p_py, s_py, t, py.Measurement(
            theta=get(meas.theta), thetadot=get(meas.thetadot), rho=get(meas.rho),
            rhodot=get(meas.rhodot), q_e=get(meas.q_e), q_edot=get(meas.q_edot)),
            py.Desired(get(des.rho), get(des.rhodot), get(des.rhoddot)))
        assert np.abs(alone[0][0][0][k] - tau_py).max() <= 1e-12 * np.abs(tau_py).max()


def test_the_control_step_chain_fits_the_stack_budget_on_a_cortex_m4(root):
    """With its arrays in the workspace, control_step's deepest call chain on the Cortex-M4F (our
    frames from GCC's .su and .ci, newlib's from the linked image, as bench/embedded.py sums them)
    is within the benchmark's budget, and its own frame is smaller than its workspace by far."""
    from helpers import ROOT
    embedded = import_module(ROOT / "bench" / "embedded.py", "bench_embedded_budget")
    out, _ = build(root, "float")
    work = out / "cortex_m4"
    work.mkdir(exist_ok=True)
    objects = embedded.cross_compile(out, "canterbury_arm", work)
    graph = embedded.CallGraph()
    for ci in sorted(work.glob("*.ci")):
        graph.add_ci(ci)
    entry = "canterbury_arm_control_step"
    image, _ = embedded.link(objects, work, [entry], work / "step.elf")
    graph.add_disassembled(embedded.disassembly_frames(image))
    size, path, problems = graph.deepest(entry)
    assert not problems and size <= embedded.STACK_BUDGET, [(graph.name(t), graph.frames[t][0]) for t in path]
    own = embedded.stack_usage(work.glob("*.su"))[entry][0]
    # the workspace's size in float on the target: the same layout as the host's float mirror
    from flexarm.sim.cstructs import control_work_struct
    made = generate(model_of("canterbury_arm"), f"{root}/canterbury_float_sizes", real="float")
    assert 4 * own < ctypes.sizeof(control_work_struct(made.kernels, "float"))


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
