"""The elastic-state feedback (controller.mode: lqg): its certificate against the arm's own
structural damping, the nonlinear simulation's decay against the certificate, and the law under
realistic sensing. (C equals Python step for step for it: test_conformance.)

Where the expected values come from:
* the structural decay of the first elastic mode is the arm's own: the real part of the
  lowest-frequency oscillating eigenvalue of its linearisation with the joints free and no torque
  (M, D, K of the model at the pose), the decay the modes ring with when the feedback leaves them
  to their damping;
* the certificate's decay is -ln(spectral radius) x the sample rate of the sampled closed loop
  (flexarm.tuning.lqg.closed_loop), its worst case over the default region searched by
  flexarm.tuning.search;
* the simulated decay is measured on the nonlinear plant (the C backend) by a least-squares line
  through the logarithm of the error's local peaks after a small move.
"""
from __future__ import annotations

import numpy as np
import pytest

from helpers import ROOT, model_of
from flexarm.sim.run import simulate
from flexarm.spec.scenario import load_scenario_text
from flexarm.tuning import motion, search
from flexarm.tuning.certificate import Linearisation, spectral_radius
from flexarm.tuning.lqg import LqgError, LqgWeights, design, equilibrium
from flexarm.tuning.report import default_scenario_text, gains_of_scenario

BANDWIDTH = 20.0    # rad/s, the weights these tests design with (LqgSpec's other defaults)


def lqg_text(model, start=None, end=None, move_time=None, extra=""):
    """The arm's default scenario (its motion, rate and integration) with the lqg law."""
    lines = [line for line in default_scenario_text(model).splitlines()
             if not line.startswith(("  Kp:", "  Kd:", "  mu:"))]
    text = "\n".join(lines).replace("  mode: fixed", f"  mode: lqg\n  lqg: {{bandwidth: {BANDWIDTH}}}")
    if start is not None:
        text = text.replace("  kind: task_quintic", "  kind: joint_quintic")
        out = []
        for line in text.splitlines():
            if line.startswith("  start:"):
                line = f"  start: {list(map(float, start))}"
            elif line.startswith("  end:"):
                line = f"  end: {list(map(float, end))}"
            elif line.startswith("  move_time:"):
                line = f"  move_time: {move_time}"
            out.append(line)
        text = "\n".join(out)
    return text + "\n" + extra


def structural_decay(model, theta):
    """1/s: the decay of the arm's first elastic mode with the joints free (module docstring)."""
    num, n = model.numeric(), model.n
    M = num.mass_matrix(equilibrium(model, theta))
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(M, model.K), -np.linalg.solve(M, model.D)]])
    eig = np.linalg.eigvals(A)
    oscillating = eig[eig.imag > 1e-6]
    return float(-oscillating[np.argmin(np.abs(oscillating))].real)


