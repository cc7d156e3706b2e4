"""`flexarm sweep`: grids and Monte Carlo samples, local processes and a Dask LocalCluster giving
the same numbers, the table and plot written, and the paper's claims on the sweep."""
from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from helpers import PAPER_RK4, ROOT
from flexarm import load_spec
from flexarm.cli import main
from flexarm.errors import FlexarmError
from flexarm.sim import sweep as sw
from flexarm.spec.scenario import load_scenario

PAPER = str(ROOT / "robot_specs" / "canterbury_arm.yaml")
FIXED = str(ROOT / "robot_specs" / "scenarios" / "paper_fixed.yaml")


def test_grid_and_ranges_parse():
    points = sw.parse_grid("mu=0,0.92;payload_scale=1,2,3")
    assert len(points) == 6 and points[0] == {"mu": 0.0, "payload_scale": 1.0}
    sample = sw.parse_ranges("mu=0.8:1;parameter_error=-0.1:0.1", 5, seed=1)
    assert len(sample) == 5 and all(0.8 <= p["mu"] <= 1 for p in sample)
    assert sample == sw.parse_ranges("mu=0.8:1;parameter_error=-0.1:0.1", 5, seed=1)
    for bad in ("mux=1", "mu", "", "mu=1:0"):
        with pytest.raises(FlexarmError):
            sw.parse_ranges(bad, 2, 0) if ":" in bad else sw.parse_grid(bad)


def test_sweep_cli_shows_the_paper_claims(tmp_path, capsys):
    """mu = 0.92 damps the vibration after the motion, mu = 1 leaves it, mu = 0 tracks the tip
    poorly; every payload from half to ten times the paper's completes (no divergence)."""
    out = tmp_path / "sweep"
    assert main(["sweep", PAPER, "--scenario", FIXED, "--grid",
                 "mu=0,0.92,1;payload_scale=0.5,1,10", "--workers", "2", "-o", str(out)]) == 0
    rows = json.loads((out / "sweep.json").read_text())
    assert len(rows) == 9 and all(r["completed"] for r in rows)
    with open(out / "sweep.csv") as f:
        assert len(list(csv.DictReader(f))) == 9
    assert (out / "sweep.png").stat().st_size > 10000
    residual = {(r["mu"], r["payload_scale"]): r["residual_position_error"] for r in rows}
    for scale in (0.5, 1.0):
        assert residual[(1.0, scale)] > 3 * residual[(0.92, scale)]
        assert residual[(0.0, scale)] > 3 * residual[(0.92, scale)]
    assert "residual (mm)" in capsys.readouterr().out


