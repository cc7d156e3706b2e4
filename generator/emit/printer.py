"""Kernel -> statements of C or Python. The only place that turns operations into expression text;
the templates around the statements hold everything else."""
from __future__ import annotations

from dataclasses import dataclass

from ..lower.kernels import is_arithmetic, operation_reads

# unary / binary operation -> expression pattern, per language
_C_UNARY = {"neg": "-{a}", "sq": "{a}*{a}", "twice": "{two}*{a}", "inv": "{one}/{a}",
            "assign": "{a}", "sqrt": "sqrt{f}({a})", "sin": "sin{f}({a})", "cos": "cos{f}({a})",
            "tan": "tan{f}({a})", "exp": "exp{f}({a})", "log": "log{f}({a})", "fabs": "fabs{f}({a})",
            "atan": "atan{f}({a})", "asin": "asin{f}({a})", "acos": "acos{f}({a})",
            "sinh": "sinh{f}({a})", "cosh": "cosh{f}({a})", "tanh": "tanh{f}({a})"}
_C_BINARY = {"add": "{a} + {b}", "sub": "{a} - {b}", "mul": "{a}*{b}", "div": "{a}/{b}",
             "pow": "pow{f}({a}, {b})", "atan2": "atan2{f}({a}, {b})", "fmin": "fmin{f}({a}, {b})",
             "fmax": "fmax{f}({a}, {b})"}
_PY_UNARY = {"neg": "-{a}", "sq": "{a}*{a}", "twice": "2.0*{a}", "inv": "1.0/{a}", "assign": "{a}",
             "sqrt": "sqrt({a})", "sin": "sin({a})", "cos": "cos({a})", "tan": "tan({a})",
             "exp": "exp({a})", "log": "log({a})", "fabs": "fabs({a})", "atan": "atan({a})",
             "asin": "asin({a})", "acos": "acos({a})", "sinh": "sinh({a})", "cosh": "cosh({a})",
             "tanh": "tanh({a})"}
_PY_BINARY = {"add": "{a} + {b}", "sub": "{a} - {b}", "mul": "{a}*{b}", "div": "{a}/{b}",
              "pow": "{a}**{b}", "atan2": "atan2({a}, {b})", "fmin": "min({a}, {b})",
              "fmax": "max({a}, {b})"}
PY_MATH_NAMES = ("sqrt", "sin", "cos", "tan", "exp", "log", "fabs", "atan", "asin", "acos",
                 "sinh", "cosh", "tanh", "atan2")


@dataclass(frozen=True)
class RealType:
    """The C floating type of emitted code: double, or float for single-precision targets."""
    name: str = "double"

    @property
    def math_suffix(self) -> str:
        return "f" if self.name == "float" else ""

    def literal(self, value: float) -> str:
        text = repr(float(value))
        if "e" not in text and "." not in text and "inf" not in text and "nan" not in text:
            text += ".0"
        return text + ("f" if self.name == "float" else "")


def _c_input(arg, element) -> str:
    """An input element in C: `q[3]`, or the runtime parameters' struct member `p->payload_mass`."""
    return f"{arg.name}->{arg.members[element]}" if arg.params else f"{arg.name}[{element}]"


def _py_input(arg, element) -> str:
    """An input element in Python: every input, the parameters too, is a list of floats."""
    return f"{arg.name}[{element}]"


def _op_statements(kernel, literal, unary, binary, end, fields, ops=None, read=_c_input) -> list:
    """One statement per operation, the same for every language: `literal` prints a constant,
    `unary`/`binary` are the pattern tables, `end` closes a statement, `fields` fills patterns,
    `read` prints an input element. `ops` (default: all of the kernel's) is the run of
    operations to print."""
    out_names = [a.name for a in kernel.outputs]
    lines = []
    for op in kernel.ops if ops is None else ops:
        kind = op[0]
        if kind == "input":
            rhs = read(kernel.inputs[op[2]], op[3])
        elif kind == "const":
            rhs = literal(op[2])
        elif kind == "unary":
            rhs = unary[op[2]].format(a=f"w{op[3]}", **fields)
        elif kind == "binary":
            rhs = binary[op[2]].format(a=f"w{op[3]}", b=f"w{op[4]}", **fields)
        else:
            lines.append(f"{out_names[op[1]]}[{op[2]}] = w{op[3]}{end}")
            continue
        lines.append(f"w{op[1]} = {rhs}{end}")
    return lines


def _c_fields(real: RealType) -> dict:
    """What the C patterns' {f}, {one} and {two} stand for."""
    return {"f": real.math_suffix, "one": real.literal(1.0), "two": real.literal(2.0)}


def _c_declarations(real: RealType, names) -> list:
    """`double w0, w1, ...;`, twelve names a line."""
    return [f"{real.name} {', '.join(names[i:i + 12])};" for i in range(0, len(names), 12)]


def c_arguments(kernel, prefix: str, real: RealType) -> list:
    """The C parameter declarations of a kernel: its inputs (const), then its outputs."""
    return [c_array_declaration(a, prefix, real, True) for a in kernel.inputs] + \
        [c_array_declaration(a, prefix, real, False) for a in kernel.outputs]


def _c_zero_fill(kernel, real: RealType) -> list:
    """Loops (over a declared `int i`) writing zeros into the outputs with structural zeros."""
    return [f"for (i = 0; i < {arg.size}; ++i) {arg.name}[i] = {real.literal(0.0)};"
            for zero, arg in zip(kernel.zero_fill, kernel.outputs) if zero and arg.size]