@pytest.mark.parametrize("arm", ["canterbury_arm", "two_link_flexible"])
def test_certified_decay_is_ten_times_the_structural_damping(arm):
    model = model_of(arm)
    scenario = load_scenario_text(lqg_text(model), f"{arm}_lqg.yaml")
    gains = gains_of_scenario(model, scenario)
    lin = Linearisation(model.spec, model, scenario.sample_rate, "lqg")
    region = search.region_of(model, scenario.trajectory, (0.5, 2.0))
    cert = search.worst_case(lin, gains, region)
    assert cert.certified, cert.max_spectral_radius
    path = motion.joint_path(model, scenario.trajectory)
    structural = max(structural_decay(model, theta) for theta in (path[0], path[len(path) // 2], path[-1]))
    assert cert.decay_rate >= 10 * structural, (cert.decay_rate, structural)


def _peak_decay(t, err, low, high):
    """1/s: the slope of ln(err) through its local peaks between the levels high and low."""
    peaks = [k for k in range(1, len(err) - 1) if err[k] >= err[k - 1] and err[k] >= err[k + 1]
             and low < err[k] < high]
    assert len(peaks) >= 5, len(peaks)
    slope = np.polyfit(t[peaks], np.log(err[peaks]), 1)[0]
    return -slope


@pytest.mark.parametrize("arm", ["canterbury_arm", "two_link_flexible"])
def test_simulated_decay_matches_the_certificate(arm):
    """A 0.05 rad move of every joint in 1 s, then rest: the error's slowest decay on the
    nonlinear plant equals the certificate's at the pose where the arm rests (10 %)."""
    model = model_of(arm)
    start = np.array(motion.default_trajectory(model).start, dtype=float)
    end = start + 0.05
    text = lqg_text(model, start, end, 1.0).replace("duration: 5", "duration: 8")
    scenario = load_scenario_text(text, f"{arm}_decay.yaml")
    gains = gains_of_scenario(model, scenario)
    lin = Linearisation(model.spec, model, scenario.sample_rate, "lqg")
    certified = -np.log(spectral_radius(lin.point(end, 1.0), gains)) * scenario.sample_rate
    run = simulate(model, scenario, "c")
    assert run.completed, run.status_words
    t, x = np.asarray(run.t), np.asarray(run["x"])[:, :model.n]
    err = np.abs(x - equilibrium(model, end)).max(axis=1)
    peak = err[t > 1.0].max()
    # below 1e-3 of the peak the slowest mode dominates; above 1e-11 of it rounding does not
    simulated = _peak_decay(t, err, 1e-11 * peak, 1e-3 * peak)
    assert abs(simulated - certified) <= 0.1 * certified, (simulated, certified)


def test_paper_arm_settles_under_realistic_sensing():
    """The rig's encoders (65536 counts), gauge noise and the Kalman filter on the paper's
    motion: settled within the tolerances (1 mm, 5 mrad) 1 s after the move."""
    model = model_of("canterbury_arm")
    text = lqg_text(model, extra="sensing: {model: realistic, curvature_noise: 0.001, seed: 1}\n")
    run = simulate(model, load_scenario_text(text, "paper_lqg_realistic.yaml"), "c")
    assert run.completed, run.status_words
    verdict = run.verdict
    assert verdict.kind == "settled", verdict


def test_the_ideal_filter_is_the_state_and_the_realistic_one_reads_no_rates():
    model = model_of("canterbury_arm")
    n = model.n
    path = motion.joint_path(model, motion.default_trajectory(model))
    ideal = design(model, path, 200.0, None, LqgWeights(BANDWIDTH))
    assert np.array_equal(ideal.L[0], np.eye(2 * n))
    scenario = load_scenario_text(lqg_text(model, extra="sensing: {model: realistic}\n"), "r.yaml")
    realistic = design(model, path, 200.0, scenario.sensing, LqgWeights(BANDWIDTH))
    assert np.all(realistic.L[0][:, n:] == 0) and np.any(realistic.L[0][:, :n])
    assert not np.allclose(realistic.L[0][:, :n], np.eye(2 * n, n))


def test_a_schedule_of_bad_size_is_refused_in_words():
    model = model_of("canterbury_arm")
    path = motion.joint_path(model, motion.default_trajectory(model))
    with pytest.raises(LqgError, match="1 to 5 entries"):
        design(model, path, 200.0, None, LqgWeights(BANDWIDTH, entries=6))


def test_verify_certifies_an_lqg_scenario_with_its_own_schedule():
    """`flexarm verify --scenario` on an lqg scenario: the certificate of the schedule the
    simulation runs (not of the paper's gains), no mu-tip passivity claim."""
    from flexarm.verify.controller import controller_certificate
    model = model_of("canterbury_arm")
    scenario = load_scenario_text(lqg_text(model), "paper_lqg.yaml")
    out = controller_certificate(model.spec, model, scenario)
    assert out["gains"] == {"mode": "lqg", "lqg": {"bandwidth": BANDWIDTH, "elastic_weight": 1.0,
                                                  "effort": 1.0, "entries": 1}}
    assert out["passed"] and "passivity" not in out
    assert any("schedule entry" in words for words in out["leaves_out"])


def test_the_laws_page_shows_the_paper_arm_three_ways():
    """docs/laws.md's table of the paper's gains, the tuned paper law and the tuned lqg law
    (bench/laws.py), recomputed: each certified by verify's search and simulated here."""
    import sys
    sys.path.insert(0, str(ROOT / "bench"))
    import laws
    rows, runs = laws.compare(model_of("canterbury_arm"))
    page = (ROOT / "docs" / "laws.md").read_text()
    shown = page.split("<!-- laws-table -->\n", 1)[1].split("\n<!-- /laws-table -->", 1)[0]
    assert shown == laws.table(rows)
    paper, tuned, chosen = rows
    assert all(r["verdict"] == "settled" for r in rows)
    # the lqg law decays fastest and leaves the least residual
    assert chosen["decay_rate_per_s"] > tuned["decay_rate_per_s"] > paper["decay_rate_per_s"]
    assert max(chosen["residual_m"]) < max(tuned["residual_m"]) < max(paper["residual_m"])
