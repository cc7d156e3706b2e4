#!/usr/bin/env python3
"""Pinocchio peers on spatial arms (issue 17, item 3; issue 27): `python bench/pinocchio_spatial.py`.

Pinocchio's C++ algorithms (crba, nonLinearEffects, aba) on three rigid spatial arms, the UR5
and the xArm7 of example-robot-data's URDFs and a seeded random 7-joint arm
(bench/specs/random7.urdf), against flexarm's emitted C kernels of the same arms (M, h + g,
forward dynamics); and the forward dynamics of two flexible arms (the flexible UR5 of
robot_specs/ur5_flexible.yaml, 16 coordinates, and the 33-coordinate planar bench arm
bench/specs/six_joint_33.yaml) against Pinocchio's aba on the rigid UR5 and on the random
7-joint arm. Everything is timed in one process (bench/harness/pinocchio_spatial.cpp), in
rounds, each of flexarm's kernels right after its Pinocchio peer; a ratio is the median over the
rounds of that round's ratio. Beside the times, the instructions per call of every timing, the
same calls on the same states counted by valgrind --tool=callgrind (the harness's "count" mode):
on a shared machine, whose load moves the times by tens of per cent, they repeat exactly.

Both sides are the same arm: flexarm's spec is `flexarm import-urdf` of the URDF (committed as
bench/specs/ur5_rigid.yaml, xarm7_rigid.yaml and random7.yaml, checked here to be what the
command writes today), Pinocchio's model is pinocchio.buildModelFromUrdf of the same file,
rebuilt joint by joint in the C++ harness from the numbers written into its bench_config.h.
Before anything is timed, the emitted Python model is checked against pin (crba = M,
nonLinearEffects = h + g, aba = forward dynamics, the tip frame = the tip transform) on the
sample states, and the C++ harness checks its own Pinocchio model against the emitted C kernels
on the same states.

h + g: flexarm's `bias` is h = C(q, qd) qd alone and its `gravity` g(q); the imported specs have
gravity (URDF's z-up -9.81), so Pinocchio's nonLinearEffects (h + g) is set against flexarm's
bias and gravity called back to back (flexarm's bias alone is timed beside it, for reference).

`--quick`: the rigid arms alone, fewer calls and rounds. `python bench/pinocchio_spatial.py
--write-specs` writes random7.urdf (numpy default_rng(7)) and the three imported specs again.
"""
from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import importlib.util
import io
import json
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import HARNESS_DIR, ROOT, SETS, c_initialiser, compile_model, spread, table  # noqa: E402

SPECS = ROOT / "bench" / "specs"
UR5_URDF = Path(str(importlib.metadata.distribution("example-robot-data").locate_file(
    "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")))
# how ur5_flexible.yaml's header finds the URDF (where pip put example-robot-data)
UR5_URDF_SHELL = ('"$(python -c "import importlib.metadata as m; print(m.distribution(\'example-robot-data\')'
                  ".locate_file('cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/"
                  "ur5_robot.urdf'))\")\"")
RANDOM7_URDF = SPECS / "random7.urdf"
XARM7_URDF = Path(str(importlib.metadata.distribution("example-robot-data").locate_file(
    "cmeel.prefix/share/example-robot-data/robots/xarm_description/urdf/xarm7.urdf")))
XARM7_URDF_SHELL = UR5_URDF_SHELL.replace("ur_description/urdf/ur5_robot.urdf",
                                          "xarm_description/urdf/xarm7.urdf")

# the rigid arms: spec, URDF, URDF as the spec's header names it, tip link
RIGID = {
    "ur5_rigid": (SPECS / "ur5_rigid.yaml", UR5_URDF, UR5_URDF_SHELL, "tool0"),
    "xarm7_rigid": (SPECS / "xarm7_rigid.yaml", XARM7_URDF, XARM7_URDF_SHELL, "link7"),
    "random7": (SPECS / "random7.yaml", RANDOM7_URDF, "bench/specs/random7.urdf", "tool"),
}
# the flexible arms, each with the rigid arm whose Pinocchio aba it is set against, and the goal
# (flexible forward dynamics at most this many times aba)
FLEXIBLE = {
    "ur5_flexible": (ROOT / "robot_specs" / "ur5_flexible.yaml", "ur5_rigid", 2.0),
    "six_joint_33": (SPECS / "six_joint_33.yaml", "random7", 1.5),
}
# Pinocchio's algorithm -> flexarm's timing it is set against; goal: flexarm this many times faster
PEERS = {"crba": "flexarm_mass_matrix", "nonLinearEffects": "flexarm_bias+gravity",
         "aba": "flexarm_forward_dynamics"}
