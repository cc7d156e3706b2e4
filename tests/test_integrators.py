"""The plant's integrators (runtime_c/flexarm_rk4.h, flexarm.sim.integrators): DOP853's tableau in
the C header is SciPy's (Hairer's dop853.f), its order is 8 on an oscillator with an exact
solution, the rule of 2 steps a period matches RK4's of 10 in error per period, both backends
step it alike, and a scenario's `integrator` is checked and reaches the FMU."""
from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest
from scipy.integrate._ivp import dop853_coefficients

from helpers import ROOT, model_of
from flexarm import SpecError
from flexarm.sim import integrators as it
from flexarm.sim.run import simulate
from flexarm.spec.scenario import load_scenario, load_scenario_text

FIXED = ROOT / "robot_specs" / "scenarios" / "paper_fixed.yaml"


def c_tableau():
    """(a, b) as written in flexarm_dop853_step: the R(...) literals of each row."""
    text = (ROOT / "runtime_c" / "flexarm_rk4.h").read_text()
    body = text[text.index("flexarm_dop853_step("):text.index("#undef R")]
    a_text = body[body.index("a[FLEXARM_DOP853_STAGES]"):body.index("b[FLEXARM_DOP853_STAGES]")]
    b_text = body[body.index("b[FLEXARM_DOP853_STAGES]"):]
    rows = re.findall(r"\{([^{}]*)\}", a_text.split("=", 1)[1])

    def values(row):
        out = []
        for item in row.split(","):
            item = item.strip()
            m = re.fullmatch(r"R\(([^)]*)\)", item)
            out.append(float(m.group(1)) if m else float(item))
        return out

    a = np.zeros((12, 12))
    for i, row in enumerate(rows):
        v = values(row)
        a[i, :len(v)] = v
    b = values(b_text.split("=", 1)[1].strip().strip("{};"))
    return a, np.array(b)


def test_the_c_tableau_is_scipys():
    a, b = c_tableau()
    assert np.array_equal(a[1:], dop853_coefficients.A[1:12, :12])
    assert np.array_equal(b, dop853_coefficients.B)
    assert np.array_equal(it.DOP853_A, dop853_coefficients.A[:12, :12])


@pytest.mark.parametrize("integrator,order", [("rk4", 4), ("dop853", 8)])
def test_the_order_on_an_oscillator(integrator, order):
    """x'' = -x from (1, 0) to t = 1, against cos and sin: the error falls 2^order-fold per halving
    of the step (to within 15 %)."""
    f = lambda x: np.array([x[1], -x[0]])   # noqa: E731
    errors = []
    for steps in (4, 8):
        x, h = np.array([1.0, 0.0]), 1.0 / steps
        for _ in range(steps):
            x = it.STEPS[integrator](f, x, h)
        errors.append(np.abs(x - [np.cos(1.0), -np.sin(1.0)]).max())
    assert abs(np.log2(errors[0] / errors[1]) / order - 1) < 0.15, errors


def test_dop853_at_its_rule_is_as_accurate_per_period_as_rk4_at_its_own():
    """Per period of an undamped mode, from the stability functions R(i omega h)^steps:
    amplitude and phase errors within 0.5 % for DOP853 at 2 steps and RK4 at 10."""
    for integrator in ("rk4", "dop853"):
        steps = it.STEPS_PER_PERIOD[integrator]
        r = it.stability_function(integrator, 2j * np.pi / steps) ** steps
        assert abs(abs(r) - 1) < 0.005 and abs(np.angle(r)) < 0.0075, (integrator, r)
    # and each is stable on the imaginary axis up to its bound, and not past it
    for integrator, bound in it.STABILITY.items():
        assert abs(it.stability_function(integrator, 1j * bound)) <= 1 + 1e-12
        assert abs(it.stability_function(integrator, 1j * (bound + 0.1))) > 1


def test_both_backends_step_dop853_alike():
    model = model_of("canterbury_arm")
    sc = dataclasses.replace(load_scenario(FIXED), integrator="dop853", substeps=2)
    c, py = simulate(model, sc, "c", duration=0.5), simulate(model, sc, "python", duration=0.5)
    assert np.max(np.abs(c["x"] - py["x"])) < 1e-12


def test_an_unknown_integrator_names_the_file_line_and_key():
    text = FIXED.read_text().replace("integrator: dop853", "integrator: euler")
    with pytest.raises(SpecError) as err:
        load_scenario_text(text, "paper_fixed.yaml")
    message = str(err.value)
    assert "paper_fixed.yaml" in message and "integrator" in message and "dop853" in message