def c_statements(kernel, real: RealType) -> list:
    """C statements of a kernel body, declarations first; outputs are written through the output
    arrays' own names."""
    lines = _c_declarations(real, [f"w{i}" for i in range(kernel.n_slots)])
    zero_fill = _c_zero_fill(kernel, real)
    lines += ["int i;"] if zero_fill else []
    lines += [f"(void){name};" for name in kernel.unused_inputs]
    lines += [f"(void){arg.name};" for arg in kernel.outputs if arg.size == 0]
    lines += zero_fill
    return lines + _op_statements(kernel, real.literal, _C_UNARY, _C_BINARY, ";", _c_fields(real))


# Kernels of more arithmetic operations than C_SECTION_OPERATIONS are emitted to C as a chain
# of section functions of a quarter of that each (c_sections): compilers' register allocation
# grows faster than linearly with a function's length, and gcc -O2 spent 33 s on the
# 39,000-operation Coriolis matrix of a 33-coordinate arm as one function.
C_SECTION_OPERATIONS = 4000


def _section_bounds(ops, size) -> list:
    """(start, stop) ranges of `ops` holding about `size` arithmetic operations each."""
    bounds, count = [0], 0
    for i, op in enumerate(ops):
        count += is_arithmetic(op)
        if count == size and i + 1 < len(ops):
            bounds.append(i + 1)
            count = 0
    return list(zip(bounds, bounds[1:] + [len(ops)]))


def c_sections(kernel, real: RealType, prefix: str, limit: int = C_SECTION_OPERATIONS):
    """None if `kernel` is at most `limit` operations long; else (sections, body). The kernel's
    operations are cut into consecutive sections of about limit / 4 operations, each a separate
    function `(head, body lines)` taking the kernel's arguments and `carry`, the work slots live
    across section boundaries (loaded on entry, stored on exit; everything else stays in the
    section's own locals); `body` is the kernel's own, which zero-fills and calls the sections
    in order."""
    if kernel.n_operations <= limit:
        return None
    ops = kernel.ops
    bounds = _section_bounds(ops, max(1, limit // 4))
    live_in, written = [], []
    for start, stop in bounds:
        defined, needed = set(), set()
        for op in ops[start:stop]:
            needed.update(r for r in operation_reads(op) if r not in defined)
            if op[0] != "output":
                defined.add(op[1])
        live_in.append(needed)
        written.append(defined)
    live_out, later = [None] * len(bounds), set()
    for k in reversed(range(len(bounds))):
        live_out[k] = later & written[k]
        later = (later - written[k]) | live_in[k]
    args, fields = ", ".join(c_arguments(kernel, prefix, real)), _c_fields(real)
    sections = []
    for k, (start, stop) in enumerate(bounds):
        run = ops[start:stop]
        slots = sorted(live_in[k] | written[k])
        used_in = {op[2] for op in run if op[0] == "input"}
        used_out = {op[1] for op in run if op[0] == "output"}
        head = (f"static FLEXARM_NOINLINE void {prefix}_{kernel.name}_section{k + 1}("
                f"{args}, {real.name} carry[{kernel.n_slots}])")
        lines = _c_declarations(real, [f"w{s}" for s in slots])
        lines += [f"(void){a.name};" for i, a in enumerate(kernel.inputs) if i not in used_in]
        lines += [f"(void){a.name};" for i, a in enumerate(kernel.outputs) if i not in used_out]
        lines += [f"w{s} = carry[{s}];" for s in sorted(live_in[k])]
        lines += _op_statements(kernel, real.literal, _C_UNARY, _C_BINARY, ";", fields, run)
        lines += [f"carry[{s}] = w{s};" for s in sorted(live_out[k])]
        sections.append((head, lines))
    call = ", ".join([a.name for a in kernel.inputs + kernel.outputs] + ["carry"])
    zero_fill = _c_zero_fill(kernel, real)
    body = [f"{real.name} carry[{kernel.n_slots}];"] + (["int i;"] if zero_fill else []) + zero_fill
    body += [f"{prefix}_{kernel.name}_section{k + 1}({call});" for k in range(len(bounds))]
    return sections, body


def py_statements(kernel) -> list:
    """Python statements of a kernel body, on lists of floats (inputs already converted)."""
    lines = [f"{arg.name} = [0.0] * {arg.size}" for arg in kernel.outputs]
    return lines + _op_statements(kernel, lambda v: repr(float(v)), _PY_UNARY, _PY_BINARY, "", {},
                                  read=_py_input)


def c_array_declaration(arg, prefix: str, real: RealType, const: bool) -> str:
    """`const double q[NAME_NQ]`; a pointer where the array is empty (ISO C has no zero-size
    arrays: J_e of a rigid arm); `const NAME_params *p` for the runtime parameters."""
    qualifier = "const " if const else ""
    if arg.params:
        return f"const {prefix}_params *{arg.name}"
    if arg.size == 0:
        return f"{qualifier}{real.name} *{arg.name}"
    upper = prefix.upper()
    dims = "*".join(d if d.isdigit() else _prefixed(d, upper) for d in arg.dims) if arg.dims \
        else str(arg.size)
    return f"{qualifier}{real.name} {arg.name}[{dims}]"


def _prefixed(dim: str, prefix: str) -> str:
    # "2*NB" -> "2*NAME_NB"
    parts = dim.split("*")
    return "*".join(p if p.isdigit() else f"{prefix}_{p}" for p in parts)


def signature_comment(kernel) -> str:
    """One line: inputs and outputs with sizes and storage order."""
    ins = ", ".join("p (the runtime parameters)" if a.params else f"{a.name}[{a.shape_text}]"
                    for a in kernel.inputs) or "none"
    outs = ", ".join(f"{a.name}[{a.shape_text}]" for a in kernel.outputs)
    return f"{kernel.doc}. In: {ins}. Out: {outs}."
