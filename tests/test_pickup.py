"""The payload pick-up of robot_specs/scenarios/paper_pickup.yaml on the paper's arm, one build:
the arm moves empty (mu 0.5), grasps the 8.66 kg payload at rest at t = 4 s (mu 0.92 from then:
the gain schedule on the gripper's state) and carries it back. Three controllers: the bundled
fixed-gain one, told of the payload (its known payload and rigid parameters updated); the same
one not told (it keeps the empty arm's); the adaptive law not told, learning the payload's four
parameters. The measure: the RMS tip position error over the phase after the grasp, and the
verdict 4 s after the motion (the scenario's settle_time, the default 1 mm / 5 mrad)."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexarm import derive
from flexarm.sim.run import metrics, simulate
from flexarm.spec.scenario import load_scenario
from helpers import SPEC_DIR, model_of

SCENARIO = SPEC_DIR / "scenarios" / "paper_pickup.yaml"
PAYLOAD_PARAMETERS = ("link3.m", "link3.mx", "link3.my", "link3.Izz")


def _untold(scenario):
    grasp = dataclasses.replace(scenario.events[1], told=False)
    return dataclasses.replace(scenario, events=(scenario.events[0], grasp))


def _adaptive(scenario):
    """The adaptive law (the paper's adaptive Kd), the payload's parameters adapted from the
    empty arm's values, not told of the grasp."""
    controller = dataclasses.replace(
        scenario.controller, mode="adaptive", Kp=(), Kd=(22.7, 35.2, 0.97),
        Lambda=(3.5, 3.5, 3.5), adapt=PAYLOAD_PARAMETERS, Gamma=(100.0, 50.0, 50.0, 5.0),
        initial="true")
    return dataclasses.replace(_untold(scenario), controller=controller)


@pytest.fixture(scope="module")
def runs():
    model = model_of("canterbury_arm")
    scenario = load_scenario(SCENARIO)
    return {name: simulate(model, s, "c") for name, s in
            (("told", scenario), ("untold", _untold(scenario)), ("adaptive", _adaptive(scenario)))}


def test_told_and_adaptive_settle_after_the_grasp_the_untold_does_not(runs):
    verdicts = {name: run.verdict.kind for name, run in runs.items()}
    assert verdicts == {"told": "settled", "untold": "not settled", "adaptive": "settled"}
    after = {name: metrics(run)["phases"][1] for name, run in runs.items()}
    for phase in after.values():
        assert phase["payload_mass_kg"] == 8.66 and phase["mu"] == 0.92
    # the untold controller's feedforward is the empty arm's: measured here, 5.2 times the told
    # one's RMS error over the phase after the grasp (8.9 mm against 1.7 mm)
    assert after["untold"]["rms_position_error_m"] > 3 * after["told"]["rms_position_error_m"]
    residual = {name: np.hypot(*metrics(run)["residual_error_after_motion"][:2])
                for name, run in runs.items()}
    assert residual["untold"] > 3 * residual["told"]


def test_the_plant_carries_what_the_events_say(runs):
    """Before the grasp the plant and the told controller hold the empty arm; after it the
    payload: the feedforward (tau_ff) of the told and the untold controller agree until the grasp
    and part after it, while the plant's runtime values are the spec's payload."""
    told, untold = runs["told"], runs["untold"]
    grasp = told.setup.events[1].step
    assert np.array_equal(told["tau_ff"][:grasp], untold["tau_ff"][:grasp])
    assert np.abs(told["tau_ff"][grasp + 300] - untold["tau_ff"][grasp + 300]).max() > 0.5
    assert told.setup.events[0].plant_params[0] == 0.0
    assert np.array_equal(told.setup.events[1].plant_params, told.model.runtime_defaults)


def test_the_adaptive_law_learns_the_payload(runs):
    """Its estimates of the payload link's mass move from the empty arm's value most of the way
    to the loaded one (the other three are identified only in combination)."""
    run = runs["adaptive"]
    m = run.model
    k = m.parameter_names.index("link3.m")
    empty = m.rigid_parameters(run.setup.events[0].plant_params)[k]
    loaded = m.parameter_values[k]
    final = run["alpha_hat"][-1, k]
    assert abs(final - loaded) < 0.25 * abs(loaded - empty)


def test_c_equals_python_across_the_events():
    """The two backends apply the events at the same control period: the log agrees to 1e-9 on
    a shortened run (the grasp at 4 s, 1.5 s of the move back)."""
    model = model_of("canterbury_arm")
    scenario = dataclasses.replace(_untold(load_scenario(SCENARIO)), duration=6.5)
    c, py = simulate(model, scenario, "c"), simulate(model, scenario, "python")
    assert c.completed and py.completed
    for name in ("x", "tau", "rho"):
        assert np.abs(c[name] - py[name]).max() < 1e-9, name


def test_bad_events_are_reported_with_their_line(tmp_path):
    from flexarm.errors import SpecError
    from flexarm.spec import load_spec_text
    from flexarm.spec.scenario import check_against_model, load_scenario_text
    head = """name: ev
duration: 2.0
trajectory: {kind: joint_quintic, start: [0, 0, 0], end: [0.1, 0.1, 0.1], move_time: 1.0}
controller: {mode: fixed, Kp: [1, 1, 1], Kd: [1, 1, 1]}
events:
"""
    with pytest.raises(SpecError) as info:
        load_scenario_text(head + "  - {time: 0.5, action: grasp, payload: {mass: 0.0, "
                           "first_moment: 0.3}}\n  - {time: 1, action: releas}\n", "ev.yaml")
    text = str(info.value)
    assert "ev.yaml:7: events[1].action: unknown choice 'releas'" in text
    with pytest.raises(SpecError, match="ev.yaml:6: events.0..payload: unphysical rigid body"):
        load_scenario_text(head + "  - {time: 0.5, action: grasp, payload: {mass: 0.0, "
                           "first_moment: 0.3}}\n", "ev.yaml")
    scenario = load_scenario_text(head + "  - {time: 1.5, action: release}\n"
                                  "  - {time: 0.5, action: grasp}\n  - {time: 3, action: grasp}\n",
                                  "ev.yaml")
    model = model_of("canterbury_arm")
    with pytest.raises(SpecError) as info:
        check_against_model(scenario, model, 3)
    text = str(info.value)
    assert "events[1].time: 0.5 s is before the previous event" in text
    assert "events[2].time: 3 s is not within the run" in text
    folded = derive(load_spec_text((SPEC_DIR / "canterbury_arm.yaml").read_text()
                                   + "runtime: []\n", "folded.yaml"))
    with pytest.raises(SpecError, match="needs the payload's values runtime"):
        check_against_model(scenario, folded, 3)


def test_an_event_payload_fits_the_arm():
    from flexarm.errors import SpecError
    from flexarm.spec.scenario import check_against_model, load_scenario_text
    scenario = load_scenario_text("""name: ev
duration: 2.0
trajectory: {kind: joint_quintic, start: [0, 0, 0], end: [0.1, 0.1, 0.1], move_time: 1.0}
controller: {mode: fixed, Kp: [1, 1, 1], Kd: [1, 1, 1]}
events:
  - {time: 0.5, action: grasp, payload: {mass: 1.0, first_moment: [0.1, 0, 0.02],
                                        inertia: {xx: 0.01, yy: 0.02, zz: 0.02}}}
  - {time: 0.8, action: grasp, payload: {mass: 1.0, inertia: 0.01}}
""", "ev.yaml")
    with pytest.raises(SpecError, match="events.0..payload.first_moment: this arm is planar"):
        check_against_model(scenario, model_of("canterbury_arm"), 3)
    with pytest.raises(SpecError, match="events.1..payload.inertia: a number is I_zz alone"):
        check_against_model(scenario, model_of("spatial_3dof"), 3)
