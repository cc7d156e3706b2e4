"""One conformance table for the emitted controller: the C library and its Python twin step for
step, on every bundled arm, under every law: the paper's fixed and adaptive (with the arm's
emitted defaults) and the elastic-state feedback (lqg, its schedule designed for the scenario),
unshaped and through an input shaper, with ideal and realistic sensing.

Expected: the same numbers. Under ideal sensing to 1e-12 of each logged quantity's size (the
two compute the same sums in the same order; what is left is libm's last bits). Under realistic
sensing with 2^40-count encoders a quantiser still rounds, and an angle that lands within
rounding of a count boundary may round apart (with the rig's 65536 counts that happens within a
run: test_simulate's README figures): the coordinates and poses to 1e-9 of their size, the torques
to what two counts can change them by (the joint stiffness J^T K_p J and the rate gain J^T K_d J
over a sample, on two counts of 2 pi / 2^40 rad; the lqg law's K on the joints). The gauge noise is the same seeded sequence in
both. The spinning beam has no controller to conform (its task has more rows than its one
joint: its defaults are refused, test_tuning).
"""
from __future__ import annotations

import numpy as np
import pytest

from helpers import ROOT, model_of
from flexarm.sim.run import simulate
from flexarm.spec.scenario import load_scenario_text
from flexarm.tuning.report import default_scenario_text

ARMS = sorted(p.stem for p in (ROOT / "robot_specs").glob("*.yaml") if p.stem != "spinning_beam")
LAWS = ("fixed", "adaptive", "lqg")
SHAPERS = ("none", "ei")
SENSING = ("ideal", "realistic")
DURATION = 0.3            # s: 60 samples at the defaults' 200 Hz
AGREE = {"ideal": 1e-12, "realistic": 1e-9}


def scenario(arm, law, shaper, sensing):
    """The arm's default closed loop (its emitted defaults on its default motion), as `law`,
    through a 2 Hz EI shaper or not, with `sensing`."""
    model = model_of(arm)
    text = default_scenario_text(model)
    if law == "adaptive":    # the same gains as the adaptive law (Lambda = Kd^-1 Kp), nothing adapted
        lines = [line for line in text.splitlines() if not line.startswith("  Kp:")]
        text = "\n".join(lines).replace("  mode: fixed", "  mode: adaptive\n  Lambda: "
                                        + _lambda(model)) + "\n"
    if law == "lqg":
        text = text.replace("  mode: fixed", "  mode: lqg\n  lqg: {bandwidth: 10, entries: 2}")
    if shaper != "none":
        text = text.replace("  move_time:", "  shaper: {kind: ei, frequencies_hz: [2.0], "
                            "damping_ratios: [0.02]}\n  move_time:", 1)
    if sensing == "realistic":
        text += ("sensing: {model: realistic, encoder_counts: 1099511627776, rate_cutoff_hz: 20, "
                 "curvature_noise: 0.0001, seed: 3}\n")
    return load_scenario_text(text, f"{arm}_{law}_{shaper}_{sensing}.yaml")


def _lambda(model):
    from flexarm.tuning.defaults import tuned_defaults
    nt = len(model.task.rows)
    rows = np.reshape(tuned_defaults(model).Lambda, (nt, nt))
    return "[" + ", ".join("[" + ", ".join(repr(float(v)) for v in row) + "]" for row in rows) + "]"


@pytest.mark.parametrize("sensing", SENSING)
@pytest.mark.parametrize("shaper", SHAPERS)
@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("arm", ARMS)
def test_c_equals_python_step_for_step(arm, law, shaper, sensing):
    model = model_of(arm)
    s = scenario(arm, law, shaper, sensing)
    c = simulate(model, s, "c", duration=DURATION)
    py = simulate(model, s, "python", duration=DURATION)
    assert c.status == py.status == 0, (c.status, py.status)
    assert len(c.t) == len(py.t) == round(DURATION * s.sample_rate)
    assert (c.setup.shaper is not None) == (shaper != "none")
    n = model.n
    for key in ("tau", "x", "rho_d", "rho"):
        a, b = np.asarray(c[key]), np.asarray(py[key])
        if key == "x" and sensing == "realistic":     # the coordinates; their rates follow tau's
            a, b = a[:, :n], b[:, :n]
        bound = AGREE[sensing] * max(1.0, float(np.abs(b).max()))
        if key == "tau" and sensing == "realistic":
            bound = max(bound, 2 * COUNT * count_gain(model, c.setup))
        assert np.abs(a - b).max() <= bound, (key, np.abs(a - b).max(), bound)


COUNT = 2 * np.pi / 2 ** 40      # rad, one count of the realistic encoders here


def count_gain(model, setup):
    """N m per rad of one joint's count: the largest entry of J^T K_p J + J^T K_d J / dt at the
    start (the adaptive law's K_p is K_d Lambda)."""
    if setup.mode == 3:     # lqg: K on the joint angles (the realistic filter reads no rates)
        nj, nx = model.nj, 2 * model.n
        K = np.reshape(setup.lqg["lqg_K"][:setup.lqg["lqg_entries"] * nj * nx], (-1, nj, nx))
        return float(np.abs(K[:, :, :nj]).max())
    num = model.numeric()
    q = np.concatenate([setup.theta0, np.zeros(model.ne)])
    J = num.jacobians(q)[0][list(model.task.rows)]
    Kp = setup.Kd @ setup.Lambda if setup.mode == 2 else setup.Kp
    return float(np.abs(J.T @ Kp @ J + J.T @ setup.Kd @ J / setup.dt).max())