def test_dask_cluster_gives_the_local_numbers(tmp_path, short):
    """... and the same isolation: a point that raises (a massless model) is a failed row; the
    CLI on the cluster writes its rows as they come, in the points' order at the end."""
    import dask.distributed as distributed   # a test dependency (pyproject's [test] extra)
    spec, scenario = load_spec(PAPER), load_scenario(FIXED)
    points = sw.parse_grid("mu=0.92,1;parameter_error=0,0.2") + [{"parameter_error": -1.0}]
    local = sw.sweep(spec, scenario, points, workers=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote = sw.sweep(spec, scenario, points, dask_address=cluster.scheduler_address)
        out = tmp_path / "sweep"
        assert main(["sweep", PAPER, "--scenario", short, "--grid", "gain_scale=1000,1",
                     "--dask", cluster.scheduler_address, "-o", str(out)]) == 0
    rows = json.loads((out / "sweep.json").read_text())
    assert [(r["gain_scale"], r["completed"]) for r in rows] == [(1000.0, False), (1.0, True)]
    assert sorted(r["index"] for r in _jsonl(out)) == [0, 1]
    keys = ("residual_position_error", "max_tracking_position_error", "max_tip_deflection", "max_torque")
    assert len(remote) == len(points)
    for a, b in zip(local, remote):
        assert {k: a[k] for k in keys} == {k: b[k] for k in keys}
    assert not remote[-1]["completed"] and remote[-1]["error"] == local[-1]["error"]
    assert "double precision" in remote[-1]["error"]


def test_sweep_needs_one_of_grid_or_ranges(tmp_path, capsys):
    assert main(["sweep", PAPER, "--scenario", FIXED, "-o", str(tmp_path)]) == 2
    assert main(["sweep", PAPER, "--scenario", FIXED, "--grid", "mu=1", "--ranges", "mu=0:1",
                 "-o", str(tmp_path)]) == 2


# --- hardening: every point isolated, rows on disk as they finish, --resume, no orphan workers,
# --- every argument checked before any work

import math  # noqa: E402
import os  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import flexarm  # noqa: E402

cli_sweep = sys.modules["flexarm.cli.sweep"]
KILL_GRID = "mu=0.5,0.7,0.9,1"       # 4 points of the short scenario


@pytest.fixture(scope="module")
def short(tmp_path_factory):
    """The paper's fixed scenario cut to 0.2 s (40 samples), at RK4's 1 kHz (helpers.PAPER_RK4,
    the step its failing point's sample was found with): a point runs in about a second."""
    path = tmp_path_factory.mktemp("scenario") / "short.yaml"
    text = Path(FIXED).read_text()
    assert "duration: 6.0" in text
    for old, new in PAPER_RK4:
        text = text.replace(old, new)
    path.write_text(text.replace("duration: 6.0", "duration: 0.2"))
    return str(path)


@pytest.fixture
def no_work(monkeypatch):
    """Fails the test if the sweep loads the spec or runs a point."""
    def refuse(*args, **kwargs):
        raise AssertionError("the sweep started working before refusing its arguments")
    monkeypatch.setattr(flexarm, "load_spec", refuse)
    monkeypatch.setattr(flexarm, "derive", refuse)
    monkeypatch.setattr(sw, "run_point", refuse)


def _jsonl(out):
    return [json.loads(line) for line in (out / "sweep.jsonl").read_text().splitlines()]


def _children(pid):
    """The pids whose parent is `pid` (from /proc)."""
    kids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                kids.append(int(d.name))
    return kids


def _alive(pid):
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] not in ("Z", "X")


