"""`flexarm verify`'s checks of the controller and of the discretisation:

* the certificate of a scenario's gains (or the emitted defaults): the largest spectral radius of
  the sampled closed loop linearised at rest, searched over the motion's region and the payload
  range (flexarm.tuning.certificate, flexarm.tuning.search);
* the passivity deficit of tauhat -> rhodot_mu at the scenario's mu, in words;
* the convergence of the arm's natural frequencies in the number of assumed modes: each one
  again with one more mode per beam, and whether the spec's modes resolve it.
"""
from __future__ import annotations

import dataclasses

import numpy as np

from ..model import derive
from ..model.analysis import arm_frequencies
from ..spec import FlexibleBody
from ..spec.types import MAX_MODES, MAX_POLYNOMIAL_MODES

RESOLVED = 0.01      # a frequency counts as resolved when one more mode moves it by < 1 %


def scenario_gains(model, scenario):
    """(Gains, trajectory, sample rate) of a scenario, or the emitted defaults' with the default
    motion at their rate when scenario is None."""
    from ..tuning.certificate import Gains
    from ..tuning.defaults import tuned_defaults
    from ..tuning.motion import default_trajectory
    from ..tuning.report import gains_of_scenario
    if scenario is not None:
        return gains_of_scenario(model, scenario), scenario.trajectory, scenario.sample_rate
    d = tuned_defaults(model)
    nt = len(model.task.rows)
    gains = Gains("fixed", d.mu, np.reshape(d.Kp, (nt, nt)), np.reshape(d.Kd, (nt, nt)),
                  np.reshape(d.Lambda, (nt, nt)), np.array(d.Kn, dtype=float))
    return gains, default_trajectory(model), 1.0 / d.dt


def controller_certificate(spec, model, scenario=None, payload_range=None, region="box",
                           margin=None) -> dict:
    """The certificate and the passivity verdict of the scenario's controller (module docstring),
    its worst case searched over the `region` ("box" or "path") of the motion."""
    from ..tuning import motion, search
    from ..tuning.certificate import Linearisation, limits
    from ..tuning.report import passivity_report
    from ..tuning.synthesis import DEFAULT_PAYLOAD_RANGE
    payload_range = payload_range or DEFAULT_PAYLOAD_RANGE
    gains, trajectory, rate = scenario_gains(model, scenario)
    realistic = scenario is not None and scenario.sensing.model == "realistic"
    if gains.mode == "fixed_full" and (spec.has_gravity or realistic):
        # its eq. 12 estimator is driven at rest there (gravity's feedforward) or reads the gauges'
        # modes: states the certificate does not model
        return {"source": scenario.source, "gains": gains.as_dict(), "available": False, "passed": None,
                "reason": "the full form's estimator under " + ("gravity" if spec.has_gravity else
                                                                "realistic sensing")
                + " is not modelled by the certificate: certify the fixed mode, or simulate"}
    lin = Linearisation(spec, model, rate, gains.mode, scenario.sensing if scenario is not None else None)
    claimed = search.region_of(model, trajectory, payload_range, region,
                               motion.WORKSPACE_MARGIN if margin is None else margin)
    cert = search.worst_case(lin, gains, claimed)
    out = {"source": scenario.source if scenario is not None else "the emitted defaults",
           "gains": gains.as_dict(), "available": True, "certificate": cert.as_dict(),
           "passed": cert.certified,
           "leaves_out": limits(model, gains.mode, scenario.sensing if scenario is not None else None)}
    if model.ne and gains.mode != "lqg":   # the mu-tip output's passivity: the paper's laws'
        out["passivity"] = passivity_report(spec, model, trajectory.start, gains.mu, payload_range)
    return out


_FAMILIES = ("flexible", "bending_z", "torsion")    # a spatial beam's families, each refined


def _one_more_mode(spec):
    """One more mode in every family of every beam (a spatial beam's z-bending and twist too)."""
    def refined(e):
        return dataclasses.replace(e, **{key: dataclasses.replace(f, modes=f.modes + 1)
                                         for key in _FAMILIES if (f := getattr(e, key)) is not None})
    chain = tuple(refined(e) if isinstance(e, FlexibleBody) else e for e in spec.chain)
    return dataclasses.replace(spec, chain=chain)


def _at_most(family) -> int:
    return MAX_POLYNOMIAL_MODES if family.shape == "polynomial" else MAX_MODES


def _full(body) -> bool:
    """A family of the beam already has its shape family's most modes."""
    return any((f := getattr(body, key)) is not None and f.modes >= _at_most(f) for key in _FAMILIES)


def mode_convergence(spec, model, theta) -> dict:
    """The joints-free natural frequencies (Hz) at theta with the spec's modes and with one more
    per beam, and per frequency the relative change; `resolved` is False for any that moves by
    RESOLVED or more."""
    if model.ne == 0:
        return {"available": False, "reason": "a rigid arm has no elastic modes"}
    if any(_full(b) for b in spec.beams):
        return {"available": False, "reason": "a beam already has its shape family's most modes"}
    theta = np.asarray(theta, dtype=float)
    now = arm_frequencies(model, theta)["joints_free"]
    finer = arm_frequencies(derive(_one_more_mode(spec)), theta)["joints_free"]
    change = [abs(a - b) / b for a, b in zip(now, finer)]
    return {"available": True, "frequencies_hz": [float(v) for v in now],
            "with_one_more_mode_hz": [float(v) for v in finer[:len(now)]],
            "relative_change": [float(v) for v in change], "tolerance": RESOLVED,
            "resolved": [bool(c < RESOLVED) for c in change],
            "all_resolved": bool(all(c < RESOLVED for c in change))}
