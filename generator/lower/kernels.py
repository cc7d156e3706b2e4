"""Kernels: language-neutral straight-line programs, the contract between lowering and emission.

A kernel reads dense input arrays and writes dense, row-major output arrays through a list of
operations on numbered work slots (CasADi's register allocation: a slot is reused once its value
is dead). Nothing here is text of any target language."""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Arg:
    """A dense array argument: `rows` x `cols`, row-major (cols = 1 for a vector)."""
    name: str
    rows: int
    cols: int = 1
    doc: str = ""
    symmetric: bool = False   # outputs only: computed once per pair (i, j), (j, i)
    dims: tuple = ()          # the sizes by name, e.g. ("NQ", "NQ"), for emitted declarations
    # the runtime parameters (NAME_params): each element's member in the emitted struct, e.g.
    # ("payload_mass", "payload_first_moment[0]", ...)
    params: bool = False
    members: tuple = ()

    @property
    def size(self) -> int:
        return self.rows * self.cols

    @property
    def is_matrix(self) -> bool:
        """A matrix by its declared dims (J_theta of a one-joint arm is 3 x 1, not a vector)."""
        return len(self.dims) == 2 if self.dims else self.cols > 1

    @property
    def shape_text(self) -> str:
        return f"{self.rows}x{self.cols} row-major" if self.is_matrix else f"{self.rows}"


# Operations (tuples, so kernels stay plain data):
#   ("input", slot, arg_index, element)     slot = inputs[arg_index][element]
#   ("const", slot, value)
#   ("unary", slot, name, a)                name: neg sq twice sqrt sin cos tan exp log fabs inv ...
#   ("binary", slot, name, a, b)            name: add sub mul div pow atan2 fmin fmax
#   ("output", arg_index, element, slot)    outputs[arg_index][element] = slot
_READS = {"unary": slice(3, 4), "binary": slice(3, 5), "output": slice(3, 4)}


def operation_reads(op) -> tuple:
    """The slots an operation reads."""
    return op[_READS[op[0]]] if op[0] in _READS else ()


def is_arithmetic(op) -> bool:
    return op[0] in ("unary", "binary")


def count_arithmetic(ops) -> int:
    """Arithmetic operations (unary and binary) among `ops`: the flop count."""
    return sum(1 for op in ops if is_arithmetic(op))


@dataclass(frozen=True)
class Kernel:
    name: str
    doc: str
    inputs: tuple
    outputs: tuple
    ops: tuple
    n_slots: int
    zero_fill: tuple           # per output: structural zeros to write before the nonzeros
    unused_inputs: tuple = ()  # input names the computation never reads
    public: bool = True
    group: str = "model"       # the emitted file: "model" or "verify" (KernelSet.group)

    @property
    def n_operations(self) -> int:
        """Arithmetic operations (unary and binary), the flop count after CSE."""
        return count_arithmetic(self.ops)


ROUTE_NAMES = {"articulated": "the articulated-body recursion (O(n))",
               "mass_matrix": "the mass matrix's LDL^T factorisation (O(n^3))"}
MASS_MATRIX_ROUTE_NAMES = {"energy": "automatic differentiation of the kinetic energy",
                           "composite": "the composite-inertia recursion (O(n^2))"}
BIAS_ROUTE_NAMES = {"energy": "automatic differentiation of the kinetic energy",
                    "newton_euler": "the recursive Newton-Euler algorithm (O(n))"}
GRAVITY_ROUTE_NAMES = {"energy": "automatic differentiation of the gravity potential",
                       "newton_euler": "the recursive Newton-Euler algorithm (O(n))"}


@dataclass(frozen=True)
class ForwardDynamicsRoute:
    """Which route computes the forward dynamics kernel, and why: `operations` has the count of
    each route lowered (both when the choice was automatic)."""
    route: str                # "articulated" or "mass_matrix" (model.forward_dynamics.ROUTES)
    operations: dict          # route -> arithmetic operations of its lowered kernel
    reason: str               # "chosen for fewer operations" or "asked for"

    names = ROUTE_NAMES       # route -> the words that name it

    @property
    def description(self) -> str:
        """One sentence: the route, its operation count and why; the other's count if lowered."""
        text = f"{self.names[self.route]}, {self.operations[self.route]} operations"
        others = [f"{c} for {self.names[r]}" for r, c in self.operations.items() if r != self.route]
        if others:
            text += f" against {others[0]}"
        return f"{text}: {self.reason}"