def _wait_gone(pids, timeout=15.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end and any(_alive(p) for p in pids):
        time.sleep(0.1)
    return [p for p in pids if _alive(p)]


def _start_cli(args, out, stderr_path):
    """`python -m flexarm sweep ...` in its own session (a process group, like a terminal's job);
    returns (process, worker pids) once sweep.jsonl holds its first row."""
    proc = subprocess.Popen([sys.executable, "-m", "flexarm", "sweep", *args, "-o", str(out)],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                            stderr=open(stderr_path, "w"), start_new_session=True)
    end = time.monotonic() + 180
    jsonl = out / "sweep.jsonl"
    while not (jsonl.is_file() and jsonl.read_text().count("\n") >= 1):
        assert proc.poll() is None, Path(stderr_path).read_text()
        assert time.monotonic() < end, "no row within 180 s"
        time.sleep(0.05)
    return proc, _children(proc.pid)


def test_bad_grids_and_ranges_are_refused_with_reasons():
    cases = {"mu=abc": "not a number", "mu=1,,2": "empty value", "mu=1,": "empty value",
             "mu=0.92,nan": "mu must be finite", "mu=inf": "finite",
             "payload_scale=-1": "payload_scale must be > 0", "payload_scale=0": "> 0",
             "parameter_error=-1": "parameter_error must be > -1", "gain_scale=-0.5": ">= 0",
             "mux=1": "NAME one of", "mu=": "NAME one of", "mu=1;mu=2": "given twice"}
    for text, reason in cases.items():
        with pytest.raises(FlexarmError, match=reason):
            sw.parse_grid(text)
    ranges = {"mu=1:0": "low <= high", "payload_scale=0:2": "> 0", "mu=0.5": "two numbers",
              "mu=a:1": "two numbers", "parameter_error=-1:0": "> -1", "mu=0:nan": "finite"}
    for text, reason in ranges.items():
        with pytest.raises(FlexarmError, match=reason):
            sw.parse_ranges(text, 2, 0)
    with pytest.raises(FlexarmError, match="--samples"):
        sw.parse_ranges("mu=0:1", 0, 0)
    # every problem at once
    with pytest.raises(FlexarmError) as info:
        sw.parse_grid("mu=abc;payload_scale=-1")
    assert "mu=abc" in str(info.value) and "payload_scale=-1" in str(info.value)


def test_a_failing_point_is_a_row_with_its_reason(tmp_path, short, capsys):
    """gain_scale = 1000 makes the loop diverge (status 23 at sample 5); the sweep writes all
    three rows, in the order of the points, the failing one with its reason."""
    out = tmp_path / "sweep"
    assert main(["sweep", PAPER, "--scenario", short, "--grid", "gain_scale=1,1000,2",
                 "--workers", "2", "-o", str(out)]) == 0
    rows = json.loads((out / "sweep.json").read_text())
    assert [r["gain_scale"] for r in rows] == [1.0, 1000.0, 2.0]
    assert [r["completed"] for r in rows] == [True, False, True]
    assert rows[1]["status"] == 23 and "status 23" in rows[1]["error"]
    assert rows[0]["error"] is None and rows[0]["max_torque"] > 0
    with open(out / "sweep.csv") as f:
        table = list(csv.DictReader(f))
    assert list(table[0]) == sw.COLUMNS and "error" in sw.COLUMNS
    assert [t["gain_scale"] for t in table] == ["1.0", "1000.0", "2.0"]   # rewritten in order
    assert "status 23" in table[1]["error"] and table[0]["error"] == ""
    lines = _jsonl(out)
    assert sorted(r["index"] for r in lines) == [0, 1, 2]
    assert (out / "sweep.png").is_file()
    printed = capsys.readouterr()
    assert "point 1: " in printed.out and "stopped at sample 5 of 40" in printed.out
    assert "1 did not complete" in printed.err


def test_exceptions_and_c_statuses_inside_points_are_rows(short):
    """The engine isolates what the CLI refuses up front: nan mu (the C's status 18 at sample 0)
    and a model with no mass (a SpecError while deriving the plant: beyond double precision)."""
    spec, scenario = load_spec(PAPER), load_scenario(short)
    points = [{"mu": math.nan}, {"parameter_error": -1.0}, {"payload_scale": -1.0}]
    rows = sw.sweep(spec, scenario, points, workers=1)
    assert [r["completed"] for r in rows] == [False, False, False]
    assert rows[0]["status"] == 18 and "sample 0 of 40" in rows[0]["error"]
    assert rows[1]["status"] is None and "double precision" in rows[1]["error"]
    assert rows[2]["status"] is not None and rows[2]["payload_scale"] == -1.0
    assert all("\n" not in r["error"] for r in rows)


@pytest.mark.skipif(sw._FORK is None, reason="the fake point reaches the workers by fork")
def test_a_point_that_kills_its_worker_is_a_row(monkeypatch, short):
    """A crash inside a point (here os._exit in the worker) breaks the process pool: the other
    points still run, and only the culprit is a failed row."""
    scenario = load_scenario(short)

    def fake(spec, scenario, point, backend="c"):
        if point["mu"] == 0.6:
            os._exit(3)
        return {**sw.failed_row(scenario, point, None), "completed": True, "status": 0}
    monkeypatch.setattr(sw, "run_point", fake)
    seen = []
    rows = sw.sweep(None, scenario, [{"mu": m} for m in (0.5, 0.6, 0.7, 0.8)], workers=2,
                    on_row=lambda i, r: seen.append(i))
    assert [r["completed"] for r in rows] == [True, False, True, True]
    assert rows[1]["error"] == sw.WORKER_DIED and sorted(seen) == [0, 1, 2, 3]


def test_a_killed_sweep_keeps_its_rows_and_resume_runs_only_the_rest(tmp_path, short,
                                                                    monkeypatch):
    """SIGKILL the CLI after its first row: the finished rows are on disk, whole, its workers die
    with it, and `--resume` runs only the missing points (counted), keeping the others as they
    were (their wall-clock realtime_factor unchanged)."""
    out = tmp_path / "sweep"
    args = [PAPER, "--scenario", short, "--grid", KILL_GRID]
    proc, workers = _start_cli(args + ["--workers", "2"], out, tmp_path / "stderr")
    assert len(workers) == 2
    os.kill(proc.pid, signal.SIGKILL)
    assert proc.wait(timeout=30) == -signal.SIGKILL
    assert _wait_gone(workers) == [], "workers outlived their killed parent"
    kept = _jsonl(out)                      # every line whole
    assert 1 <= len(kept) < 4
    assert not (out / "sweep.json").exists()
    with open(out / "sweep.csv") as f:       # written after sweep.jsonl, the record: a
        table = list(csv.DictReader(f))       # SIGKILL between the two leaves it a row behind
    mus = [r["mu"] for r in kept]
    assert [float(t["mu"]) for t in table] in (mus, mus[:-1])

    ran = []
    real = sw.run_point
    monkeypatch.setattr(sw, "run_point", lambda *a, **k: ran.append(a[2]) or real(*a, **k))
    assert main(["sweep", *args, "--workers", "1", "--resume", "-o", str(out)]) == 0
    assert len(ran) == 4 - len(kept)
    assert {p["mu"] for p in ran}.isdisjoint(r["mu"] for r in kept)
    rows = json.loads((out / "sweep.json").read_text())
    assert [r["mu"] for r in rows] == [0.5, 0.7, 0.9, 1.0] and all(r["completed"] for r in rows)
    for r in kept:
        assert {k: v for k, v in r.items() if k != "index"} == rows[r["index"]]
    assert sorted(r["index"] for r in _jsonl(out)) == [0, 1, 2, 3]
    with open(out / "sweep.csv") as f:
        assert [float(t["mu"]) for t in csv.DictReader(f)] == [0.5, 0.7, 0.9, 1.0]
    # nothing left to do: a second --resume runs no point and writes the same rows
    ran.clear()
    assert main(["sweep", *args, "--workers", "1", "--resume", "-o", str(out)]) == 0
    assert ran == [] and json.loads((out / "sweep.json").read_text()) == rows


def test_ctrl_c_ends_the_sweep_and_its_workers_at_once(tmp_path, short):
    """SIGINT to the process group (a terminal's Ctrl-C) after the first row: exit 130 within
    seconds, no worker left, the finished rows kept whole in both sweep.jsonl and sweep.csv."""
    out = tmp_path / "sweep"
    proc, workers = _start_cli([PAPER, "--scenario", short, "--grid", KILL_GRID,
                                "--workers", "2"], out, tmp_path / "stderr")
    start = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    assert proc.wait(timeout=30) == 130
    assert time.monotonic() - start < 10
    assert _wait_gone(workers) == []
    err = (tmp_path / "stderr").read_text()
    assert "interrupted" in err and "--resume" in err and "Traceback" not in err
    kept = _jsonl(out)
    with open(out / "sweep.csv") as f:
        assert [float(t["mu"]) for t in csv.DictReader(f)] == [r["mu"] for r in kept]
    assert f"{len(kept)} of 4 points done" in err


def test_resume_refuses_another_sweep(tmp_path, short, capsys):
    out = tmp_path / "sweep"
    out.mkdir()
    (out / "sweep.jsonl").write_text('{"index": 0, "mu": 0.5}\n')
    args = ["sweep", PAPER, "--scenario", short, "--grid", "mu=0.5,1", "--resume", "-o", str(out)]
    assert main(args) == 2                        # rows without sweep_meta.json
    assert "no sweep_meta.json" in capsys.readouterr().err
    (out / "sweep_meta.json").write_text(json.dumps({"fingerprint": "another sweep"}))
    assert main(args) == 2
    assert "holds another sweep" in capsys.readouterr().err
    assert (out / "sweep.jsonl").read_text() == '{"index": 0, "mu": 0.5}\n'   # untouched
    assert sorted(p.name for p in out.iterdir()) == ["sweep.jsonl", "sweep_meta.json"]


def test_read_done_skips_a_cut_line_and_rows_of_other_points(tmp_path):
    points = [{"mu": 0.5}, {"mu": 1.0}, {"mu": 0.7}]
    (tmp_path / "sweep_meta.json").write_text(json.dumps({"fingerprint": "k"}))
    row = {k: None for k in sw.COLUMNS}
    lines = [json.dumps({**row, "index": 0, "mu": 0.5}),
             json.dumps({**row, "index": 1, "mu": 0.9}),       # not the point's value
             json.dumps({**row, "index": 7, "mu": 0.5}),       # no such point
             json.dumps({**row, "index": 2, "mu": 0.7})[:40]]  # cut short by a kill
    (tmp_path / "sweep.jsonl").write_text("\n".join(lines))
    assert list(sw.read_done(tmp_path, "k", points)) == [0]


BAD_ARGUMENTS = {
    "non-numeric grid": (["--grid", "mu=abc"], "not a number"),
    "empty grid value": (["--grid", "mu=1,,2"], "empty value"),
    "nan mu": (["--grid", "mu=0.92,nan"], "mu must be finite"),
    "payload_scale <= 0": (["--grid", "payload_scale=-1"], "payload_scale must be > 0"),
    "parameter_error <= -1": (["--grid", "parameter_error=-1"], "parameter_error must be > -1"),
    "gain_scale < 0": (["--grid", "gain_scale=-1"], "gain_scale must be >= 0"),
    "unknown name": (["--grid", "mux=1"], "NAME one of"),
    "low > high": (["--ranges", "mu=1:0"], "low <= high"),
    "samples < 1": (["--ranges", "mu=0:1", "--samples", "0"], "--samples 0: must be between 1 and"),
    "samples too many": (["--ranges", "mu=0:1", "--samples", "1000000000"], "must be between 1 and 100000"),
    "workers < 1": (["--grid", "mu=1", "--workers", "-1"], "--workers -1: must be >= 1"),
    "workers = 0": (["--grid", "mu=1", "--workers", "0"], "--workers 0: must be >= 1"),
    "grid and ranges": (["--grid", "mu=1", "--ranges", "mu=0:1"], "exactly one"),
}


@pytest.mark.parametrize("case", list(BAD_ARGUMENTS))
def test_bad_arguments_exit_2_before_any_work(case, tmp_path, capsys, no_work):
    extra, message = BAD_ARGUMENTS[case]
    out = tmp_path / "sweep"
    assert main(["sweep", PAPER, "--scenario", FIXED, *extra, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


def test_dask_missing_or_unreachable_exits_2_before_any_work(tmp_path, capsys, no_work,
                                                             monkeypatch):
    out = tmp_path / "sweep"
    args = ["sweep", PAPER, "--scenario", FIXED, "--grid", "mu=1", "-o", str(out)]
    with monkeypatch.context() as m:
        m.setitem(sys.modules, "dask.distributed", None)      # as if it were not installed
        assert main(args + ["--dask", "tcp://127.0.0.1:8786"]) == 2
    assert 'pip install "dask[distributed]"' in capsys.readouterr().err
    monkeypatch.setattr(cli_sweep, "DASK_CONNECT_TIMEOUT", 1.0)
    assert main(args + ["--dask", "tcp://127.0.0.1:1"]) == 2   # nothing listens there
    assert "cannot reach a Dask scheduler" in capsys.readouterr().err
    assert not out.exists()


def test_output_that_is_a_file_exits_2_at_once(tmp_path, capsys, no_work):
    target = tmp_path / "results"
    target.write_text("keep me\n")
    start = time.monotonic()
    assert main(["sweep", PAPER, "--scenario", FIXED, "--grid", "mu=0.92,1", "-o",
                 str(target)]) == 2
    assert time.monotonic() - start < 5
    assert "exists and is not a directory" in capsys.readouterr().err
    assert target.read_text() == "keep me\n"
    assert main(["sweep", PAPER, "--scenario", FIXED, "--grid", "mu=1", "-o",
                 str(target / "sub")]) == 2
    assert "is not a directory" in capsys.readouterr().err


def test_output_that_is_not_writable_exits_2(tmp_path, capsys, no_work, monkeypatch):
    monkeypatch.setattr(os, "access", lambda path, mode: False)   # root may write anywhere
    out = tmp_path / "sweep"
    assert main(["sweep", PAPER, "--scenario", FIXED, "--grid", "mu=1", "-o", str(out)]) == 2
    assert "is not writable" in capsys.readouterr().err and not out.exists()


def _rows_before(spec, scenario, points):
    """The rows of the payload points as the sweep made them before runtime parameters: one arm
    derived and built per payload (spec.variants.plant_variant, the payload folded into its code)."""
    from flexarm.model import derive
    from flexarm.sim.run import metrics, simulate
    from flexarm.spec.variants import plant_variant
    out = []
    for point in points:
        arm = derive(plant_variant(spec, point["payload_scale"], name=spec.name))
        out.append(metrics(simulate(arm, scenario, "c")))
    return out


def test_a_payload_sweep_compiles_once_and_gives_the_rows_of_one_build_per_payload(
        tmp_path, monkeypatch):
    """payload_scale and a runtime value (payload.mass) are runtime parameters of one build: a
    fresh cache compiles one simulation library for the whole grid (COMPILE_COUNT), where the
    folded payloads needed one each; the rows are those of the folded builds (the paper's arm has
    clamped_free shapes, which no payload changes) to 1e-9 relative: the arithmetic differs only
    in the order of its rounding."""
    from flexarm.sim import backends
    monkeypatch.setenv("FLEXARM_CACHE", str(tmp_path / "cache"))
    spec, scenario = load_spec(PAPER), load_scenario(FIXED)
    points = sw.parse_grid("payload_scale=0.5,1,2,4", sw.runtime_dimensions(spec))
    before = backends.COMPILE_COUNT[0]
    rows = sw.sweep(spec, scenario, points, workers=1)
    assert backends.COMPILE_COUNT[0] - before == 1
    for row, old in zip(rows, _rows_before(spec, scenario, points)):
        assert row["completed"] and old["completed"]
        error = old["residual_error_after_motion"]
        for got, expected in ((row["residual_position_error"], np.hypot(error[0], error[1])),
                              (row["max_torque"], max(old["max_torque"])),
                              (row["max_tracking_position_error"],
                               np.hypot(*old["max_tracking_error"][:2]))):
            assert abs(got - expected) <= 1e-9 * expected
    masses = sw.parse_grid("payload.mass=2,8.66,20", sw.runtime_dimensions(spec))
    before = backends.COMPILE_COUNT[0]
    by_mass = sw.sweep(spec, scenario, masses, workers=1)
    assert backends.COMPILE_COUNT[0] == before          # the same library, already built
    assert [r["payload.mass"] for r in by_mass] == [2.0, 8.66, 20.0]
    assert all(r["completed"] for r in by_mass)
    assert by_mass[1]["residual_position_error"] == rows[1]["residual_position_error"]


def test_runtime_values_in_the_grid_are_checked_and_written(tmp_path):
    spec = load_spec(PAPER)
    runtime = sw.runtime_dimensions(spec)
    assert set(runtime) == {"payload.mass", "payload.first_moment.x", "payload.first_moment.y",
                            "payload.inertia"}
    for bad, words in (("payload.mass=-1", "payload.mass must be >= 0"),
                       ("payload.mas=1", "expected NAME=VALUES")):
        with pytest.raises(FlexarmError, match=words):
            sw.parse_grid(bad, runtime)
    assert main(["sweep", PAPER, "--scenario", FIXED, "--grid", "b9.mass=1",
                 "-o", str(tmp_path / "bad")]) == 2       # the spec has no such value
    assert not (tmp_path / "bad").exists()
    out = tmp_path / "sweep"
    assert main(["sweep", PAPER, "--scenario", FIXED, "--grid", "payload.mass=4,8",
                 "--workers", "1", "-o", str(out)]) == 0
    with open(out / "sweep.csv") as f:
        rows = list(csv.DictReader(f))
    assert [float(r["payload.mass"]) for r in rows] == [4.0, 8.0]
