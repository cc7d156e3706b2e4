"""Every command checks its output paths before any work: a file where a folder goes (or the
reverse), a folder that cannot be written, or a path under a file: exit 2 with the path and the
reason, and nothing computed (the model is never derived)."""
from __future__ import annotations

import pytest

import flexarm
from helpers import ROOT
from flexarm.cli import main

SPEC = str(ROOT / "robot_specs" / "canterbury_arm.yaml")
SCENARIO = str(ROOT / "robot_specs" / "scenarios" / "paper_fixed.yaml")


@pytest.fixture
def no_work(monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("the work started before the output path was checked")
    monkeypatch.setattr(flexarm, "derive", refuse)
    monkeypatch.setattr(flexarm.pipeline, "render", refuse)


@pytest.mark.parametrize("make, args, words", [
    ("file", ["simulate", SPEC, "--scenario", SCENARIO, "--plots", "{p}"], "exists and is not a folder"),
    ("dir", ["simulate", SPEC, "--scenario", SCENARIO, "--json", "{p}"], "is a folder; give a file name"),
    ("file", ["simulate", SPEC, "--scenario", SCENARIO, "--json", "{p}/m.json"], "is not a writable folder"),
    ("file", ["sweep", SPEC, "--scenario", SCENARIO, "--grid", "mu=0.9", "-o", "{p}"], "not a directory"),
    ("file", ["generate", SPEC, "-o", "{p}"], "not a directory"),
    ("file", ["generate", SPEC, "-o", "{p}/out"], "is not a writable folder"),
], ids=["simulate --plots FILE", "simulate --json DIR", "simulate --json under a file",
        "sweep -o FILE", "generate -o FILE", "generate -o under a file"])
def test_a_bad_output_path_exits_2_before_any_work(tmp_path, capsys, no_work, make, args, words):
    target = tmp_path / "target"
    if make == "file":
        target.write_text("mine")
    else:
        target.mkdir()
    code = main([a.replace("{p}", str(target)) for a in args])
    err = capsys.readouterr().err
    assert code == 2 and words in err and "Traceback" not in err
    if make == "file":
        assert target.read_text() == "mine"


# -- single-file outputs (-o, --json): what is at the path is respected (flexarm.outputs) -------
#
# Each command's outputs against what can be at the path: a character device or a FIFO is written
# through and stays what it was; a symbolic link is followed and stays a link; an input of the
# command (by any name) is never written over; a loop, a socket, a block device or a folder is
# refused. The refusals are checked before any work for every command (`no_work`); the writes
# themselves are shown on import-urdf (no model to derive) for every case, and once on each other
# command, which derives a small arm.

import contextlib
import io
import json
import os
import select
import shutil
import socket
import stat
import tempfile
import threading
from pathlib import Path

from deadline import deadline

PLANAR_2R = str(ROOT / "robot_specs" / "planar_2r.yaml")
PENDULUM = str(ROOT / "robot_specs" / "pendulum.yaml")

# two revolute joints about z, a fixed tip: the smallest chain import-urdf takes
TWO_LINK_URDF = """<robot name="two_link">
  <link name="base"/>
  <link name="upper"><inertial><mass value="1"/><origin xyz="0.25 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01"/></inertial></link>
  <link name="lower"><inertial><mass value="1"/><origin xyz="0.25 0 0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01"/></inertial></link>
  <link name="tip"/>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="upper"/>
    <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="elbow" type="revolute"><parent link="upper"/><child link="lower"/>
    <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
  <joint name="to_tip" type="fixed"><parent link="lower"/><child link="tip"/><origin xyz="0.5 0 0"/></joint>
</robot>
"""

# planar_2r for 50 ms at 1 kHz: long enough to report, too short to judge (exit 0)
BRIEF_SCENARIO = """name: brief_run
duration: 0.05
sample_rate: 1000.0
substeps: 1
trajectory: {kind: task_quintic, start: [-pi/3, pi/3], end: [pi/4, 2*pi/3], move_time: 0.5}
controller: {mode: fixed, Kp: [400.0, 400.0], Kd: [40.0, 40.0]}
"""

# an exciting 1.5 s back and forth of planar_2r, logged for identify (tests/test_identify.py's kind)
LOG_SCENARIO = """name: identify_log
duration: 1.5
sample_rate: 1000.0
substeps: 1
trajectory: {kind: task_quintic, start: [-pi/3, pi/3], end: [pi/4, 2*pi/3], move_time: 0.5,
             rest_time: 0.1, moves: 2}
controller: {mode: fixed, Kp: [400.0, 400.0], Kd: [40.0, 40.0]}
"""

# each command's argv with one single-file output {out}, and the inputs it reads
COMMANDS = {
    "import-urdf -o": (["import-urdf", "{urdf}", "--tip", "tip", "-o", "{out}"], ["urdf"]),
    "fmu -o": (["fmu", "{spec}", "--kind", "cs", "--scenario", "{scenario}", "-o", "{out}"],
               ["spec", "scenario"]),
    "simulate --json": (["simulate", "{spec}", "--scenario", "{scenario}", "--json", "{out}"],
                        ["spec", "scenario"]),
    "tune -o": (["tune", "{spec}", "--scenario", "{scenario}", "-o", "{out}"], ["spec", "scenario"]),
    "tune --json": (["tune", "{spec}", "--scenario", "{scenario}", "--json", "{out}"],
                    ["spec", "scenario"]),
    "identify --json": (["identify", "{spec}", "{log}", "--json", "{out}"], ["spec", "log"]),
}


@pytest.fixture
def inputs(tmp_path):
    """The commands' input files, copies in tmp_path (links and hard links to them go there)."""
    paths = {"spec": tmp_path / "arm.yaml", "scenario": tmp_path / "run.yaml",
             "urdf": tmp_path / "robot.urdf", "log": tmp_path / "log.csv"}
    paths["spec"].write_bytes(Path(PLANAR_2R).read_bytes())
    paths["scenario"].write_text(BRIEF_SCENARIO)
    paths["urdf"].write_text(TWO_LINK_URDF)
    paths["log"].write_text("t,theta_shoulder,theta_elbow\n0,0,0\n")
    return paths


def argv_of(command, paths, out):
    words, _ = COMMANDS[command]
    return [w.format(out=out, **{k: str(v) for k, v in paths.items()}) for w in words]


def make_device(path, kind=stat.S_IFCHR, rdev=os.makedev(1, 3), mode=0o666):
    """A device node at `path` in a test folder (by default a null device, major 1 minor 3);
    never the machine's own /dev entries."""
    try:
        os.mknod(path, kind | mode, rdev)
    except PermissionError:
        pytest.skip("making a device node needs root (CAP_MKNOD)")
    return path


@contextlib.contextmanager
def fifo_reader(path):
    """A reader of the FIFO `path` from the start (opened without waiting for a writer), reading
    in a thread until the writer closes it; yields the bytearray that receives what it reads."""
    fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    got = bytearray()

    def read():
        poller = select.poll()
        poller.register(fd, select.POLLIN)
        while poller.poll(60_000):        # no POLLHUP before a writer has come and gone
            try:
                chunk = os.read(fd, 1 << 16)
            except BlockingIOError:
                continue
            if not chunk:
                return
            got.extend(chunk)

    thread = threading.Thread(target=read, daemon=True)
    thread.start()
    try:
        yield got
    finally:
        thread.join(60)
        os.close(fd)
        assert not thread.is_alive(), "the FIFO's reader never saw the writer close it"


def leftovers(*folders):
    """Temporary files of a write left in `folders` (there should be none)."""
    return [p for folder in folders for p in Path(folder).iterdir() if p.name.endswith(".tmp")]


# -- refused before any work, for every command --------------------------------------------------


CLASHES = [(command, role, how) for command, (_, roles) in COMMANDS.items() for role in roles
           for how in ("the same path", "another spelling", "a symbolic link", "a hard link")]


@pytest.mark.parametrize("command, role, how", CLASHES,
                         ids=[f"{c} = the {r}, {h}" for c, r, h in CLASHES])
def test_an_output_that_is_an_input_exits_2_and_leaves_it(tmp_path, capsys, no_work, inputs,
                                                         command, role, how):
    source = inputs[role]
    before = source.read_bytes()
    if how == "the same path":
        out = str(source)
    elif how == "another spelling":
        (tmp_path / "sub").mkdir()
        out = f"{tmp_path}/sub/../{source.name}"
    else:
        out = str(tmp_path / "output")
        if how == "a symbolic link":
            os.symlink(source.name, out)
        else:
            os.link(source, out)
    code = main(argv_of(command, inputs, out))
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err, err
    assert f"is the command's input {source}; give another file" in err, err
    assert source.read_bytes() == before
    assert how != "a symbolic link" or os.readlink(out) == source.name


def _loop(tmp_path):
    os.symlink("loop_b", tmp_path / "loop_a")
    os.symlink("loop_a", tmp_path / "loop_b")
    return tmp_path / "loop_a"


def _link_into_missing_folder(tmp_path):
    os.symlink("missing/out.json", tmp_path / "link")
    return tmp_path / "link"


def _link_to_folder(tmp_path):
    (tmp_path / "folder").mkdir()
    os.symlink("folder", tmp_path / "link")
    return tmp_path / "link"


def _socket(tmp_path):
    server = socket.socket(socket.AF_UNIX)
    with contextlib.chdir(tmp_path):          # a short name: AF_UNIX paths end at 108 bytes
        server.bind("sock")
    server.close()
    return tmp_path / "sock"


def _block_device(tmp_path):
    return make_device(tmp_path / "disk", stat.S_IFBLK, os.makedev(7, 0), 0o600)   # a loop device


REFUSED = {"a loop of symbolic links": (_loop, "is a loop of symbolic links"),
           "a link into a missing folder": (_link_into_missing_folder,
                                            "does not exist (flexarm creates no folder through a "
                                            "symbolic link)"),
           "a link to a folder": (_link_to_folder, "is a folder; give a file name"),
           "a socket": (_socket, "is a socket"),
           "a block device": (_block_device, "is a block device")}


@pytest.mark.parametrize("case", REFUSED)
@pytest.mark.parametrize("command", COMMANDS)
def test_what_no_output_can_be_written_to_exits_2_before_any_work(tmp_path, capsys, no_work,
                                                                  inputs, command, case):
    make, words = REFUSED[case]
    out = make(tmp_path)
    kind = stat.S_IFMT(os.lstat(out).st_mode)
    code = main(argv_of(command, inputs, out))
    err = capsys.readouterr().err
    assert code == 2 and words in err and str(out) in err and "Traceback" not in err, err
    assert stat.S_IFMT(os.lstat(out).st_mode) == kind        # left as it was
    assert not (tmp_path / "missing").exists()


@pytest.mark.parametrize("how", ["the same path", "another spelling", "a symbolic link",
                                 "a hard link"])
def test_two_outputs_of_one_command_cannot_be_one_file(tmp_path, capsys, no_work, how):
    first = tmp_path / "tuned.yaml"
    first.write_text("mine")
    second = {"the same path": str(first), "another spelling": f"{tmp_path}/./tuned.yaml",
              "a symbolic link": str(tmp_path / "link"), "a hard link": str(tmp_path / "hard")}[how]
    if how == "a symbolic link":
        os.symlink("tuned.yaml", second)
    elif how == "a hard link":
        os.link(first, second)
    code = main(["tune", PENDULUM, "-o", str(first), "--json", second])
    err = capsys.readouterr().err
    assert code == 2 and f"is the same file as -o {first}; give each output its own file" in err
    assert first.read_text() == "mine"


# -- the writes, on import-urdf (every case) -----------------------------------------------------


def _import(inputs, out):
    return main(argv_of("import-urdf -o", inputs, out))


def test_a_character_device_is_written_through_and_stays_one(tmp_path, capsys, inputs):
    null = make_device(tmp_path / "null")
    before = os.lstat(null)
    assert _import(inputs, null) == 0, capsys.readouterr().err
    after = os.lstat(null)
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev
    assert after.st_ino == before.st_ino                    # the same node: never replaced
    assert leftovers(tmp_path) == []


def test_a_fifo_with_a_reader_gets_the_bytes_and_stays_a_fifo(tmp_path, capsys, inputs):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with deadline(60), fifo_reader(fifo) as got:
        assert _import(inputs, fifo) == 0, capsys.readouterr().err
    assert got.decode().startswith("# Made by: flexarm import-urdf") and "name: two_link" in got.decode()
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_a_fifo_no_one_reads_exits_2_without_waiting(tmp_path, capsys, inputs):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with deadline(60):
        code = _import(inputs, fifo)
    err = capsys.readouterr().err
    assert code == 2 and f"-o {fifo}: is a FIFO that no process reads" in err, err
    assert "Traceback" not in err and stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_a_symbolic_link_stays_a_link_and_its_target_gets_the_content(tmp_path, capsys, inputs):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    target = elsewhere / "arm.yaml"
    target.write_text("old")
    os.chmod(target, 0o640)
    os.symlink("elsewhere/arm.yaml", tmp_path / "hop")
    os.symlink("hop", tmp_path / "link")                     # two links to follow
    assert _import(inputs, tmp_path / "link") == 0, capsys.readouterr().err
    assert os.readlink(tmp_path / "link") == "hop" and os.readlink(tmp_path / "hop") == "elsewhere/arm.yaml"
    assert target.read_text().startswith("# Made by: flexarm import-urdf")
    assert stat.S_IMODE(target.stat().st_mode) == 0o640      # its permission bits kept
    assert leftovers(tmp_path, elsewhere) == []


def test_a_link_to_nothing_creates_its_target(tmp_path, capsys, inputs):
    os.symlink("made.yaml", tmp_path / "link")
    assert _import(inputs, tmp_path / "link") == 0, capsys.readouterr().err
    assert os.readlink(tmp_path / "link") == "made.yaml"
    assert (tmp_path / "made.yaml").read_text().startswith("# Made by: flexarm import-urdf")
    assert stat.S_IMODE((tmp_path / "made.yaml").stat().st_mode) == 0o644


def test_a_regular_file_is_replaced_with_its_mode_and_new_folders_are_made(tmp_path, capsys,
                                                                           inputs):
    kept = tmp_path / "kept.yaml"
    kept.write_text("old")
    os.chmod(kept, 0o600)
    assert _import(inputs, kept) == 0
    assert kept.read_text().startswith("# Made by") and stat.S_IMODE(kept.stat().st_mode) == 0o600
    new = tmp_path / "new" / "deeper" / "arm.yaml"
    assert _import(inputs, new) == 0, capsys.readouterr().err
    assert new.is_file() and stat.S_IMODE(new.stat().st_mode) == 0o644
    assert leftovers(tmp_path) == []


# -- the writes, once on each other command -----------------------------------------------------


def test_simulate_json_into_a_fifo(tmp_path, capsys):
    scenario = tmp_path / "brief.yaml"
    scenario.write_text(BRIEF_SCENARIO)
    fifo = tmp_path / "metrics"
    os.mkfifo(fifo)
    with deadline(300), fifo_reader(fifo) as got:
        code = main(["simulate", PLANAR_2R, "--scenario", str(scenario), "--duration", "0.05",
                     "--json", str(fifo)])
    assert code == 0, capsys.readouterr().err
    assert json.loads(got.decode())["scenario"] == "brief_run"
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)