RIGID_GOAL = 3.0
CHECK_TOLERANCE = 1e-10   # relative to max(1, the largest entry of Pinocchio's answer)
# Pinocchio's joint types as the harness numbers them
JOINT_TYPES = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2,
               "JointModelRevoluteUnaligned": 3}
PINOCCHIO_FLAGS = ["-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
                   "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS", "-DBOOST_FUSION_INVOKE_MAX_ARITY=12",
                   "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION", "-DNDEBUG"]   # as bench/run.py's


# -- the random 7-joint arm -----------------------------------------------------------------

def random7_urdf(seed=7) -> str:
    """A seeded random 7-joint spatial arm as URDF text: joint axes alternating z and y, each
    tilted by a random small vector (so Pinocchio takes most as its general revolute joint);
    each joint placed 0.1-0.4 m from the previous one in a random direction and turned by a
    random rpy within +-0.4 rad; links of 0.5-3 kg, their centres of mass 30-70 % of the way to
    the next joint (give or take 2 cm), their inertias those of solid boxes 4-30 cm a side (so
    positive definite and within the triangle inequality) turned by a random rotation, full
    tensors with products. A massless tool frame 0.1 m past joint 7; the base link massless."""
    rng = np.random.default_rng(seed)
    n = 7

    def num(x):
        return f"{float(x):.9g}"

    def vec(v):
        return " ".join(num(x) for x in v)

    def rpy_matrix(r, p, y):
        cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
        return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                         [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                         [-sp, cp * sr, cp * cr]])

    offsets, rpys, axes = [], [], []
    for i in range(n + 1):          # joints 1..7, then the tool's fixed joint
        direction = rng.standard_normal(3)
        length = rng.uniform(0.1, 0.4) if i < n else 0.1
        offsets.append(np.round(length * direction / np.linalg.norm(direction), 6))
        rpys.append(np.round(rng.uniform(-0.4, 0.4, 3), 6))
        if i < n:
            axis = np.array([0.0, 0.0, 1.0]) if i % 2 == 0 else np.array([0.0, 1.0, 0.0])
            axis = axis + 0.25 * rng.standard_normal(3)
            axes.append(np.round(axis / np.linalg.norm(axis), 9))
    lines = ["<?xml version=\"1.0\"?>",
             "<!-- Made by: python bench/pinocchio_spatial.py, option write-specs (random7_urdf,",
             "     numpy default_rng(7)): a random 7-joint spatial arm for the Pinocchio benchmark",
             "     (no double hyphen: XML comments may not hold one). -->",
             "<robot name=\"random7\">", "  <link name=\"base\"/>"]
    for i in range(n):
        mass = round(rng.uniform(0.5, 3.0), 4)
        com = np.round(rng.uniform(0.3, 0.7) * offsets[i + 1] + 0.02 * rng.standard_normal(3), 6)
        a, b, c = rng.uniform(0.04, 0.3, 3)
        principal = mass / 12 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])
        R = rpy_matrix(*rng.uniform(-np.pi, np.pi, 3))
        inertia = R @ np.diag(principal) @ R.T
        lines += [f"  <link name=\"link{i + 1}\">", "    <inertial>",
                  f"      <origin xyz=\"{vec(com)}\" rpy=\"0 0 0\"/>",
                  f"      <mass value=\"{num(mass)}\"/>",
                  "      <inertia " + " ".join(f"i{k}=\"{num(inertia[r, s])}\"" for k, (r, s) in
                                              {"xx": (0, 0), "xy": (0, 1), "xz": (0, 2), "yy": (1, 1),
                                               "yz": (1, 2), "zz": (2, 2)}.items()) + "/>",
                  "    </inertial>", "  </link>"]
    lines.append("  <link name=\"tool\"/>")
    for i in range(n + 1):
        parent = "base" if i == 0 else f"link{i}"
        child = f"link{i + 1}" if i < n else "tool"
        kind = "revolute" if i < n else "fixed"
        name = f"joint{i + 1}" if i < n else "tool_joint"
        lines += [f"  <joint name=\"{name}\" type=\"{kind}\">", f"    <parent link=\"{parent}\"/>",
                  f"    <child link=\"{child}\"/>",
                  f"    <origin xyz=\"{vec(offsets[i])}\" rpy=\"{vec(rpys[i])}\"/>"]
        if i < n:
            lines += [f"    <axis xyz=\"{vec(axes[i])}\"/>",
                      "    <limit lower=\"-3.14159265\" upper=\"3.14159265\" effort=\"100\" velocity=\"3\"/>"]
        lines.append("  </joint>")
    lines += ["</robot>", ""]
    return "\n".join(lines)


