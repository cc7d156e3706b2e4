"""The certificate's linearisation of the paper's laws (tuning/certificate.feedback_matrix, written
from the equations) against the emitted controller itself: the derivative of the Python twin's
control_step (flexarm.controller, which equals the C step for step: test_conformance) with
respect to the measured state, by central differences, at rest at poses of each arm's motion.
Expected: the same matrix, to the differences' error (1e-6 of its largest entry). This is what
makes the certificate a claim about the code a user embeds and not about a copy of its equations.
(The lqg law's certificate is its own design's matrices: test_lqg.)"""
from __future__ import annotations

import copy

import numpy as np
import pytest

from helpers import ROOT, model_of
from flexarm.sim.backends import python_modules
from flexarm.sim.run import rendered
from flexarm.tuning import motion
from flexarm.tuning.certificate import Gains, feedback_matrix, grid_point
from flexarm.tuning.defaults import tuned_defaults

ARMS = sorted(p.stem for p in (ROOT / "robot_specs").glob("*.yaml")
              if p.stem not in ("spinning_beam", "ur5_flexible"))
STEP = 1e-6       # rad (or modal coordinate, or their rates) of the central differences
AGREE = 1e-6      # of the matrix's largest entry


def _setup(arm, law):
    model = model_of(arm)
    made = rendered(model)
    ctl = python_modules(made, made)[0]
    d = tuned_defaults(model)
    nt = len(model.task.rows)
    Kp, Kd, Lam = (np.reshape(v, (nt, nt)) for v in (d.Kp, d.Kd, d.Lambda))
    Kn = np.array(d.Kn, dtype=float)
    p = ctl.ControlParams()
    p.mode = ctl.MODE_ADAPTIVE if law == "adaptive" else ctl.MODE_FIXED
    p.Kp, p.Kd, p.Lambda, p.mu, p.Kn, p.dt = Kp, Kd, Lam, d.mu, Kn, d.dt
    gains = Gains(law, d.mu, np.zeros((nt, nt)) if law == "adaptive" else Kp, Kd, Lam, Kn)
    return model, ctl, p, gains


def _at_rest_desired(ctl, p, theta0, x0):
    """The desired point that makes the controller's error zero at x0 (the certificate linearises
    about rest with the error zero): the step's own error, added back to a first guess."""
    s = ctl.ControlState()
    ctl.control_init(p, s, theta0)
    m = ctl.measure_ideal(x0)
    rho = np.array(m.rho, dtype=float)
    zeros = np.zeros(len(m.rhodot))
    for _ in range(3):
        trial = copy.deepcopy(s)
        status, _ = ctl.control_step(p, trial, 0.0, m, ctl.Desired(rho, zeros, zeros))
        assert status == 0
        e = np.zeros(len(zeros))
        e[list(ctl.TASK_ROWS)] = trial.error_mu
        if ctl.SPATIAL:     # a position task's rows: the transform's translation
            T = rho.reshape(4, 4).copy()
            T[:3, 3] += e[:3]
            rho = T.ravel()
        else:
            rho = rho + e
    return s, ctl.Desired(rho, zeros, zeros)


def emitted_feedback(ctl, p, s, d, x0):
    """F with dtau = -F dx: minus the central differences of the step's torque."""
    columns = []
    for k in range(len(x0)):
        dx = np.zeros(len(x0))
        dx[k] = STEP
        taus = []
        for x in (x0 + dx, x0 - dx):
            status, tau = ctl.control_step(p, copy.deepcopy(s), 0.0, ctl.measure_ideal(x), d)
            assert status == 0
            taus.append(np.array(tau))
        columns.append(-(taus[0] - taus[1]) / (2 * STEP))
    return np.column_stack(columns)


@pytest.mark.parametrize("law", ["fixed", "adaptive"])
@pytest.mark.parametrize("arm", ARMS)
def test_the_certificate_linearises_the_emitted_controller(arm, law):
    model, ctl, p, gains = _setup(arm, law)
    path = motion.joint_path(model, motion.default_trajectory(model))
    for theta0 in (path[0], path[len(path) // 2]):
        x0 = np.concatenate([theta0, np.zeros(model.ne), np.zeros(model.n)])
        s, d = _at_rest_desired(ctl, p, theta0, x0)
        point = grid_point(model, model, theta0, 1.0, p.dt, law)
        expected = feedback_matrix(point, gains, point.feedforwards[-1])
        got = emitted_feedback(ctl, p, s, d, x0)
        scale = np.abs(expected).max()
        assert np.abs(got - expected).max() <= AGREE * scale, (theta0, np.abs(got - expected).max(), scale)