def test_tune_writes_a_link_and_a_device(tmp_path, capsys):
    target = tmp_path / "target.yaml"
    target.write_text("old")
    os.symlink("target.yaml", tmp_path / "link.yaml")
    null = make_device(tmp_path / "null")
    assert main(["tune", PENDULUM, "-o", str(tmp_path / "link.yaml"), "--json", str(null)]) == 0
    assert os.readlink(tmp_path / "link.yaml") == "target.yaml"
    assert "Kp" in target.read_text() and stat.S_ISCHR(os.lstat(null).st_mode)
    # two outputs through one device are no clash: nothing is replaced
    assert main(["tune", PENDULUM, "-o", str(null), "--json", str(null)]) == 0, \
        capsys.readouterr().err
    assert stat.S_ISCHR(os.lstat(null).st_mode) and leftovers(tmp_path) == []


def test_fmu_into_a_character_device(tmp_path, capsys):
    null = make_device(tmp_path / "null")
    assert main(["fmu", PENDULUM, "-o", str(null)]) == 0
    said = capsys.readouterr().out
    assert f"wrote {null}: FMI 2.0 Model Exchange" in said      # no size for a device
    assert stat.S_ISCHR(os.lstat(null).st_mode) and leftovers(tmp_path) == []


@pytest.fixture(scope="module")
def identify_log(tmp_path_factory):
    """A log of planar_2r moving (t, theta_J, thetadot_J, tau_J), noise-free."""
    import numpy as np

    from flexarm.sim.run import simulate
    from flexarm.spec.scenario import load_scenario_text

    model = flexarm.derive(flexarm.load_spec(PLANAR_2R))
    run = simulate(model, load_scenario_text(LOG_SCENARIO, "identify_log.yaml"), "c")
    x, nj = run["x"], model.nj
    columns = [run.t, *x[:, :nj].T, *x[:, model.n:model.n + nj].T, *run["tau"].T]
    names = ["t"] + [f"{k}_{j}" for k in ("theta", "thetadot", "tau") for j in model.joint_names]
    path = tmp_path_factory.mktemp("identify") / "log.csv"
    np.savetxt(path, np.column_stack(columns), delimiter=",", header=",".join(names),
               comments="", fmt="%.17g")
    return path