# -- the imported specs ---------------------------------------------------------------------

def import_command(arm, output):
    """The words of `flexarm import-urdf` writing the rigid arm's spec to `output`."""
    spec, urdf, _, tip = RIGID[arm]
    return ["import-urdf", str(urdf), "--tip", tip, "--name", arm, "-o", str(output)]


def imported_text(arm, output):
    """flexarm import-urdf of the rigid arm into `output` (its messages swallowed); its text with
    the first line (the command, with this machine's paths) as the spec's header writes it."""
    from flexarm.cli import main as flexarm_main
    messages = io.StringIO()
    with contextlib.redirect_stdout(messages), contextlib.redirect_stderr(messages):
        code = flexarm_main(import_command(arm, output))
    if code != 0:
        raise RuntimeError(f"flexarm import-urdf of {arm} failed:\n{messages.getvalue()}")
    spec, _, shell, tip = RIGID[arm]
    lines = Path(output).read_text(encoding="utf-8").splitlines()
    lines[0] = ("# Made by: flexarm import-urdf " + shell + f" --tip {tip} --name {arm} -o "
                + str(spec.relative_to(ROOT)))
    return "\n".join(lines) + "\n"


def _body(text):
    return [line for line in text.splitlines() if not line.lstrip().startswith("#")]


def write_specs():
    """random7.urdf and the two imported specs, as committed (run from any folder)."""
    RANDOM7_URDF.write_text(random7_urdf(), encoding="utf-8")
    with tempfile.TemporaryDirectory() as folder:
        for arm, (spec, *_) in RIGID.items():
            text = imported_text(arm, Path(folder) / spec.name)
            if arm in NOTES:
                text = text.replace(f"\nname: {arm}", NOTES[arm] + f"name: {arm}", 1)
            spec.write_text(text, encoding="utf-8")
            print(f"wrote {spec.relative_to(ROOT)}")
    print(f"wrote {RANDOM7_URDF.relative_to(ROOT)}")


UR5_NOTE = """
#
# The URDF is pip's example-robot-data (pip install example-robot-data): the command above finds
# it where pip put it. Run it from the repository's top folder. The rigid UR5 of the Pinocchio
# benchmark (bench/pinocchio_spatial.py), checked there to be what the command writes.
"""
XARM7_NOTE = """
#
# The URDF is pip's example-robot-data (pip install example-robot-data): the command above finds
# it where pip put it. Run it from the repository's top folder. The rigid xArm7 of the Pinocchio
# benchmark (bench/pinocchio_spatial.py), checked there to be what the command writes. Its
# joints' rpy are the URDF's 1.5708, not pi/2: the axes are 3.7e-6 rad off perpendicular.
"""
NOTES = {"ur5_rigid": UR5_NOTE, "xarm7_rigid": XARM7_NOTE}   # put above the spec's name


