"""`flexarm verify` on the paper's arm: every check passes, and the passivity deficit behaves as
the paper says: the collocated map (mu = 0) is passive, for mu < 1 the deficit shrinks as the
payload grows (payload dominance, section 3), and for mu > 1 it does not."""
from __future__ import annotations

import json
from functools import lru_cache

import numpy as np

from helpers import ROOT
from flexarm.cli import main

PAPER = str(ROOT / "robot_specs" / "canterbury_arm.yaml")


@lru_cache(maxsize=None)
def report():
    import io
    import contextlib
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["verify", PAPER, "--pose", "pi/8,7*pi/16,pi/3", "--json"]) == 0
    return json.loads(out.getvalue())


def test_every_check_passes():
    r = report()
    assert r["passed"]
    assert r["codegen"]["worst"]["c_vs_python"] < 1e-12
    assert r["codegen"]["worst"]["c_vs_reference"] < 1e-10
    assert r["mass_matrix"]["min_eigenvalue"] > 0 and r["mass_matrix"]["skew_error"] < 1e-12
    assert r["energy_balance"]["worst_relative_error"] < 1e-8
    assert r["storage_identity"]["available"] and r["storage_identity"]["worst_relative_error"] < 1e-8


def test_passivity_deficit_follows_the_paper():
    p = report()["passivity_deficit"]
    assert p["mu"] == [0.0, 0.5, 0.92, 1.0, 1.2] and p["payload_scale"] == [1.0, 10.0, 100.0]
    d = np.array(p["deficit"])          # rows: payload scale, columns: mu
    assert np.all(d <= 0.0)
    assert np.all(d[:, 0] == 0.0)                        # mu = 0: collocated, passive
    for j in (1, 2):                                      # mu = 0.5, 0.92
        assert d[0, j] < 0 and abs(d[1, j]) < abs(d[0, j]) / 5 and abs(d[2, j]) < abs(d[1, j]) / 5
    assert abs(d[2, 4]) > 0.5 * abs(d[0, 4])              # mu = 1.2: no payload makes it passive
    assert abs(d[2, 4]) > 100 * abs(d[2, 2])


def test_text_report(capsys):
    assert main(["verify", PAPER, "--pose", "pi/8,7*pi/16,pi/3"]) == 0
    out = capsys.readouterr().out
    assert "Theorem 1 storage identity" in out and out.rstrip().endswith("verified")


def test_singular_pose_is_refused(capsys):
    assert main(["verify", PAPER, "--pose", "0.1,0,0.2"]) == 1
    err = capsys.readouterr().err
    assert "kinematically singular" in err and "pick another --pose" in err and "Traceback" not in err


def test_rigid_arm_is_refused(capsys):
    assert main(["verify", str(ROOT / "robot_specs" / "planar_2r.yaml"), "--pose", "0,1"]) == 1
    assert "needs a flexible arm" in capsys.readouterr().err