def test_identify_json_through_a_link_into_another_folder(tmp_path, capsys, identify_log):
    (tmp_path / "results").mkdir()
    os.symlink("results/identified.json", tmp_path / "latest.json")    # a link to nothing yet
    code = main(["identify", PLANAR_2R, str(identify_log), "--json", str(tmp_path / "latest.json")])
    assert code == 0, capsys.readouterr().err
    assert os.readlink(tmp_path / "latest.json") == "results/identified.json"
    assert "runtime" in json.loads((tmp_path / "results" / "identified.json").read_text())


# -- no permission: checked as an unprivileged user ---------------------------------------------
#
# As root os.access grants every write, so the refusals of a read-only folder or file are run
# as the user nobody (uid 65534) in a forked child; run by another user, the test runs as that
# user in-process. Only a root that cannot change its uid (no CAP_SETUID) skips, saying so.

NOBODY = 65534


def as_unprivileged(call):
    """call()'s JSON-able result, run as an unprivileged user (see above)."""
    if os.geteuid() != 0:
        return call()
    reader, writer = os.pipe()
    pid = os.fork()
    if pid == 0:                                             # the child: never back into pytest
        try:
            os.close(reader)
            try:
                os.setgroups([])
                os.setgid(NOBODY)
                os.setuid(NOBODY)
            except PermissionError as exc:
                result = {"skip": f"root here cannot become uid {NOBODY} ({exc})"}
            else:
                result = {"value": call()}
            os.write(writer, json.dumps(result).encode())
        except BaseException as exc:                         # noqa: BLE001 (reported to the parent)
            os.write(writer, json.dumps({"error": repr(exc)}).encode())
        finally:
            os._exit(0)
    os.close(writer)
    with os.fdopen(reader, "rb") as pipe:
        data = pipe.read()
    os.waitpid(pid, 0)
    result = json.loads(data)
    if "skip" in result:
        pytest.skip(result["skip"])
    assert "error" not in result, result["error"]
    return result["value"]