def check_specs(work):
    """Each committed spec is what flexarm import-urdf writes today (comments aside), and the
    committed random7.urdf what random7_urdf() writes (a warning only: the URDF is the source)."""
    if RANDOM7_URDF.read_text(encoding="utf-8") != random7_urdf():
        print(f"warning: {RANDOM7_URDF.relative_to(ROOT)} is not what random7_urdf() writes "
              "with this numpy; the committed file is used")
    for arm, (spec, *_) in RIGID.items():
        fresh = imported_text(arm, work / f"{arm}_imported.yaml")
        if _body(fresh) != _body(spec.read_text(encoding="utf-8")):
            raise RuntimeError(f"{spec.relative_to(ROOT)} is not what flexarm import-urdf writes "
                               "today: run python bench/pinocchio_spatial.py --write-specs")


# -- models and sample states ---------------------------------------------------------------

def emit(spec_path, out):
    """The emitted model files of the spec (no controller: its gains are not needed) into `out`,
    its C compiled to out/model.o; returns (what the pipeline made: model, kernels, files; the
    emitted Python module; compile s)."""
    import flexarm
    from flexarm.pipeline import render
    made = render(flexarm.load_spec(spec_path), real="double", model_only=True)
    out.mkdir(parents=True, exist_ok=True)
    for name, data in made.files.items():
        (out / name).write_bytes(data)
    name = made.model.name
    compile_s = compile_model(out, name)
    module_spec = importlib.util.spec_from_file_location(f"{name}_model", out / f"{name}_model.py")
    module = importlib.util.module_from_spec(module_spec)
    module_spec.loader.exec_module(module)
    return made, module, compile_s


def sample_states(model, seed):
    """SETS states (q, qd, tau): joint angles uniform in +-pi, modal coordinates ~0.01, rates and
    torques standard normal."""
    rng = np.random.default_rng(seed)
    q = np.hstack([rng.uniform(-np.pi, np.pi, (SETS, model.nj)),
                   0.01 * rng.standard_normal((SETS, model.ne))])
    return q, rng.standard_normal((SETS, model.n)), rng.standard_normal((SETS, model.nj))


def pinocchio_model(arm):
    """(pin model, tip frame id) of the rigid arm's URDF, as pinocchio.buildModelFromUrdf makes it."""
    import pinocchio as pin
    _, urdf, _, tip = RIGID[arm]
    model = pin.buildModelFromUrdf(str(urdf))
    if model.nq != model.nv or any(model.joints[j].shortname() not in JOINT_TYPES
                                   for j in range(1, model.njoints)):
        raise RuntimeError(f"{arm}: Pinocchio's model has joints the harness cannot rebuild")
    return model, model.getFrameId(tip)


def check_against_pinocchio(arm, pmodel, frame, module, states):
    """The emitted Python model equals Pinocchio on every sample state: crba = M,
    nonLinearEffects = h + g, aba = forward dynamics, the tip frame = the tip transform.
    Returns {quantity: worst relative difference}; raises past CHECK_TOLERANCE."""
    import pinocchio as pin
    data = pmodel.createData()
    p = module.Params()
    worst = {}

    def compare(name, ours, theirs):
        error = np.abs(np.asarray(ours) - theirs).max() / max(1.0, np.abs(theirs).max())
        worst[name] = max(worst.get(name, 0.0), float(error))

    for q, qd, tau in zip(*states):
        M = pin.crba(pmodel, data, q)
        compare("M", module.mass_matrix(p, q), np.triu(M) + np.triu(M, 1).T)
        compare("h + g", np.add(module.bias(p, q, qd), module.gravity(p, q)),
                pin.nonLinearEffects(pmodel, data, q, qd))
        compare("forward dynamics", module.forward_dynamics(p, q, qd, tau),
                pin.aba(pmodel, data, q, qd, tau))
        pin.framesForwardKinematics(pmodel, data, q)
        compare("tip transform", module.tip_transform(p, q), data.oMf[frame].homogeneous)
    bad = {k: v for k, v in worst.items() if v > CHECK_TOLERANCE}
    if bad:
        raise RuntimeError(f"{arm}: flexarm's model is not Pinocchio's: {bad}")
    return worst


