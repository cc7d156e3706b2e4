"""The two routes of the forward dynamics (flexarm.model.forward_dynamics): the articulated-body
recursion solves the same equations as the mass matrix's LDL^T, on every bundled spec, the bench
arms, random planar arms and random spatial chains (beams bending in two planes, twisting, with
foreshortening), and the emitter picks the route of fewer operations and says so.

Where the expected values come from: the mass-matrix route is today's forward dynamics, itself
checked against the independent reference models (test_model_vs_reference, test_spatial_reference)
and Pinocchio (test_pinocchio); here each emitted kernel is run as the straight-line program it
is, in 34-digit arithmetic (mpmath), so that the comparison measures the algebra of the routes and
not the conditioning of M (cond(M) reaches 1e8 to 1e9 on arms with three polynomial modes a beam,
where any double-precision solve, either route's, is off by 1e-9)."""
from __future__ import annotations

import subprocess
import sys

import casadi as ca
import mpmath
import numpy as np
import pytest

import flexarm
from helpers import ALL_SPEC_IDS, ROOT, model_of
from spatial_chains import random_chain
from test_random_arms import random_spec
from flexarm.lower.kernels import evaluate
from flexarm.lower.lower import forward_dynamics_expression, forward_dynamics_kernels
from flexarm.model.forward_dynamics import ROUTES, generalized_forces

BENCH_SPECS = sorted((ROOT / "bench" / "specs").glob("*.yaml"))
SPATIAL_SEEDS = (3, 5, 8, 11)     # random_chain(seed, flexible=True): foreshortening among them
PLANAR_SEEDS = (1, 2, 3, 4)

MP_FUNCTIONS = {"sqrt": mpmath.sqrt, "sin": mpmath.sin, "cos": mpmath.cos, "tan": mpmath.tan,
                "exp": mpmath.exp, "log": mpmath.log, "atan": mpmath.atan, "asin": mpmath.asin,
                "acos": mpmath.acos, "atan2": mpmath.atan2}


def run_in_34_digits(kernel, args):
    """The kernel's straight-line program evaluated with 34-digit mpmath numbers (its constants
    are the kernel's own doubles): each output as a list of mpf."""
    with mpmath.workdps(34):
        return evaluate(kernel, args, mpmath.mpf, MP_FUNCTIONS)


def states(model, count, seed=0):
    """(p, q, qd, tau): joint angles over the circle, modal coordinates of a few per cent of
    their beam's length, rates and torques of order one."""
    rng = np.random.default_rng(seed)
    p = np.asarray(model.runtime_defaults, float)
    for _ in range(count):
        q = np.concatenate([rng.uniform(-np.pi, np.pi, model.nj), 0.02 * rng.standard_normal(model.ne)])
        yield p, q, rng.standard_normal(model.n), 3 * rng.standard_normal(model.nj)


def spatial_chain_model(seed):
    text, _, _ = random_chain(seed, flexible=True)
    return flexarm.derive(flexarm.load_spec_text(text, f"chain{seed}.yaml")), "foreshortening" in text


MODELS = ([pytest.param(lambda name=name: model_of(name), id=name) for name in ALL_SPEC_IDS]
          + [pytest.param(lambda s=s: flexarm.derive(flexarm.load_spec_text(random_spec(s), f"random{s}.yaml")),
                          id=f"random_planar_{s}") for s in PLANAR_SEEDS]
          + [pytest.param(lambda s=s: spatial_chain_model(s)[0], id=f"random_spatial_{s}")
             for s in SPATIAL_SEEDS])


def test_the_random_spatial_chains_have_foreshortening():
    assert any(spatial_chain_model(s)[1] for s in SPATIAL_SEEDS)
    assert any(b.foreshortening for name in ALL_SPEC_IDS for b in model_of(name).spec.beams), \
        "a bundled spec with foreshortening"