@pytest.fixture
def shared(tmp_path):
    """A folder an unprivileged user can reach (tmp_path's parents are root's alone): `ro` is
    root's and read-only, `mine` belongs to the unprivileged user; the URDF is readable."""
    base = Path(tempfile.mkdtemp(prefix="flexarm-outputs-"))
    os.chmod(base, 0o755)
    (base / "robot.urdf").write_text(TWO_LINK_URDF)
    (base / "ro").mkdir(mode=0o555)
    (base / "ro" / "theirs.yaml").write_text("root's")
    (base / "mine").mkdir()
    if os.geteuid() == 0:
        os.chown(base / "mine", NOBODY, NOBODY)
    yield base
    os.chmod(base / "ro", 0o755)
    shutil.rmtree(base)


def _read_only_file(base):
    path = base / "mine" / "locked.yaml"
    path.write_text("mine")
    os.chmod(path, 0o444)
    return path


def _link_into_read_only_folder(base):
    os.symlink("../ro/new.yaml", base / "mine" / "link.yaml")
    return base / "mine" / "link.yaml"


def _link_to_a_file_not_mine(base):
    os.symlink("../ro/theirs.yaml", base / "mine" / "theirs.yaml")
    return base / "mine" / "theirs.yaml"


def _read_only_device(base):
    return make_device(base / "mine" / "null", mode=0o444)


