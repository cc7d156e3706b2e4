"""Numbers written as small arithmetic of literals and pi (7*pi/16), for angles in specs,
scenarios and on the command line. Evaluated on the syntax tree: no eval()."""
from __future__ import annotations

import ast
import math
import operator
import warnings

_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul,
        ast.Div: operator.truediv, ast.USub: operator.neg, ast.UAdd: operator.pos}


def _evaluate(node):
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) \
            and not isinstance(node.value, bool):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id == "pi":
        return math.pi
    if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
        return _OPS[type(node.op)](_evaluate(node.left), _evaluate(node.right))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _OPS:
        return _OPS[type(node.op)](_evaluate(node.operand))
    raise ValueError


def number_expression(text: str):
    """The finite value of `text` (numbers, pi, + - * / and parentheses), or None."""
    if len(text) > 200:
        return None
    try:
        with warnings.catch_warnings():  # "invalid decimal literal" for 0.5a: just not a number
            warnings.simplefilter("ignore", SyntaxWarning)
            tree = ast.parse(text.strip(), mode="eval")
        value = _evaluate(tree.body)
    except (SyntaxError, ValueError, ZeroDivisionError, RecursionError):
        return None
    return value if math.isfinite(value) else None
