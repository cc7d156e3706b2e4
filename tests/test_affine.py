"""The constant-folding pass (lower/affine.py) against the kernels it rewrites: both programs are
run by a small interpreter of kernels.py's operations at random inputs and must agree to
rounding, for every kernel of every bundled spec. (The emitted C and Python of the folded
kernels are checked against the independent reference in test_generated_model.py.)"""
from __future__ import annotations

import math

import numpy as np
import pytest

import flexarm
from helpers import ROOT, SPEC_IDS, model_of, relative_error
from flexarm.lower.lower import lower

UNARY = {"neg": lambda a: -a, "sq": lambda a: a * a, "twice": lambda a: 2.0 * a,
         "inv": lambda a: 1.0 / a, "assign": lambda a: a, "sqrt": math.sqrt, "sin": math.sin,
         "cos": math.cos, "tan": math.tan, "exp": math.exp, "log": math.log, "fabs": abs}
BINARY = {"add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
          "div": lambda a, b: a / b, "pow": lambda a, b: a ** b, "atan2": math.atan2}


def interpret(ops, n_slots, inputs, outputs):
    w = [math.nan] * max(n_slots, 1)
    results = [np.zeros(size) for size in outputs]
    for op in ops:
        kind = op[0]
        if kind == "input":
            w[op[1]] = inputs[op[2]][op[3]]
        elif kind == "const":
            w[op[1]] = op[2]
        elif kind == "unary":
            w[op[1]] = UNARY[op[2]](w[op[3]])
        elif kind == "binary":
            w[op[1]] = BINARY[op[2]](w[op[3]], w[op[4]])
        else:
            results[op[1]][op[2]] = w[op[3]]
    return results


@pytest.mark.parametrize("name", SPEC_IDS)
def test_folding_keeps_every_kernels_values(name):
    m = model_of(name)
    num = m.numeric()
    rng = np.random.default_rng(51)
    # the plain kernels by the folded ones' routes: the forward dynamics' pivots are those of the
    # route's factorisation (M's LDL^T or the articulated D_b's), and folding can change which
    # route has fewer operations
    folded_set = lower(m)
    plain_set = lower(m, fold=False, forward_dynamics=folded_set.forward_dynamics.route,
                      mass_matrix=folded_set.mass_matrix.route)
    for plain, folded in zip(plain_set.kernels, folded_set.kernels):
        assert folded.n_operations <= plain.n_operations
        sizes = [a.size for a in plain.outputs]
        for _ in range(5):
            inputs = [m.runtime_defaults * rng.uniform(0.5, 1.5, a.size) if a.params else
                      rng.uniform(-1.5, 1.5, a.size) * (0.01 if a.name == "tips" else 1.0)
                      for a in plain.inputs]
            want = interpret(plain.ops, plain.n_slots, inputs, sizes)
            got = interpret(folded.ops, folded.n_slots, inputs, sizes)
            # solves (forward dynamics) turn rounding differences into ~ u cond(M)
            solves = plain.name in ("forward_dynamics_kernel", "payload_dominated_dynamics")
            bound = 1e-13
            if solves:
                q = next(x for a, x in zip(plain.inputs, inputs) if a.name in ("q", "x"))
                bound = 1e-14 * np.linalg.cond(num.mass_matrix(q[:m.n]))
            for a, b in zip(got, want):
                assert relative_error(a, b) < bound, plain.name


def test_folding_merges_the_constants_of_the_rigid_mass_matrix(monkeypatch):
    """CasADi's M of the paper's arm held rigid (every value folded) adds each body's constant
    inertia terms one at a time (`w = w + 0.000835; w = w + 0.000835; ...`); folded, each entry
    is its few distinct terms, in well under the operations. Merging the rigid bodies between
    joints before CasADi sees them (formulation.merged, which a runtime payload needs) does that
    work upstream and better."""
    from flexarm.model import formulation
    from flexarm.spec.runtime import with_values
    spec = with_values(flexarm.load_spec(ROOT / "bench" / "specs" / "canterbury_rigid.yaml"), {},
                       runtime=())
    merged = lower(flexarm.derive(spec)).kernel("mass_matrix").n_operations
    monkeypatch.setattr(formulation, "merged", lambda elements, *args: list(elements))
    rigid = flexarm.derive(spec)
    plain, folded = (lower(rigid, fold=f).kernel("mass_matrix") for f in (False, True))
    assert folded.n_operations < 0.6 * plain.n_operations
    assert merged < folded.n_operations
