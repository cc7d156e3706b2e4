"""The cache ($FLEXARM_CACHE) trusts nothing it holds: a simulation library that was truncated,
deleted or altered is built again (its sha256, recorded at build time, is checked before it is
loaded), a corrupted compiled template is compiled again and rewritten, an entry is installed
atomically (a concurrent builder's wins), and a cache directory that cannot be written is
replaced, with one warning, by a private temporary one. Runs that load a damaged library are
separate processes (a truncated library is a SIGBUS)."""
from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import shutil
import struct
import subprocess
import sys

import pytest

from helpers import ROOT, model_of
from flexarm import cache, pipeline
from flexarm.cli import main
from flexarm.sim import backends

PAPER = str(ROOT / "robot_specs" / "canterbury_arm.yaml")
FIXED = ROOT / "robot_specs" / "scenarios" / "paper_fixed.yaml"
PLANAR = str(ROOT / "robot_specs" / "planar_2r.yaml")
PLANAR_SCENARIO = """name: planar
duration: 1.0
sample_rate: 200.0
substeps: 5
trajectory: {kind: joint_quintic, start: [0, pi/2], end: [pi/8, pi/3], move_time: 0.5}
controller: {mode: fixed, mu: 0.0, Kp: [400.0, 400.0], Kd: [10.0, 10.0]}
"""
REALISTIC = ("sensing: {model: ideal}", "sensing: {model: realistic, encoder_counts: 65536, "
             "curvature_noise: 0.0005, seed: 3}")


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    """A cache holding the paper arm's simulation library, and the metrics of a run on it."""
    root = tmp_path_factory.mktemp("pristine")
    scenario = root / "realistic.yaml"
    scenario.write_text(FIXED.read_text().replace(*REALISTIC))
    metrics = _simulate(root / "cache", scenario, root / "m.json")
    assert metrics["completed"]
    entries = [p for p in (root / "cache").iterdir() if backends.library_valid(p)]
    assert len(entries) == 1
    return root / "cache", entries[0].name, scenario, metrics


def _simulate(cache_dir, scenario, out_json, *extra, code=0):
    done = subprocess.run([sys.executable, "-m", "flexarm", "simulate", PAPER, "--scenario",
                           str(scenario), "--duration", "0.1", "--json", str(out_json), *extra],
                          env=dict(os.environ, FLEXARM_CACHE=str(cache_dir)),
                          capture_output=True, text=True)
    assert done.returncode == code, done.stdout + done.stderr
    assert "Traceback" not in done.stderr
    return json.loads(out_json.read_text()) if code == 0 else done


def _copy(pristine, tmp_path):
    root, entry, _, _ = pristine
    shutil.copytree(root, tmp_path / "cache", symlinks=True)
    return tmp_path / "cache", tmp_path / "cache" / entry


def _same_run(a, b):
    skip = {"wall_time_s", "realtime_factor"}
    return {k: v for k, v in a.items() if k not in skip} == {k: v for k, v in b.items()
                                                             if k not in skip}


def _rodata(path):
    """(offset, size) of the .rodata section of an ELF64 little-endian shared library."""
    data = path.read_bytes()
    shoff, = struct.unpack_from("<Q", data, 0x28)
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)

    def section(i):
        name, _, _, _, offset, size = struct.unpack_from("<IIQQQQ", data, shoff + i * shentsize)
        return name, offset, size

    _, names, _ = section(shstrndx)
    for i in range(shnum):
        name, offset, size = section(i)
        if data[names + name:names + name + 8] == b".rodata\0":
            return offset, size
    raise AssertionError("no .rodata")