@dataclass(frozen=True)
class MassMatrixRoute(ForwardDynamicsRoute):
    """Which route computes the mass_matrix kernel (and the M of the forward dynamics' mass-matrix
    route), and why: route "energy" (AD of T) or "composite" (model.composite_inertia.ROUTES)."""
    names = MASS_MATRIX_ROUTE_NAMES


@dataclass(frozen=True)
class BiasRoute(ForwardDynamicsRoute):
    """Which route computes the bias kernel h (and h + g in the forward dynamics), and why: route
    "energy" (AD of T) or "newton_euler" (model.newton_euler.ROUTES)."""
    names = BIAS_ROUTE_NAMES


@dataclass(frozen=True)
class GravityRoute(ForwardDynamicsRoute):
    """Which route computes the gravity kernel g, and why: "energy" (AD of the gravity
    potential) or "newton_euler"."""
    names = GRAVITY_ROUTE_NAMES


@dataclass(frozen=True)
class KernelSet:
    """Everything the emitter needs of one arm, as plain data: the model's ArmData (names, sizes,
    tables) and the kernels."""
    arm: object                     # flexarm.model.arm_data.ArmData
    kernels: tuple
    forward_dynamics: ForwardDynamicsRoute = None   # the route of forward_dynamics_kernel
    mass_matrix: MassMatrixRoute = None             # the route of mass_matrix
    bias: BiasRoute = None                          # the route of bias (and the forward dynamics' h + g)
    gravity: GravityRoute = None                    # the route of gravity

    # the sizes and names the emitter and the simulation read most
    name = property(lambda self: self.arm.name)
    nq = property(lambda self: self.arm.nq)
    nj = property(lambda self: self.arm.nj)
    ne = property(lambda self: self.arm.ne)
    np = property(lambda self: self.arm.np)
    parameter_names = property(lambda self: self.arm.parameter_names)
    parameter_values = property(lambda self: self.arm.parameter_values)
    beam_names = property(lambda self: self.arm.beam_names)

    def kernel(self, name) -> Kernel:
        return next(k for k in self.kernels if k.name == name)

    def group(self, group) -> tuple:
        """The kernels of one emitted file: "model" (the plant and the controllers' kernels) or
        "verify" (verification only)."""
        return tuple(k for k in self.kernels if k.group == group)


def evaluate(kernel, args, number=float, functions=None) -> list:
    """Run `kernel`'s straight-line program on `args` (one sequence per input) in the arithmetic
    of `number` (float, or e.g. mpmath.mpf for more digits, with `functions` its math functions
    by unary/binary name): each output as a flat list. For checking two kernels' algebra apart
    from rounding (tests/test_forward_dynamics.py, the benchmarks)."""
    import math
    fns = {"sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "tan": math.tan, "exp": math.exp,
           "log": math.log, "fabs": abs, "atan": math.atan, "asin": math.asin, "acos": math.acos,
           "atan2": math.atan2, "pow": pow, **(functions or {})}
    unary = {"neg": lambda a: -a, "sq": lambda a: a * a, "twice": lambda a: 2 * a,
             "inv": lambda a: 1 / a, "assign": lambda a: a}
    binary = {"add": lambda a, b: a + b, "sub": lambda a, b: a - b, "mul": lambda a, b: a * b,
              "div": lambda a, b: a / b}
    flat = [[number(float(v)) for v in _flat(a)] for a in args]
    slots, outputs = {}, [[number(0.0)] * a.size for a in kernel.outputs]
    for op in kernel.ops:
        kind = op[0]
        if kind == "input":
            slots[op[1]] = flat[op[2]][op[3]]
        elif kind == "const":
            slots[op[1]] = number(op[2])
        elif kind == "unary":
            slots[op[1]] = (unary.get(op[2]) or fns[op[2]])(slots[op[3]])
        elif kind == "binary":
            slots[op[1]] = (binary.get(op[2]) or fns[op[2]])(slots[op[3]], slots[op[4]])
        else:
            outputs[op[1]][op[2]] = slots[op[3]]
    return outputs


def _flat(values):
    try:
        return [v for row in values for v in (row if hasattr(row, "__len__") else [row])]
    except TypeError:
        return [values]