def pinocchio_numbers(pmodel):
    """Pinocchio's model joint by joint, as the harness rebuilds it: parent, type, axis,
    placement (rotation row-major, translation), inertia (mass, centre of mass, inertia about it
    xx xy yy xz yz zz), gravity."""
    parent, kind, axis, placement, inertia = [], [], [], [], []
    for j in range(1, pmodel.njoints):
        joint = pmodel.joints[j]
        parent.append(int(pmodel.parents[j]))
        kind.append(JOINT_TYPES[joint.shortname()])
        axis.append(np.array(joint.extract().axis) if kind[-1] == 3 else np.eye(3)[min(kind[-1], 2)])
        X = pmodel.jointPlacements[j]
        placement.append(np.concatenate([X.rotation.reshape(-1), X.translation]))
        Y = pmodel.inertias[j]
        I = Y.inertia
        inertia.append(np.concatenate([[Y.mass], Y.lever, [I[0, 0], I[0, 1], I[1, 1], I[0, 2],
                                                           I[1, 2], I[2, 2]]]))
    return {"parent": parent, "joint_type": kind, "axis": axis, "placement": placement,
            "inertia": inertia, "gravity": np.array(pmodel.gravity.linear),
            "armature": np.array(pmodel.armature)}


def turns(flexible):
    """The arms in their turn in a round: each rigid arm, then the flexible arms set against it."""
    return [a for rigid in RIGID for a in [rigid] + [f for f, v in flexible.items() if v[1] == rigid]]


def write_config(out, arms, calls, rounds, flexible=FLEXIBLE):
    """out/bench_config.h of bench/harness/pinocchio_spatial.cpp: the arms' headers, the lists
    BENCH_RIGID_ARMS, BENCH_FLEXIBLE_ARMS and BENCH_TURNS, each arm's sample states and each rigid arm's
    Pinocchio model. `arms`: {prefix: {"states": (q, qd, tau), "pinocchio": numbers or None}}."""
    lines = ["/* bench_config.h: written by bench/pinocchio_spatial.py; read by",
             "   bench/harness/pinocchio_spatial.cpp compiled with -I this folder. */",
             "#ifndef BENCH_CONFIG_H", "#define BENCH_CONFIG_H", ""]
    lines += [f"#include \"{arm}_model.h\"" for arm in arms]
    lines += ["", f"#define BENCH_CALLS {calls}L", f"#define BENCH_ROUNDS {rounds}",
              f"#define BENCH_SETS {SETS}",
              "/* X(prefix, PREFIX) of each rigid arm */",
              "#define BENCH_RIGID_ARMS(X) " + " ".join(f"X({a}, {a.upper()})" for a in RIGID),
              "/* X(prefix, PREFIX) of each flexible arm */",
              "#define BENCH_FLEXIBLE_ARMS(X) " + " ".join(f"X({a}, {a.upper()})" for a in flexible),
              "/* every arm in its turn in a round: each flexible arm after the rigid peer of its aba */",
              "#define BENCH_TURNS(X) " + " ".join(f"X({a}, {a.upper()})" for a in turns(flexible))]
    for arm, values in arms.items():
        A = arm.upper()
        q, qd, tau = values["states"]
        arrays = [(f"double bench_{arm}_q[BENCH_SETS][{A}_NQ]", q),
                  (f"double bench_{arm}_qd[BENCH_SETS][{A}_NQ]", qd),
                  (f"double bench_{arm}_tau[BENCH_SETS][{A}_NJ]", tau)]
        pin = values.get("pinocchio")
        if pin is not None:
            arrays += [(f"int bench_{arm}_parent[{A}_NJ]", pin["parent"]),
                       (f"int bench_{arm}_joint_type[{A}_NJ]", pin["joint_type"]),
                       (f"double bench_{arm}_axis[{A}_NJ][3]", pin["axis"]),
                       (f"double bench_{arm}_placement[{A}_NJ][12]", pin["placement"]),
                       (f"double bench_{arm}_inertia[{A}_NJ][10]", pin["inertia"]),
                       (f"double bench_{arm}_armature[{A}_NJ]", pin["armature"]),
                       (f"double bench_{arm}_gravity[3]", pin["gravity"])]
        for declaration, value in arrays:
            lines += ["", f"static const {declaration} = {c_initialiser(value)};"]
    lines += ["", "#endif", ""]
    (Path(out) / "bench_config.h").write_text("\n".join(lines))