UNWRITABLE = {"a read-only folder": (lambda base: base / "ro" / "arm.yaml",
                                     "ro is not a writable folder"),
              "a read-only file": (_read_only_file, "exists and is not writable"),
              "a link into a read-only folder": (_link_into_read_only_folder,
                                                 "ro is not a writable folder"),
              "a link to a file not mine": (_link_to_a_file_not_mine, "exists and is not writable"),
              "a read-only device": (_read_only_device, "is not writable"),
              "a new file of mine (the control)": (lambda base: base / "mine" / "arm.yaml", None)}


@pytest.mark.parametrize("case", UNWRITABLE)
def test_an_output_without_write_permission_exits_2_before_any_work(shared, no_work, case):
    make, words = UNWRITABLE[case]
    out = make(shared)
    before = out.read_bytes() if out.is_file() else None

    def run():
        with contextlib.redirect_stderr(io.StringIO()) as err:
            code = main(["import-urdf", str(shared / "robot.urdf"), "--tip", "tip", "-o", str(out)])
        return code, err.getvalue()

    code, err = as_unprivileged(run)
    if words is None:
        assert code == 0 and out.read_text().startswith("# Made by"), err
        return
    assert code == 2 and f"-o {out}" in err and words in err and "Traceback" not in err, err
    assert before is None or out.read_bytes() == before
    assert list((shared / "ro").iterdir()) == [shared / "ro" / "theirs.yaml"]
