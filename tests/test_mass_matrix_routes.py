"""The mass matrix's two routes (flexarm.model.composite_inertia, lower.choose_mass_matrix): M by
composite inertias over the articulated-body recursion's nodes equals M by AD of the kinetic
energy on every bundled spec, random planar arms and random spatial chains (beams bending in two
planes, twisting, with foreshortening), for the default runtime parameters and others; the
emitter keeps the route of fewer operations and names it in NAME_model.h, the README and the
command's output; `--mass-matrix` forces one. Likewise h and g by the recursive Newton-Euler
algorithm over the same nodes (flexarm.model.newton_euler; rigid spatial chains) equal AD's, and
the forward dynamics built of the chosen M, h and g equals the one built of AD's.

Where the expected values come from: the AD routes are the M, h and g of before, themselves
checked against the independent reference models and Pinocchio (test_model_vs_reference,
test_spatial_reference, test_pinocchio). Here each route's emitted kernel is run as the
straight-line program it is (lower.kernels.evaluate), in double: two algebras of the same
quantity agree to rounding, 1e-12 of its largest entry (the forward dynamics in 34 digits, as
test_forward_dynamics runs it, so that M's conditioning does not enter)."""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

import flexarm
from helpers import ROOT, model_of
from spatial_chains import random_chain
from test_forward_dynamics import MODELS, run_in_34_digits, states
from flexarm.lower.kernels import evaluate
from flexarm.lower.lower import (BIAS_ROUTES, MASS_MATRIX_ROUTES, bias_kernels,
                                 forward_dynamics_kernels, lower, mass_matrix_kernels)
from flexarm.pipeline import render

TOLERANCE = 1e-12   # of max |M_ij|: rounding of two orders of summation, nothing more


def runtime_values(model, p, rng):
    """The runtime parameters p, each moved by up to 30 %: the composite route's node matrices
    are expressions in them, as the AD route's T is."""
    return np.asarray(p) * (1.0 + 0.3 * rng.uniform(-1.0, 1.0, len(p)))


@pytest.mark.parametrize("make", MODELS)
def test_the_composite_inertias_give_the_mass_matrix_of_the_kinetic_energy(make):
    model = make()
    kernels = mass_matrix_kernels(model)
    assert set(kernels) == set(MASS_MATRIX_ROUTES) == {"energy", "composite"}
    rng = np.random.default_rng(7)
    worst = 0.0
    for p, q, _, _ in states(model, 3):
        for values in (p, runtime_values(model, p, rng)):
            M = {r: np.array(evaluate(k, [values, q])[0]) for r, k in kernels.items()}
            scale = np.abs(M["energy"]).max()
            worst = max(worst, np.abs(M["composite"] - M["energy"]).max() / scale)
    assert worst < TOLERANCE, worst


@pytest.mark.parametrize("name, expected", [
    ("planar_2r", "composite"),   # 28 against 55 operations (the composite recursion's win)
    ("pendulum", "energy"),       # 4 against 4: a tie keeps AD of T, the route of before
])
def test_auto_keeps_the_route_of_fewer_operations_and_names_it(name, expected):
    made = render(model_of(name), model_only=True)
    route = made.kernels.mass_matrix
    assert set(route.operations) == set(MASS_MATRIX_ROUTES)
    fewest = min(route.operations.values())
    assert route.operations[route.route] == fewest
    assert route.route == next(r for r in MASS_MATRIX_ROUTES if route.operations[r] == fewest)
    assert route.route == expected
    assert made.kernels.kernel("mass_matrix").n_operations == route.operations[route.route]
    assert route.description.split(",")[0] in made.files[f"{name}_model.h"].decode()


def test_an_unknown_route_is_refused():
    with pytest.raises(ValueError, match="mass_matrix"):
        lower(model_of("pendulum"), mass_matrix="crba")


def test_generate_mass_matrix_flag(tmp_path):
    spec = ROOT / "robot_specs" / "planar_2r.yaml"
    for flag, words in (("energy", "automatic differentiation of the kinetic energy"),
                        ("composite", "composite-inertia recursion")):
        out = subprocess.run([sys.executable, "-m", "flexarm", "generate", str(spec), "-o",
                              str(tmp_path / flag), "--mass-matrix", flag],
                             capture_output=True, text=True, check=True).stdout
        line = next(x for x in out.splitlines() if x.startswith("mass matrix: "))
        assert words in line and "asked for" in line, line
        for file in ("planar_2r_model.h", "README.md"):   # the README: not in a model_only render
            assert words in (tmp_path / flag / file).read_text(), file


# the chains with a Newton-Euler route: the benchmark's rigid spatial arms (axes on and off their
# frames' axes) and random rigid spatial chains (spatial_chains.random_chain, gravity on)
RIGID = ([pytest.param(lambda p=p: flexarm.derive(flexarm.load_spec(ROOT / "bench" / "specs" / p)),
                       id=p.removesuffix(".yaml"))
          for p in ("ur5_rigid.yaml", "xarm7_rigid.yaml", "random7.yaml")]
         + [pytest.param(lambda s=s: flexarm.derive(flexarm.load_spec_text(
             random_chain(s)[0], f"rigid{s}.yaml")), id=f"random_rigid_{s}") for s in (1, 2, 4, 6)])


@pytest.mark.parametrize("make", RIGID)
def test_newton_euler_gives_the_bias_and_gravity_of_the_energies(make):
    model = make()
    kernels = bias_kernels(model)
    assert set(kernels) == set(BIAS_ROUTES) == {"energy", "newton_euler"}
    rng = np.random.default_rng(3)
    worst = {"h": 0.0, "g": 0.0}
    for p, q, qd, _ in states(model, 3):
        for values in (p, runtime_values(model, p, rng)):
            h = {r: np.array(evaluate(k[0], [values, q, qd])[0]) for r, k in kernels.items()}
            g = {r: np.array(evaluate(k[1], [values, q])[0]) for r, k in kernels.items()}
            for name, v in (("h", h), ("g", g)):
                error = np.abs(v["newton_euler"] - v["energy"]).max() / np.abs(v["energy"]).max()
                worst[name] = max(worst[name], error)
    assert max(worst.values()) < TOLERANCE, worst


@pytest.mark.parametrize("make", RIGID[:3])
def test_the_forward_dynamics_of_the_chosen_routes_is_that_of_the_energies(make):
    model = make()
    chosen = forward_dynamics_kernels(model)
    before = forward_dynamics_kernels(model, mass_matrix="energy", bias="energy")
    worst = 0.0
    for args in states(model, 2):
        for route in chosen:
            ours = run_in_34_digits(chosen[route], args)[0]
            theirs = run_in_34_digits(before[route], args)[0]
            scale = max(abs(x) for x in theirs)
            worst = max(worst, float(max(abs(a - b) for a, b in zip(ours, theirs)) / scale))
    assert worst < TOLERANCE, worst