@pytest.mark.parametrize("make", MODELS)
def test_the_recursion_equals_the_mass_matrix_route(make):
    model = make()
    kernels = forward_dynamics_kernels(model)
    worst = 0.0
    for args in states(model, 4):
        qdd = {r: run_in_34_digits(k, args)[0] for r, k in kernels.items()}
        scale = max(abs(x) for x in qdd["mass_matrix"])
        worst = max(worst, float(max(abs(a - b) for a, b in zip(qdd["articulated"], qdd["mass_matrix"]))
                                 / scale))
    assert worst < 1e-10, worst


@pytest.mark.parametrize("make", MODELS + [pytest.param(lambda p=p: flexarm.derive(flexarm.load_spec(p)), id=p.stem)
                                           for p in BENCH_SPECS])
def test_the_recursion_is_backward_stable_in_double(make):
    """In double precision the recursion's qdd solves M qdd = f to rounding, whatever cond(M):
    ||M qdd - f|| <= 1e-13 (||M|| ||qdd|| + ||f||), M and f from the model's own expressions."""
    model = make()
    sx = model.sx_runtime
    qdd, _ = forward_dynamics_expression(model, "articulated")
    f = ca.Function("f", [sx.P, sx.q, sx.qd, sx.tau],
                    [qdd, sx.M, generalized_forces(sx, model.nj, model.ne)])
    for args in states(model, 10, seed=1):
        x, M, r = (np.array(v, float) for v in f(*args))
        x, r = x.ravel(), r.ravel()
        residual = np.linalg.norm(M @ x - r, np.inf)
        scale = np.linalg.norm(M, np.inf) * np.linalg.norm(x, np.inf) + np.linalg.norm(r, np.inf)
        assert residual <= 1e-13 * scale, (residual, scale)


@pytest.mark.parametrize("name", ["canterbury_arm", "spatial_3dof", "two_link_flexible"])
def test_the_pivots_say_whether_M_is_positive_definite(name):
    """M is positive definite iff every pivot is: the D_b of the recursion are the blocks of
    M's block LDL^T. A payload of negative mass makes M indefinite; both routes see it."""
    model = model_of(name)
    sx = model.sx_runtime
    mass = next(i for i, r in enumerate(model.runtime) if r.key == "payload.mass")
    pivots = {r: ca.Function(r, [sx.P, sx.q], [forward_dynamics_expression(model, r)[1]])
              for r in ROUTES}
    M = ca.Function("M", [sx.P, sx.q], [sx.M])
    for p, q, _, _ in states(model, 5):
        for payload in (p[mass], -200.0):
            values = p.copy()
            values[mass] = payload
            definite = np.linalg.eigvalsh(np.array(M(values, q))).min() > 0
            assert definite == (payload > 0)
            for route, fn in pivots.items():
                assert (np.array(fn(values, q)).min() > 0) == definite, route


def test_the_emitter_picks_the_route_of_fewer_operations_and_says_so(tmp_path):
    for name in ("canterbury_arm", "planar_2r", "ur5_flexible"):
        made = flexarm.generate(model_of(name), tmp_path / name)
        route = made.kernels.forward_dynamics
        assert set(route.operations) == set(ROUTES)
        assert route.route == min(route.operations, key=route.operations.get)
        assert made.kernels.kernel("forward_dynamics_kernel").n_operations == route.operations[route.route]
        header = (tmp_path / name / f"{name}_model.h").read_text()
        assert route.description.split(",")[0] in header


def test_generate_forward_dynamics_flag(tmp_path):
    spec = ROOT / "robot_specs" / "canterbury_arm.yaml"
    for flag, words in (("mass-matrix", "LDL^T factorisation"), ("articulated", "articulated-body")):
        out = subprocess.run([sys.executable, "-m", "flexarm", "generate", str(spec), "-o",
                              str(tmp_path / flag), "--forward-dynamics", flag],
                             capture_output=True, text=True, check=True).stdout
        assert words in out and "asked for" in out
        assert words in (tmp_path / flag / "canterbury_arm_model.h").read_text()