# -- the benchmark --------------------------------------------------------------------------

def build(calls, repeats, work, flexible=FLEXIBLE):
    """Check the specs and the models, emit and compile every arm (the rigid ones and
    `flexible`), write bench_config.h and build the harness; returns (harness binary, {arm:
    emitted model info}, seconds by step)."""
    import cmeel
    prefix = Path(cmeel.__file__).resolve().parents[1] / "cmeel.prefix"
    work = Path(work) / "pinocchio_spatial"
    work.mkdir(parents=True, exist_ok=True)
    seconds, info, arms = {}, {}, {}
    t0 = time.perf_counter()
    check_specs(work)
    seconds["specs checked"] = time.perf_counter() - t0
    seed = 0
    for arm, spec in [(a, v[0]) for a, v in RIGID.items()] + [(a, v[0]) for a, v in flexible.items()]:
        t0 = time.perf_counter()
        made, module, compile_s = emit(spec, work / arm)
        model = made.model
        seconds[f"{arm}: generated"] = time.perf_counter() - t0 - compile_s
        seconds[f"{arm}: cc -O2"] = compile_s
        seed += 1
        states = sample_states(model, seed)
        arms[arm] = {"states": states}
        info[arm] = {"coordinates": model.n, "joints": model.nj, "compile_seconds": compile_s,
                     "mass_matrix_route": made.kernels.mass_matrix.description,
                     "forward_dynamics_route": made.kernels.forward_dynamics.description,
                     "operations": {k.name: k.n_operations for k in made.kernels.kernels
                                    if k.name in ("mass_matrix", "bias", "gravity",
                                                  "forward_dynamics_kernel")}}
        if arm in RIGID:
            t0 = time.perf_counter()
            pmodel, frame = pinocchio_model(arm)
            if pmodel.nv != model.n:
                raise RuntimeError(f"{arm}: Pinocchio has {pmodel.nv} joints, flexarm {model.n}")
            info[arm]["python_check"] = check_against_pinocchio(arm, pmodel, frame, module, states)
            arms[arm]["pinocchio"] = pinocchio_numbers(pmodel)
            info[arm]["pinocchio_joints"] = [pmodel.joints[j].shortname() for j in range(1, pmodel.njoints)]
            seconds[f"{arm}: checked against pin"] = time.perf_counter() - t0
    write_config(work, arms, calls, repeats, flexible)
    t0 = time.perf_counter()
    includes = [w for arm in arms for w in ("-I", str(work / arm))]
    subprocess.run(["g++", "-std=c++17", "-O3", *PINOCCHIO_FLAGS, "-I", str(prefix / "include"),
                    "-I", str(prefix / "include" / "eigen3"), "-I", str(work), *includes,
                    str(HARNESS_DIR / "pinocchio_spatial.cpp"),
                    *[str(work / arm / "model.o") for arm in arms], "-o", str(work / "pinocchio_spatial"),
                    "-L", str(prefix / "lib"), "-lpinocchio_default", f"-Wl,-rpath,{prefix / 'lib'}"],
                   check=True)
    seconds["harness g++ -O3"] = time.perf_counter() - t0
    return work / "pinocchio_spatial", info, seconds


def harness_check(binary, info):
    """The harness's own check (its Pinocchio model against the emitted C on the sample states):
    {arm: {quantity: worst relative difference}}; raises past CHECK_TOLERANCE or on a failed
    forward dynamics."""
    out = subprocess.run([str(binary), "check"], check=True, capture_output=True, text=True).stdout
    checks = {}
    for line in out.splitlines():
        _, arm, quantity, value = line.split()
        checks.setdefault(arm, {})[quantity] = float(value)
    for arm, values in checks.items():
        failures = values.pop("forward_dynamics_failures", 0)
        bad = {k: v for k, v in values.items() if not v <= CHECK_TOLERANCE}
        if failures or bad:
            raise RuntimeError(f"{arm}: the harness's check failed: {bad}, "
                               f"{failures:.0f} failed forward dynamics")
        info[arm]["harness_check"] = values
    missing = set(info) - set(checks)
    if missing:
        raise RuntimeError(f"the harness checked no {sorted(missing)}")
    return checks


