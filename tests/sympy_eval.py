"""Evaluate sympy expression trees numerically, fast: translate each tree node by node into a
CasADi SX graph (memoised, so shared subtrees are translated once) and call that. This is a
faithful evaluation of the sympy expressions (the same operations), not a second derivation; it
replaces lambdify, whose common-subexpression pass takes minutes on the 14-coordinate arm."""
from __future__ import annotations

import casadi as ca
import numpy as np
import sympy as sp


def to_casadi(exprs, symbols, inputs):
    """SX expressions for the sympy `exprs` (a list), with `symbols[i]` -> `inputs[i]`."""
    memo = {s: x for s, x in zip(symbols, inputs)}

    def conv(e):
        hit = memo.get(e)
        if hit is not None:
            return hit
        if e.is_Number:
            out = float(e)
        elif e.is_Add:
            out = 0
            for a in e.args:
                out = out + conv(a)
        elif e.is_Mul:
            out = 1
            for a in e.args:
                out = out * conv(a)
        elif e.is_Pow:
            base, exp = e.args
            out = conv(base) ** (int(exp) if exp.is_Integer else conv(exp))
        elif isinstance(e, sp.sin):
            out = ca.sin(conv(e.args[0]))
        elif isinstance(e, sp.cos):
            out = ca.cos(conv(e.args[0]))
        else:
            raise TypeError(f"cannot translate {type(e).__name__}")
        memo[e] = out
        return out

    return [conv(sp.sympify(e)) for e in exprs]


def evaluator(matrices, symbol_groups):
    """f(*arrays) -> list of numpy arrays shaped like `matrices`, the arguments bound to the
    sympy symbols of each group (lists of symbols)."""
    inputs = [ca.SX.sym(f"x{i}", len(g)) for i, g in enumerate(symbol_groups)]
    flat_symbols = [s for g in symbol_groups for s in g]
    flat_inputs = [x[k] for x in inputs for k in range(x.numel())]
    outs = []
    for m in matrices:
        m = sp.Matrix(m)
        entries = to_casadi(list(m), flat_symbols, flat_inputs)
        rows = [ca.horzcat(*entries[r * m.cols:(r + 1) * m.cols]) for r in range(m.rows)]
        outs.append(ca.vertcat(*rows))
    f = ca.Function("sympy_eval", inputs, outs)
    shapes = [sp.Matrix(m).shape for m in matrices]

    def call(*args):
        values = f(*args)
        values = values if isinstance(values, (list, tuple)) else [values]
        return [np.array(v).reshape(s) for v, s in zip(values, shapes)]
    return call
