"""Constant folding across sums: a pass over a kernel's operations.

CasADi keeps the order in which AD accumulated each sum, so a mass-matrix entry of the rigid 3R
reads `w = w + 0.000835; w = w + 0.000835; ... w = w + 0.105 * c2; w = w + 0.519 * c2; ...`: one
operation per body and term, although the entry is a handful of distinct terms. This pass keeps
every value as an affine form c0 + sum c_i a_i over "atoms" (inputs and the results of nonlinear
operations), which sums, differences, negations and products with constants only combine;
constant factors move out of products and quotients ((c a)(d b) = cd (a b)), and each product
of the same atoms is computed once. A form is written out as operations only where a nonlinear
operation or an output needs it, or where it is used more than once (so no sum is computed
twice). Coefficients of a repeated atom and all constants are merged: the values are those of
the original kernel, rounded in another order.
"""
from __future__ import annotations

from .kernels import operation_reads

_LINEAR_UNARY = {"neg": -1.0, "twice": 2.0, "assign": 1.0}
# where the operands sit in one of this pass's programs (values, not slots: no slot field)
_PROGRAM_READS = {"unary": slice(2, 3), "binary": slice(2, 4), "output": slice(3, 4)}
_NONE = slice(0, 0)


class _Form:
    """c0 + sum(coef * atom) with atoms as value ids; `atom` is set once the form is written."""
    __slots__ = ("const", "terms", "atom")

    def __init__(self, const=0.0, terms=None, atom=None):
        self.const, self.terms, self.atom = const, terms or {}, atom


def _combine(a: _Form, b: _Form, sign: float) -> _Form:
    terms = dict(a.terms)
    for atom, coef in b.terms.items():
        terms[atom] = terms.get(atom, 0.0) + sign * coef
    return _Form(a.const + sign * b.const, {k: v for k, v in terms.items() if v != 0.0})


def _scale(a: _Form, factor: float) -> _Form:
    if factor == 0.0:
        return _Form()
    return _Form(a.const * factor, {k: v * factor for k, v in a.terms.items()})


def fold_affine(ops):
    """(ops, n_slots): `ops` (kernels.py's operation tuples) with sums refolded; slots are
    reassigned (a slot is reused once its value is dead). A form of several atoms used more than
    once is written out once; c * atom and c0 + atom are folded into each use (writing those out
    too gave more operations on every bundled arm)."""
    # SSA: each write is a new value; uses[v] counts the reads of value v
    slot_value, ssa, uses = {}, [], {}
    for op in ops:
        kind = op[0]
        args = tuple(slot_value[s] for s in operation_reads(op))
        for v in args:
            uses[v] = uses.get(v, 0) + 1
        if kind == "output":
            ssa.append((op, args, None))
        else:
            value = len(ssa)
            slot_value[op[1]] = value
            ssa.append((op, args, value))

    out, forms = [], {}       # new operations on value ids; value id -> _Form

    def emit(op):
        out.append(op)
        return len(out) - 1

    def atom(form: _Form) -> int:
        """The id of a new-program value holding `form`, written out on first need."""
        if form.atom is not None:
            return form.atom
        terms = sorted(form.terms.items())
        acc = None
        for a, coef in terms:
            if coef in (1.0, -1.0):
                term, negative = a, coef < 0
            else:
                term, negative = emit(("binary", "mul", emit(("const", coef)), a)), False
            if acc is None:
                acc = emit(("unary", "neg", term)) if negative else term
            else:
                acc = emit(("binary", "sub" if negative else "add", acc, term))
        if form.const != 0.0 or acc is None:
            c = emit(("const", form.const))
            acc = c if acc is None else emit(("binary", "add", acc, c))
        form.atom = acc
        return acc

    def of_atom(a):
        return _Form(0.0, {a: 1.0}, atom=a)

    def split(form: _Form):
        """(c, a) with form = c * atom a: the constant factor of c * a, else 1 and the form."""
        if form.const == 0.0 and len(form.terms) == 1:
            (a, c), = form.terms.items()
            return c, a
        return 1.0, atom(form)

    nonlinear = {}   # (operation, argument atoms) -> atom, so that a * b is computed once

    def apply(kind, name, *atoms):
        key = (kind, name) + (tuple(sorted(atoms)) if name == "mul" else atoms)
        if key not in nonlinear:
            nonlinear[key] = emit((kind, name) + atoms)
        return nonlinear[key]

    for op, args, value in ssa:
        kind = op[0]
        if kind == "output":
            out.append(("output", op[1], op[2], atom(forms[args[0]])))
            continue
        if kind == "input":
            form = of_atom(emit(("input", op[2], op[3])))
        elif kind == "const":
            form = _Form(float(op[2]))
        elif kind == "unary" and op[2] in _LINEAR_UNARY:
            form = _scale(forms[args[0]], _LINEAR_UNARY[op[2]])
        elif kind == "binary" and op[2] in ("add", "sub"):
            form = _combine(forms[args[0]], forms[args[1]], 1.0 if op[2] == "add" else -1.0)
        elif kind == "binary" and op[2] == "mul" and not forms[args[1]].terms:
            form = _scale(forms[args[0]], forms[args[1]].const)
        elif kind == "binary" and op[2] == "mul" and not forms[args[0]].terms:
            form = _scale(forms[args[1]], forms[args[0]].const)
        elif kind == "binary" and op[2] in ("mul", "div"):
            # constants move out of products and quotients: (c a)(d b) = cd (a b)
            (c, a), (d, b) = split(forms[args[0]]), split(forms[args[1]])
            form = _Form(0.0, {apply("binary", op[2], a, b): c * d if op[2] == "mul" else c / d})
        elif kind == "unary" and op[2] == "sq":
            c, a = split(forms[args[0]])
            form = _Form(0.0, {apply("unary", "sq", a): c * c})
        elif kind == "unary":
            form = of_atom(apply("unary", op[2], atom(forms[args[0]])))
        else:
            form = of_atom(apply("binary", op[2], atom(forms[args[0]]), atom(forms[args[1]])))
        if uses.get(value, 0) > 1 and len(form.terms) > 1:
            form = of_atom(atom(form))   # shared: computed once, used as a value
        forms[value] = form
    return _allocate(out)


def _allocate(program):
    """Operations on value ids -> operations on reused slots; returns (ops, n_slots)."""
    last_use = {}
    for i, op in enumerate(program):
        for v in op[_PROGRAM_READS.get(op[0], _NONE)]:
            last_use[v] = i
    slot_of, free, n_slots, ops = {}, [], 0, []
    for i, op in enumerate(program):
        kind = op[0]
        reads = op[_PROGRAM_READS.get(kind, _NONE)]
        read_slots = [slot_of[v] for v in reads]
        for v in set(reads):
            if last_use[v] == i:
                free.append(slot_of[v])
        if kind == "output":
            ops.append(("output", op[1], op[2], read_slots[0]))
            continue
        if i not in last_use:
            continue          # never read (a constant folded away, an unused input)
        if free:
            slot = free.pop()
        else:
            slot, n_slots = n_slots, n_slots + 1
        slot_of[i] = slot
        if kind == "input":
            ops.append(("input", slot, op[1], op[2]))
        elif kind == "const":
            ops.append(("const", slot, op[1]))
        elif kind == "unary":
            ops.append(("unary", slot, op[1], read_slots[0]))
        else:
            ops.append(("binary", slot, op[1], read_slots[0], read_slots[1]))
    return tuple(ops), n_slots