def count_instructions(binary):
    """{"arm/timing": instructions per call} from one run of the harness's "count" mode under
    valgrind --tool=callgrind (each dump the calls of one timing over the SETS states, after a
    warm-up pass); None without valgrind. Deterministic: the load of a shared machine, which
    moves the times by tens of per cent, does not change it."""
    if shutil.which("valgrind") is None:
        return None
    with tempfile.TemporaryDirectory(prefix="flexarm-callgrind-") as folder:
        subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={folder}/cg.%p",
                        str(binary), "count"], check=True, capture_output=True)
        counts = {}
        for dump in Path(folder).iterdir():
            text = dump.read_text(errors="replace")
            name = re.search(r"^desc: Trigger: Client Request: (\S+)$", text, re.M)
            total = re.search(r"^(?:summary|totals): (\d+)", text, re.M)
            if name and total:
                counts[name.group(1)] = int(total.group(1)) / SETS
    if not counts:
        raise RuntimeError("callgrind dumped no counts: the harness was built without "
                           "valgrind/callgrind.h")
    return counts


def bench_pinocchio_spatial(calls, repeats, work, quick=False):
    """Build and run the section (see the module's docstring): `repeats` rounds of `calls` calls
    per timing (quick: the rigid arms alone). Returns {"ns": {timing: spread}, "instructions":
    {timing: callgrind's instructions per call}, "ratios": {...}, "goals": [[goal, measured,
    target, met]], "arms": {...}, "seconds": {...}}: ratios["ur5_rigid"]["crba"] is Pinocchio's crba over flexarm's M (the
    median over the rounds; above 1: flexarm faster), ratios["ur5_flexible"] flexarm's flexible
    forward dynamics over Pinocchio's aba on its rigid peer (below 1: the flexible arm faster)."""
    start = time.perf_counter()
    flexible = {} if quick else FLEXIBLE
    binary, info, seconds = build(calls, repeats, work, flexible)
    return run(binary, info, seconds, calls, repeats, start, flexible)


