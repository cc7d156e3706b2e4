"""`flexarm check` in-process (main(argv) -> int) and as the installed console entry points."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from helpers import ROOT, model_of
from flexarm.cli import main, parse_angle

PAPER = str(ROOT / "robot_specs" / "canterbury_arm.yaml")


def check_json(capsys, *args):
    assert main(["check", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_check_prints_the_summary(capsys):
    assert main(["check", PAPER]) == 0
    out = capsys.readouterr().out
    for section in ("coordinates q:", "rigid-robot parameters", "base parameters (9 of 15)",
                    "beam frequencies", "joints locked:", "joints free:",
                    "payload-dominance residual"):
        assert section in out
    assert "q_b5_2" in out


def test_check_json_has_the_contract_keys(capsys):
    s = check_json(capsys, PAPER, "--pose", "pi/8,7*pi/16,pi/3")
    for key in ("beams", "frequencies_hz", "parameters", "base_parameters", "payload_dominance"):
        assert key in s
    assert [b["name"] for b in s["beams"]] == ["b2", "b5"]
    assert all(len(b["frequencies_hz"]) == 2 for b in s["beams"])
    assert set(s["frequencies_hz"]) == {"joints_locked", "joints_free"}
    assert len(s["frequencies_hz"]["joints_locked"]) == 4
    assert s["pose"] == pytest.approx([math.pi / 8, 7 * math.pi / 16, math.pi / 3])
    assert list(s["parameters"])[:5] == ["link1.m", "link1.mx", "link1.my", "link1.Izz", "rotor1.I"]
    assert 0.0 < s["payload_dominance"] < 1.0


def test_check_frequencies_are_the_models(capsys):
    """The JSON numbers are the eigenvalues of the linearised model, recomputed here."""
    s = check_json(capsys, PAPER, "--pose", "0.1,0.9,0.3")
    m = model_of("canterbury_arm")
    q = np.array([0.1, 0.9, 0.3, 0, 0, 0, 0])
    M, K = m.numeric().mass_matrix(q), m.K
    w2 = np.linalg.eigvals(np.linalg.solve(M[3:, 3:], K[3:, 3:]))
    assert np.allclose(sorted(np.sqrt(w2.real) / (2 * np.pi)), s["frequencies_hz"]["joints_locked"],
                       rtol=1e-10, atol=0)
    # joints free: the nonzero eigenvalues of the full pencil (K, M)
    w2_all = np.sort(np.linalg.eigvals(np.linalg.solve(M, K)).real)
    # the rigid-body eigenvalues vanish to rounding of the pencil (entries up to ~1e6)
    assert np.allclose(np.abs(w2_all[:3]), 0, rtol=0, atol=1e-8)
    assert np.allclose(np.sqrt(w2_all[3:]) / (2 * np.pi), s["frequencies_hz"]["joints_free"],
                       rtol=1e-8, atol=0)


def test_payload_dominance_falls_as_the_payload_grows(capsys, tmp_path):
    """The node condition M_tt J_t^-1 J_e = M_te holds better for a larger payload (paper section 3)."""
    text = open(PAPER).read()
    values = []
    for scale in (1, 10, 100):
        spec = tmp_path / f"arm{scale}.yaml"
        spec.write_text(text.replace("payload: {mass: 8.66, first_moment: 0.97103, inertia: 0.48036}",
                                     f"payload: {{mass: {8.66 * scale}, first_moment: "
                                     f"{0.97103 * scale}, inertia: {0.48036 * scale}}}"))
        values.append(check_json(capsys, str(spec), "--pose", "0.1,0.9,0.3")["payload_dominance"])
    assert values[0] > values[1] > values[2]


@pytest.mark.parametrize("pose,message", [("1,2", "expected 3 angles"), ("1,2,x", "cannot read"),
                                          ("1,2,1/0", "cannot read"), ("1,2,__import__", "cannot read")])
def test_bad_pose_exits_2(capsys, pose, message):
    assert main(["check", PAPER, "--pose", pose]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_a_negative_pose_is_written_with_equals(capsys):
    assert main(["check", PAPER, "--pose", "-pi/8,pi/4,0"]) == 2
    assert "--pose=-pi/8,pi/4,0" in capsys.readouterr().err
    s = check_json(capsys, PAPER, "--pose=-pi/8,pi/4,0")
    assert s["pose"][0] == pytest.approx(-math.pi / 8)


def test_usage_error_exits_2(capsys):
    assert main(["frobnicate"]) == 2
    assert main([]) == 2


def test_parse_angle():
    assert parse_angle("7*pi/16") == pytest.approx(7 * math.pi / 16)
    assert parse_angle("-pi/8") == pytest.approx(-math.pi / 8)


def test_entry_points_run():
    for cmd in ([sys.executable, "-m", "flexarm", "check", PAPER], ["flexarm", "check", PAPER]):
        out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
        assert out.startswith("canterbury_arm: 3 joints, 4 elastic coordinates")
