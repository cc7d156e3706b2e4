"""`flexarm sweep`: grids and Monte Carlo samples, local processes and a Dask LocalCluster giving
the same numbers, the table and plot written, and the paper's claims on the sweep."""
from __future__ import annotations

import csv
import json

import pytest

from helpers import ROOT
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


def test_dask_cluster_gives_the_local_numbers():
    import dask.distributed as distributed   # a test dependency (pyproject's [test] extra)
    spec, scenario = load_spec(PAPER), load_scenario(FIXED)
    points = sw.parse_grid("mu=0.92,1;parameter_error=0,0.2")
    local = sw.sweep(spec, scenario, points, workers=1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        remote = sw.sweep(spec, scenario, points, dask_address=cluster.scheduler_address)
    keys = ("residual_position_error", "max_tracking_position_error", "max_tip_deflection", "max_torque")
    for a, b in zip(local, remote):
        assert {k: a[k] for k in keys} == {k: b[k] for k in keys}


def test_sweep_needs_one_of_grid_or_ranges(tmp_path, capsys):
    assert main(["sweep", PAPER, "--scenario", FIXED, "-o", str(tmp_path)]) == 2
    assert main(["sweep", PAPER, "--scenario", FIXED, "--grid", "mu=1", "--ranges", "mu=0:1",
                 "-o", str(tmp_path)]) == 2