def test_a_truncated_library_is_rebuilt(pristine, tmp_path):
    """It was a SIGBUS (exit -7) on every later run."""
    cache_dir, entry = _copy(pristine, tmp_path)
    library = entry / backends.LIBRARY
    os.chmod(library, 0o755)
    os.truncate(library, library.stat().st_size // 2)
    assert _same_run(_simulate(cache_dir, pristine[2], tmp_path / "m.json"), pristine[3])
    assert backends.library_valid(entry)          # repaired in place, under its own key


def test_a_deleted_library_is_rebuilt(pristine, tmp_path):
    """It was "cannot open shared object file" forever (the entry directory was still there)."""
    cache_dir, entry = _copy(pristine, tmp_path)
    (entry / backends.LIBRARY).unlink()
    assert _same_run(_simulate(cache_dir, pristine[2], tmp_path / "m.json"), pristine[3])
    assert backends.library_valid(entry)


def test_a_missing_digest_rebuilds_the_entry(pristine, tmp_path):
    cache_dir, entry = _copy(pristine, tmp_path)
    (entry / backends.LIBRARY_DIGEST).unlink()
    assert _same_run(_simulate(cache_dir, pristine[2], tmp_path / "m.json"), pristine[3])
    assert backends.library_valid(entry)


def test_three_changed_constants_are_caught(pristine, tmp_path):
    """Three doubles of the library's .rodata scaled by 1.5: trusted, they give other numbers with
    exit 0; checked against the recorded sha256, the library is built again."""
    cache_dir, entry = _copy(pristine, tmp_path)
    library = entry / backends.LIBRARY
    os.chmod(library, 0o755)
    data = bytearray(library.read_bytes())
    offset, size = _rodata(library)
    changed = 0
    for at in range(offset, offset + size - 7, 8):
        value, = struct.unpack_from("<d", data, at)
        if 0.01 < abs(value) < 100 and changed < 3:
            struct.pack_into("<d", data, at, 1.5 * value)
            changed += 1
    assert changed == 3
    library.write_bytes(bytes(data))
    # what trusting it gave: the same run, other metrics, exit 0
    trusting = subprocess.run(
        [sys.executable, "-c", "import sys; from flexarm.sim import backends; "
         "backends.library_valid = lambda entry: True; from flexarm.cli import main; "
         "sys.exit(main(sys.argv[1:]))", "simulate", PAPER, "--scenario", str(pristine[2]),
         "--duration", "0.1", "--json", str(tmp_path / "trusted.json")],
        env=dict(os.environ, FLEXARM_CACHE=str(cache_dir)), capture_output=True, text=True)
    assert trusting.returncode == 0, trusting.stderr
    assert not _same_run(json.loads((tmp_path / "trusted.json").read_text()), pristine[3])
    assert _same_run(_simulate(cache_dir, pristine[2], tmp_path / "m.json"), pristine[3])
    assert backends.library_valid(entry)


def test_corrupted_compiled_templates_are_compiled_again(tmp_path, monkeypatch, capsys):
    """A truncated file of the template cache was an UnpicklingError on every `generate`."""
    monkeypatch.setenv("FLEXARM_CACHE", str(tmp_path / "cache"))
    assert main(["generate", PLANAR, "-o", str(tmp_path / "a")]) == 0
    templates = tmp_path / "cache" / "templates"
    files = sorted(templates.iterdir())
    good = {p.name for p in files}
    assert len(files) >= 10
    for k, path in enumerate(files):
        data = path.read_bytes()
        if k % 3 == 0:
            path.write_bytes(data[:30])                      # truncated
        elif k % 3 == 1:
            path.write_bytes(data[:40] + b"\xff" * 8 + data[48:])   # bytes changed
        else:
            payload = b"j2 not a bucket" * 4                 # a valid digest over garbage
            path.write_bytes(hashlib.sha256(payload).digest() + payload)
    assert main(["generate", PLANAR, "-o", str(tmp_path / "b")]) == 0
    assert "Traceback" not in capsys.readouterr().err
    for path in templates.iterdir():                      # each bad file rewritten whole
        data = path.read_bytes()
        assert path.name in good and len(data) > 100
        assert hashlib.sha256(data[32:]).digest() == data[:32]
    for name in os.listdir(tmp_path / "a"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()


def test_an_unwritable_cache_falls_back_to_a_temporary_one(tmp_path, monkeypatch, capsys):
    """A cache path under a regular file (cannot be created): simulate failed with the OSError."""
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("FLEXARM_CACHE", str(blocker / "cache"))
    assert main(["simulate", PAPER, "--scenario", str(FIXED), "--duration", "0.05"]) == 0
    out, err = capsys.readouterr()
    warnings = [line for line in err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and "using a temporary cache" in warnings[0], err
    assert "status: completed" in out
    assert cache.in_fallback(cache.cache_root())


def test_a_read_only_cache_directory_falls_back(tmp_path, monkeypatch, capsys):
    """An empty read-only cache directory: simulate failed ([Errno 30] Read-only file system on
    its temporary build directory). As root, a read-only directory is writable, so the directory
    is made read-only by a read-only bind mount in a private mount namespace (unshare -m)."""
    readonly = tmp_path / "readonly"
    readonly.mkdir()
    command = [sys.executable, "-m", "flexarm", "simulate", PAPER, "--scenario", str(FIXED),
               "--duration", "0.05"]
    if os.geteuid() != 0:
        os.chmod(readonly, 0o555)
        try:
            done = subprocess.run(command, env=dict(os.environ, FLEXARM_CACHE=str(readonly)),
                                  capture_output=True, text=True)
        finally:
            os.chmod(readonly, 0o755)
    else:
        unshare = shutil.which("unshare")
        mount = f"mount --bind {readonly} {readonly} && mount -o remount,bind,ro {readonly}"
        # as root a mode is no barrier: a read-only bind mount in a private mount namespace is
        assert unshare and subprocess.run([unshare, "-m", "sh", "-c", mount],
                                          capture_output=True).returncode == 0, \
            "as root this test needs `unshare -m` (util-linux) for a read-only directory"
        done = subprocess.run([unshare, "-m", "sh", "-c", f"{mount} && exec \"$@\"", "sh",
                               *command], env=dict(os.environ, FLEXARM_CACHE=str(readonly)),
                              capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stderr.count("warning") == 1 and "using a temporary cache" in done.stderr
    assert "status: completed" in done.stdout and not any(readonly.iterdir())


def test_a_failed_write_in_a_usable_cache_falls_back(tmp_path, monkeypatch, capsys):
    """The directory passes the check but a write in it fails (a full disk): the same fallback."""
    monkeypatch.setenv("FLEXARM_CACHE", str(tmp_path / "cache"))
    real = backends._install

    def install(root, name, make, valid):
        if not cache.in_fallback(root):
            raise OSError(28, "No space left on device")
        return real(root, name, make, valid)

    monkeypatch.setattr(backends, "_install", install)
    made = pipeline.render(model_of("planar_2r"))
    library = backends.build_c(made, made)
    assert cache.in_fallback(library.parent.parent) and backends.library_valid(library.parent)
    assert "No space left on device" in capsys.readouterr().err


def test_entries_are_installed_atomically_and_a_concurrent_builder_wins(tmp_path):
    def valid(entry):
        return (entry / "ok").is_file()

    def make_raced(directory):       # another process installs the entry while this one builds
        (directory / "ok").write_text("mine")
        other = tmp_path / ".other"
        other.mkdir()
        (other / "ok").write_text("theirs")
        os.rename(other, tmp_path / "entry")

    assert (backends._install(tmp_path, "entry", make_raced, valid) / "ok").read_text() == "theirs"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["entry"]      # no temporary left

    # a bad entry in the way (no "ok": a partial or corrupt one) is replaced
    shutil.rmtree(tmp_path / "entry")
    (tmp_path / "entry").mkdir()
    (tmp_path / "entry" / "junk").write_text("")
    made = backends._install(tmp_path, "entry", lambda d: (d / "ok").write_text("new"), valid)
    assert (made / "ok").read_text() == "new" and not (made / "junk").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["entry"]

    # a failed build leaves nothing behind
    def broken(directory):
        (directory / "half").write_text("")
        raise RuntimeError("compiler died")

    with pytest.raises(RuntimeError):
        backends._install(tmp_path, "other", broken, valid)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["entry"]


def test_two_processes_building_the_same_entry(tmp_path):
    """Two `simulate` runs on an empty cache at once: both succeed, one entry remains."""
    env = dict(os.environ, FLEXARM_CACHE=str(tmp_path / "cache"))
    scenario = tmp_path / "planar.yaml"
    scenario.write_text(PLANAR_SCENARIO)
    command = [sys.executable, "-m", "flexarm", "simulate", PLANAR, "--scenario", str(scenario),
               "--duration", "0.05"]
    children = [subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True) for _ in range(2)]
    for child in children:
        out, err = child.communicate(timeout=300)
        assert child.returncode == 0, err
        assert "status: completed" in out
    # beside the results kept by content (lowered kernels, tuned gains, formatted C, the basis
    # check), the
    # templates and the Python modules: one library, no half-built entry
    from flexarm.emit.emit import FORMAT_CACHE_KIND
    from flexarm.model.basis_check import CACHE_KIND as BASIS_KIND
    from flexarm.pipeline import LOWERED_KIND
    from flexarm.tuning.defaults import CACHE_KIND
    kept = ("templates", FORMAT_CACHE_KIND, CACHE_KIND, LOWERED_KIND, BASIS_KIND)
    entries = [p for p in (tmp_path / "cache").iterdir()
               if p.name not in kept and not p.name.startswith("py-")]
    assert len(entries) == 1 and backends.library_valid(entries[0])


# -- results kept by content: the tuned default gains, clang-format's output, the test builds ----

def _entries(cache_dir, kind):
    return sorted((cache_dir / kind).glob("*.json"))


def test_tuned_defaults_are_read_back_and_a_bad_entry_is_tuned_again(tmp_path, monkeypatch, capsys):
    from flexarm.tuning import defaults
    monkeypatch.setenv("FLEXARM_CACHE", str(tmp_path / "cache"))
    assert main(["generate", PLANAR, "-o", str(tmp_path / "a")]) == 0
    [entry] = _entries(tmp_path / "cache", defaults.CACHE_KIND)
    # the second generation (a new model of the same spec) does not tune: it reads them back
    tuned = []
    real = defaults.controller_defaults
    monkeypatch.setattr(defaults, "controller_defaults", lambda *a: tuned.append(1) or real(*a))
    assert main(["generate", PLANAR, "-o", str(tmp_path / "b")]) == 0
    assert tuned == []
    # an entry whose data no longer matches its digest, or holds another arm's sizes, is tuned again
    stored = json.loads(entry.read_text())
    for bad in ({**stored, "data": {**stored["data"], "mu": 0.5}},
                {**stored, "digest": "0" * 64},
                {**stored, "data": {**stored["data"], "Kp": [1.0]},
                 "digest": cache._digest({**stored["data"], "Kp": [1.0]})}):
        entry.write_text(json.dumps(bad))
        assert main(["generate", PLANAR, "-o", str(tmp_path / "c")]) == 0
        assert len(tuned) == 1 and json.loads(entry.read_text()) == stored    # rewritten whole
        tuned.clear()
        for name in os.listdir(tmp_path / "a"):
            assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "c" / name).read_bytes()
        shutil.rmtree(tmp_path / "c")
    entry.write_text("{ truncated")
    assert main(["generate", PLANAR, "-o", str(tmp_path / "c")]) == 0
    assert len(tuned) == 1 and "Traceback" not in capsys.readouterr().err


def test_the_tuned_defaults_key_is_the_arms_data_not_its_file(tmp_path):
    from flexarm.spec import load_spec_text
    from flexarm.tuning.defaults import defaults_key
    text = (ROOT / "robot_specs" / "planar_2r.yaml").read_text()
    base = defaults_key(load_spec_text(text, "a.yaml"))
    # another file name and layout: the same arm, the same gains
    assert defaults_key(load_spec_text("# a comment\n" + text, "b.yaml")) == base
    spec = load_spec_text(text, "a.yaml")
    assert defaults_key(dataclasses.replace(spec, payload=spec.payload.scaled(2.0))) != base


def test_formatted_c_is_read_back_and_a_bad_entry_is_formatted_again(tmp_path, monkeypatch):
    from flexarm.emit import emit
    monkeypatch.setenv("FLEXARM_CACHE", str(tmp_path / "cache"))
    assert main(["generate", PLANAR, "-o", str(tmp_path / "a")]) == 0
    entries = _entries(tmp_path / "cache", emit.FORMAT_CACHE_KIND)
    assert len(entries) >= 5
    runs = []
    real = emit.subprocess.run
    monkeypatch.setattr(emit.subprocess, "run", lambda cmd, **kw: runs.append(cmd) or real(cmd, **kw))
    assert main(["generate", PLANAR, "-o", str(tmp_path / "b")]) == 0
    assert not any("clang-format" in str(c[0]) for c in runs)     # every file read back
    stored = json.loads(entries[0].read_text())
    entries[0].write_text(json.dumps({**stored, "data": "int broken;\n"}))   # digest no longer matches
    assert main(["generate", PLANAR, "-o", str(tmp_path / "c")]) == 0
    formatted = [c for c in runs if "clang-format" in str(c[0])]
    assert len(formatted) == 1 and len([a for a in formatted[0] if a.endswith(emit.C_SUFFIXES)]) == 1
    for name in os.listdir(tmp_path / "a"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "c" / name).read_bytes()


def test_a_shared_library_is_built_once_per_content_and_checked(tmp_path, monkeypatch):
    from flexarm.verify import clib
    monkeypatch.setenv("FLEXARM_CACHE", str(tmp_path / "cache"))
    src = tmp_path / "src"
    src.mkdir()
    (src / "k.h").write_text("#define K 2\n")
    (src / "f.c").write_text('#include "k.h"\nint f(int x) { return K * x; }\n')
    compiles = []
    real = clib.subprocess.run
    monkeypatch.setattr(clib.subprocess, "run",
                        lambda cmd, **kw: (compiles.append(cmd) if "-o" in cmd else None) or real(cmd, **kw))

    def built(out):
        out.mkdir(exist_ok=True)
        lib = clib.compile_shared(src, ["f.c"], "f", out=out)
        return ctypes_call(lib)

    assert built(tmp_path / "a") == 6 and built(tmp_path / "b") == 6 and len(compiles) == 1
    (src / "k.h").write_text("#define K 3\n")              # a header changed: another library
    assert built(tmp_path / "c") == 9 and len(compiles) == 2
    latest = (tmp_path / "c" / "libf.so").read_bytes()
    [entry] = [p for p in (tmp_path / "cache").glob("so-*") if (p / backends.LIBRARY).read_bytes() == latest]
    library = entry / backends.LIBRARY
    os.chmod(library, 0o644)
    library.write_bytes(library.read_bytes()[:100])        # truncated: checked, built again
    assert built(tmp_path / "d") == 9 and len(compiles) == 3


def ctypes_call(lib):
    """f(3) of the library at `lib`, in a child process (a bad library must not reach this one)."""
    code = f"import ctypes; print(ctypes.CDLL({str(lib)!r}).f(3))"
    return int(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              check=True).stdout)


def test_lowered_kernels_are_read_back_and_a_bad_entry_is_lowered_again(tmp_path, monkeypatch):
    monkeypatch.setenv("FLEXARM_CACHE", str(tmp_path / "cache"))
    assert main(["generate", PLANAR, "-o", str(tmp_path / "a")]) == 0
    [entry] = (tmp_path / "cache" / pipeline.LOWERED_KIND).iterdir()
    calls = []
    real = pipeline.lower
    monkeypatch.setattr(pipeline, "lower", lambda *a, **k: calls.append(1) or real(*a, **k))
    assert main(["generate", PLANAR, "-o", str(tmp_path / "b")]) == 0
    assert calls == []                                     # read back, not lowered
    data = entry.read_bytes()
    entry.write_bytes(data[:32] + b"not a pickle" + data[44:])     # no longer its digest
    assert main(["generate", PLANAR, "-o", str(tmp_path / "c")]) == 0
    assert len(calls) == 1 and entry.read_bytes() == data             # lowered again, rewritten
    for name in os.listdir(tmp_path / "a"):
        for other in ("b", "c"):
            assert (tmp_path / "a" / name).read_bytes() == (tmp_path / other / name).read_bytes()