def run(binary, info, seconds, calls, repeats, start, flexible=FLEXIBLE):
    """The harness's check, then its timings and callgrind's counts; the results of
    bench_pinocchio_spatial."""
    harness_check(binary, info)
    t0 = time.perf_counter()
    lines = subprocess.run([str(binary)], check=True, capture_output=True, text=True).stdout
    seconds["timing"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    counts = count_instructions(binary)
    seconds["callgrind"] = time.perf_counter() - t0
    rounds = {}
    for line in lines.splitlines():
        r, name, ns = line.split()
        rounds.setdefault(name, {})[int(r)] = float(ns)

    def ratio(top, bottom):
        return statistics.median(rounds[top][r] / rounds[bottom][r] for r in rounds[top])

    def instructions(timing):
        return f"{counts[timing]:.0f}" if counts else ""

    def instruction_ratio(top, bottom):
        return f"{counts[top] / counts[bottom]:.2f}x" if counts else ""

    ratios, goals, rows = {}, [], []

    def row(arm, quantity, ours, peer, peer_ns, value, target, met, ours_ir, peer_ir, ir_ratio):
        goals.append([f"{arm}: {quantity} vs Pinocchio {peer}", value, target, bool(met)])
        rows.append([arm, quantity, f"{ours:.0f}", ours_ir, peer, f"{peer_ns:.0f}", peer_ir, value,
                     ir_ratio, target, "yes" if met else "NO"])

    for arm in RIGID:
        ratios[arm] = {peer: ratio(f"{arm}/{peer}", f"{arm}/{ours}") for peer, ours in PEERS.items()}
        for peer, ours in PEERS.items():
            value = ratios[arm][peer]
            row(f"{arm} ({info[arm]['coordinates']})", ours.removeprefix("flexarm_"),
                rounds_median(rounds, arm, ours), peer, rounds_median(rounds, arm, peer),
                f"{value:.2f}x faster" if value >= 1 else f"{1 / value:.2f}x slower",
                f">= {RIGID_GOAL:g}x faster", value >= RIGID_GOAL, instructions(f"{arm}/{ours}"),
                instructions(f"{arm}/{peer}"), instruction_ratio(f"{arm}/{peer}", f"{arm}/{ours}"))
        rows.append(["", "(bias: h alone)", f"{rounds_median(rounds, arm, 'flexarm_bias'):.0f}",
                     instructions(f"{arm}/flexarm_bias"), "", "", "", "", "", "", ""])
    for arm, (_, peer_arm, target) in flexible.items():
        value = ratio(f"{arm}/flexarm_forward_dynamics", f"{peer_arm}/aba")
        ratios[arm] = {f"{peer_arm}/aba": value}
        row(f"{arm} ({info[arm]['coordinates']})", "forward_dynamics",
            rounds_median(rounds, arm, "flexarm_forward_dynamics"), f"aba on {peer_arm}",
            rounds_median(rounds, peer_arm, "aba"), f"{value:.2f}x aba's time",
            f"<= {target:g}x", value <= target, instructions(f"{arm}/flexarm_forward_dynamics"),
            instructions(f"{peer_arm}/aba"),
            instruction_ratio(f"{arm}/flexarm_forward_dynamics", f"{peer_arm}/aba").replace("x", "x aba's"))
    seconds["section"] = time.perf_counter() - start
    table(f"Spatial arms (issue 17, item 3): emitted C against Pinocchio (C++, -O3), ns per call, "
          f"medians of {repeats} rounds of {calls} calls over {SETS} states; a ratio is the median "
          "over the rounds of each round's ratio; Ir: instructions per call (valgrind "
          "--tool=callgrind, the same states), with their ratio",
          ["arm (coordinates)", "flexarm", "ns", "Ir", "Pinocchio", "ns", "Ir", "ratio", "Ir ratio",
           "goal", "met"], rows)
    for arm in info:
        print(f"  {arm}: mass matrix by {info[arm]['mass_matrix_route']}")
    build_s = sum(v for k, v in seconds.items() if k not in ("timing", "callgrind", "section"))
    print(f"  build {build_s:.0f} s (specs, generation, cc, checks, g++), timing "
          f"{seconds['timing']:.0f} s, callgrind {seconds['callgrind']:.0f} s, section "
          f"{seconds['section']:.0f} s")
    return {"ns": {name: spread(list(v.values())) for name, v in rounds.items()},
            "instructions": counts, "ratios": ratios, "goals": goals, "arms": info,
            "seconds": seconds, "calls": calls, "rounds": repeats}


def rounds_median(rounds, arm, name):
    return statistics.median(rounds[f"{arm}/{name}"].values())


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=50000, help="calls per timing (default 50000)")
    parser.add_argument("--rounds", type=int, default=11, help="rounds of all timings (default 11)")
    parser.add_argument("--quick", action="store_true",
                        help="the rigid arms alone, 20000 calls, 3 rounds (unless given)")
    parser.add_argument("--output", help="write the results as JSON here")
    parser.add_argument("--write-specs", action="store_true",
                        help="write bench/specs/random7.urdf, random7.yaml, ur5_rigid.yaml and "
                             "xarm7_rigid.yaml again")
    args = parser.parse_args(argv)
    if args.write_specs:
        write_specs()
        return 0
    if args.quick:
        given = set(argv if argv is not None else sys.argv[1:])
        args.calls = args.calls if "--calls" in given else 20000
        args.rounds = args.rounds if "--rounds" in given else 3
    with tempfile.TemporaryDirectory(prefix="flexarm-bench-spatial-") as work:
        results = bench_pinocchio_spatial(args.calls, args.rounds, Path(work), args.quick)
    if args.output:
        Path(args.output).write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
        print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
