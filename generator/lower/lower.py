"""Stage 3: `lower(model) -> KernelSet`. Builds every emitted function as a CasADi SX graph from the
model's expressions, eliminates common subexpressions over all outputs of a function at once,
reads CasADi's instruction list back as a language-neutral kernel and folds its constants across
sums (affine.py) where that saves operations.

Speed choices (issue: fastest emitted code): the bias h and C_theta(theta, thetadot) v are formed
by automatic differentiation of M v products, never from Christoffel symbols; M is computed on its
upper triangle and mirrored, by the route of fewer operations (AD of the kinetic energy, or the
composite inertias of model.composite_inertia, O(n^2)); h and g likewise (AD, or for a spatial
chain of joints and rigid bodies the recursive Newton-Euler algorithm of model.newton_euler);
forward dynamics takes the route of fewer operations of model.forward_dynamics (the
articulated-body recursion, O(n), or an unrolled, square-root-free LDL^T of that M, O(n^3)),
with h + g by the bias kernel's route; structural zeros (the zero blocks of K, D, J_e ...) cost
nothing.

Every kernel takes the runtime parameters p (Model.runtime: the payload's values by default)
first, lowered from the model's expressions in them (Model.sx_runtime); whatever depends on no
runtime value is folded into constants as before.
"""
from __future__ import annotations

import casadi as ca

from ..model import composite_inertia, newton_euler
from ..model.arm_data import SPATIAL_TIPS
from ..model.forward_dynamics import ROUTES, articulated_route, mass_matrix_route
from ..model.payload_dominated import payload_dominated
from .affine import fold_affine
from .kernels import (Arg, BiasRoute, ForwardDynamicsRoute, GravityRoute, Kernel, KernelSet,
                      MassMatrixRoute, count_arithmetic)

MASS_MATRIX_ROUTES = composite_inertia.ROUTES   # ("energy", "composite"): a tie keeps the first
MASS_MATRIX_DOC = "mass matrix M(q)"
BIAS_ROUTES = newton_euler.ROUTES                # ("energy", "newton_euler"), for h and for g
BIAS_DOC = "bias h = C(q, qd) qd"
GRAVITY_DOC = "gravity vector g(q)"

_UNARY = {ca.OP_NEG: "neg", ca.OP_SQ: "sq", ca.OP_TWICE: "twice", ca.OP_SQRT: "sqrt",
          ca.OP_SIN: "sin", ca.OP_COS: "cos", ca.OP_TAN: "tan", ca.OP_EXP: "exp",
          ca.OP_LOG: "log", ca.OP_FABS: "fabs", ca.OP_INV: "inv", ca.OP_ASSIGN: "assign",
          ca.OP_ATAN: "atan", ca.OP_ASIN: "asin", ca.OP_ACOS: "acos", ca.OP_SINH: "sinh",
          ca.OP_COSH: "cosh", ca.OP_TANH: "tanh"}
_BINARY = {ca.OP_ADD: "add", ca.OP_SUB: "sub", ca.OP_MUL: "mul", ca.OP_DIV: "div",
           ca.OP_POW: "pow", ca.OP_CONSTPOW: "pow", ca.OP_ATAN2: "atan2", ca.OP_FMIN: "fmin",
           ca.OP_FMAX: "fmax"}


def kernel_from_sx(name, doc, inputs, outputs, public=True, group="model", fold=True) -> Kernel:
    """inputs: [(Arg, SX symbol column)], outputs: [(Arg, SX expression of Arg's shape)]. With
    `fold`, constants are folded across sums (affine.py) if that saves operations."""
    exprs = []
    for arg, expr in outputs:
        expr = ca.SX(expr)
        if expr.shape != (arg.rows, arg.cols):
            expr = ca.reshape(expr, arg.rows, arg.cols)
        exprs.append(ca.triu(expr) if arg.symmetric else expr)
    exprs = ca.cse(exprs)
    f = ca.Function(name, [sym for _, sym in inputs], exprs)
    triplets = [f.sparsity_out(k).get_triplet() for k in range(len(exprs))]
    ops = []
    for k in range(f.n_instructions()):
        code = f.instruction_id(k)
        ins, outs = f.instruction_input(k), f.instruction_output(k)
        if code == ca.OP_INPUT:
            ops.append(("input", outs[0], ins[0], ins[1]))
        elif code == ca.OP_OUTPUT:
            o, nz = outs
            arg = outputs[o][0]
            r, c = triplets[o][0][nz], triplets[o][1][nz]
            ops.append(("output", o, r * arg.cols + c, ins[0]))
            if arg.symmetric and r != c:
                ops.append(("output", o, c * arg.cols + r, ins[0]))
        elif code == ca.OP_CONST:
            ops.append(("const", outs[0], float(f.instruction_constant(k))))
        elif code in _UNARY:
            ops.append(("unary", outs[0], _UNARY[code], ins[0]))
        elif code in _BINARY:
            ops.append(("binary", outs[0], _BINARY[code], ins[0], ins[1]))
        else:
            raise NotImplementedError(f"{name}: CasADi operation {code} has no emitter")
    zero_fill = []
    for (arg, _), e in zip(outputs, exprs):
        stored = e.nnz() if not arg.symmetric else 2 * e.nnz() - sum(
            1 for r, c in zip(*e.sparsity().get_triplet()) if r == c)
        zero_fill.append(stored < arg.size)
    ops, n_slots = tuple(ops), f.sz_w()
    if fold:
        folded, folded_slots = fold_affine(ops)
        if count_arithmetic(folded) < count_arithmetic(ops):
            ops, n_slots = folded, folded_slots
    used = {op[2] for op in ops if op[0] == "input"}
    unused = tuple(arg.name for i, (arg, _) in enumerate(inputs) if i not in used)
    return Kernel(name, doc, tuple(a for a, _ in inputs), tuple(a for a, _ in outputs), ops,
                  n_slots, tuple(zero_fill), unused, public, group)


def runtime_members(runtime) -> tuple:
    """Each runtime component's member of the emitted NAME_params, in the order of the flat
    runtime vector: `payload_mass`, `payload_first_moment[0]`, ..."""
    return tuple(r.field if not r.components else f"{r.field}[{i}]"
                 for r in runtime for i in range(r.size))


SPATIAL_POSE = "end-effector transform T = [R p; 0 0 0 1], row-major"
SPATIAL_TWIST = "linear then angular velocity of the end effector in the base frame"


def _spatial_kernels(specs, sx, Q, QD, TH, THD, nj, ne):
    """A spatial arm's kernels: the planar list with the pose kernels as 4 x 4 transforms, the
    Jacobians with six rows (SPATIAL_TWIST), and the gauges' kinematics from five tip values per
    beam."""
    T = Arg("T", 4, 4, dims=("4", "4"))
    nb = sx.tips.numel() // SPATIAL_TIPS
    replaced = {
        "tip_pose": ("tip_transform", SPATIAL_POSE, [(Q, sx.q)], [(T, sx.tip_transform)]),
        "jacobians": ("jacobians", f"rigid and elastic Jacobians: the {SPATIAL_TWIST} is "
                      "J_theta thetadot + J_e q_edot (eq. 3)", [(Q, sx.q)],
                      [(Arg("J_theta", 6, nj, dims=("6", "NJ")), sx.J_theta),
                       (Arg("J_e", 6, ne, dims=("6", "NE")), sx.J_e)]),
        "jacobian_dot_theta": ("jacobian_dot_theta", "time derivative of J_theta(q) along qd",
                               [(Q, sx.q), (QD, sx.qd)],
                               [(Arg("Jdot_theta", 6, nj, dims=("6", "NJ")), sx.Jdot_theta)]),
        "rigid_tip_pose": ("rigid_tip_transform", f"rigid forward kinematics F_r(theta): the {SPATIAL_POSE}",
                           [(TH, sx.theta)], [(T, sx.rigid_tip_transform)]),
        "rigid_jacobian": ("rigid_jacobian", "rigid Jacobian J_theta(theta, 0)", [(TH, sx.theta)],
                           [(Arg("J", 6, nj, dims=("6", "NJ")), sx.J_r)]),
        "rigid_jacobian_dot": ("rigid_jacobian_dot", "d/dt J_theta(theta, 0) along thetadot",
                               [(TH, sx.theta), (THD, sx.thetadot)],
                               [(Arg("Jdot", 6, nj, dims=("6", "NJ")), sx.Jdot_r)]),
        "tip_pose_from_beam_tips": (
            "tip_transform_from_beam_tips", f"the {SPATIAL_POSE}, from the joint angles and each "
            "beam's tip values (v_L, v'_L, w_L, w'_L, phi_L), zero for a family it lacks (its "
            "foreshortening that of eq. 51's cubic through them)",
            [(TH, sx.theta), (Arg("tips", SPATIAL_TIPS * nb, dims=("5*NB",)), sx.tips)],
            [(T, sx.rho_from_tips)]),
    }
    return [replaced.get(spec[0], spec) for spec in specs]


def lower(model, progress=None, fold=True, forward_dynamics="auto", mass_matrix="auto") -> KernelSet:
    """Every emitted function of `model` as a kernel. progress(done, total, name), if given, is
    called as each kernel is lowered; `fold=False` keeps CasADi's operations as they are (for
    comparison); `forward_dynamics` is a route of model.forward_dynamics.ROUTES or "auto", the
    one of fewer operations (choose_forward_dynamics); `mass_matrix` one of
    model.composite_inertia.ROUTES or "auto" (choose_mass_matrix), the M of the mass_matrix
    kernel and of the forward dynamics' mass-matrix route; the bias and gravity kernels, and the
    forward dynamics' h + g, take their routes of fewer operations (choose_bias,
    choose_gravity). Reads only the model's expressions and its ArmData, never the spec."""
    if forward_dynamics not in ROUTES + ("auto",):
        raise ValueError(f"forward_dynamics: {forward_dynamics!r} is none of auto, {', '.join(ROUTES)}")
    if mass_matrix not in MASS_MATRIX_ROUTES + ("auto",):
        raise ValueError(f"mass_matrix: {mass_matrix!r} is none of auto, {', '.join(MASS_MATRIX_ROUTES)}")
    sx, arm = model.sx_runtime, model.arm_data
    n, nj, ne, npar, nb = arm.nq, arm.nj, arm.ne, arm.np, arm.nb
    q, qd, theta, thetadot, v, a, tau = sx.q, sx.qd, sx.theta, sx.thetadot, sx.v, sx.a, sx.tau
    Q = Arg("q", n, dims=("NQ",), doc="generalized coordinates (theta, q_e)")
    QD = Arg("qd", n, dims=("NQ",), doc="generalized rates")
    TH = Arg("theta", nj, dims=("NJ",), doc="joint angles")
    THD = Arg("thetadot", nj, dims=("NJ",), doc="joint rates")
    V = Arg("v", nj, dims=("NJ",), doc="velocity-like argument")
    A = Arg("a", nj, dims=("NJ",), doc="acceleration-like argument")
    TAU = Arg("tau", nj, dims=("NJ",), doc="joint torques")
    ALPHA = Arg("alpha", npar, dims=("NP",), doc="rigid-robot parameters (parameter_names order)")
    K, D = sx.K, sx.D
    PARAMS = Arg("p", len(model.runtime_defaults), dims=("NR",), params=True,
                 members=runtime_members(model.runtime),
                 doc="runtime parameters (NAME_params: the payload's values, ...)")

    specs = [
        ("mass_matrix", MASS_MATRIX_DOC, [(Q, q)], [(Arg("M", n, n, symmetric=True, dims=("NQ", "NQ")), sx.M)]),
        ("bias", BIAS_DOC, [(Q, q), (QD, qd)], [(Arg("h", n, dims=("NQ",)), sx.h)]),
        ("coriolis", "Coriolis matrix C(q, qd) (Christoffel; Mdot - 2C skew)", [(Q, q), (QD, qd)],
          [(Arg("C", n, n, dims=("NQ", "NQ")), sx.C)]),
        ("gravity", GRAVITY_DOC, [(Q, q)], [(Arg("g", n, dims=("NQ",)), sx.g)]),
        ("stiffness", "stiffness matrix K", [], [(Arg("K", n, n, dims=("NQ", "NQ")), K)]),
        ("damping", "structural damping matrix D", [], [(Arg("D", n, n, dims=("NQ", "NQ")), D)]),
        ("rigid_parameters", "the rigid-robot parameters alpha (parameter_names order) of the arm "
         "with the runtime values p, the known parameters of the controllers", [],
         [(Arg("alpha", npar, dims=("NP",)), sx.alpha_known)]),
        ("tip_pose", "end-effector pose rho = (x, y, phi)", [(Q, q)], [(Arg("rho", 3, dims=("3",)), sx.rho)]),
        ("jacobians", "rigid and elastic Jacobians, rhodot = J_theta thetadot + J_e q_edot (eq. 3)",
          [(Q, q)], [(Arg("J_theta", 3, nj, dims=("3", "NJ")), sx.J_theta), (Arg("J_e", 3, ne, dims=("3", "NE")), sx.J_e)]),
        ("jacobian_dot_theta", "time derivative of J_theta(q) along qd", [(Q, q), (QD, qd)],
          [(Arg("Jdot_theta", 3, nj, dims=("3", "NJ")), sx.Jdot_theta)]),
        ("rigid_regressor", "rigid regressor: Y alpha = M_tt(theta) a + C_t(theta, thetadot) v + g_t(theta)",
          [(TH, theta), (THD, thetadot), (V, v), (A, a)], [(Arg("Y", nj, npar, dims=("NJ", "NP")), sx.Y)]),
        ("rigid_regressor_product", "Y(theta, thetadot, v, a) alpha = M_tt(theta; alpha) a + "
          "C_t(theta, thetadot; alpha) v + g_t(theta; alpha) for any parameter vector alpha (eq. 47)",
          [(TH, theta), (THD, thetadot), (V, v), (A, a), (ALPHA, sx.alpha)],
          [(Arg("tau", nj, dims=("NJ",)), sx.Y_alpha)]),
        ("rigid_inverse_dynamics", "M_tt(theta) a + C_t(theta, thetadot) v + g_t(theta) of the rigid robot with the spec's parameters",
          [(TH, theta), (THD, thetadot), (V, v), (A, a)], [(Arg("tau", nj, dims=("NJ",)), sx.tau_rigid)]),
        ("rigid_tip_pose", "rigid forward kinematics F_r(theta)", [(TH, theta)],
          [(Arg("rho", 3, dims=("3",)), sx.F_r)]),
        ("rigid_jacobian", "rigid Jacobian J_theta(theta, 0)", [(TH, theta)],
          [(Arg("J", 3, nj, dims=("3", "NJ")), sx.J_r)]),
        ("rigid_jacobian_dot", "d/dt J_theta(theta, 0) along thetadot", [(TH, theta), (THD, thetadot)],
          [(Arg("Jdot", 3, nj, dims=("3", "NJ")), sx.Jdot_r)]),
        ("tip_pose_from_beam_tips", "end-effector pose from the joint angles and each beam's tip "
          "deflection and slope (u_L, u'_L)", [(TH, theta), (Arg("tips", 2 * nb, dims=("2*NB",)), sx.tips)],
          [(Arg("rho", 3, dims=("3",)), sx.rho_from_tips)]),
    ]
    if not arm.planar:
        specs = _spatial_kernels(specs, sx, Q, QD, TH, THD, nj, ne)
    pd = payload_dominated(model, sx)   # None without flexible links or a square task Jacobian
    if pd is not None:
        X = Arg("x", 2 * n, dims=("2*NQ",), doc="(theta, q_e, thetadot, q_edot)")
        MU = Arg("mu", 1, dims=("1",), doc="mu of the mu-tip output")
        specs += [
            ("payload_dominated_dynamics", "payload-dominated model, eqs. 6 and 8-9: xdot(x, tau)",
             [(X, pd.x), (TAU, pd.tau)], [(Arg("xdot", 2 * n, dims=("2*NQ",)), pd.xdot)], True, "verify"),
            ("payload_dominated_storage", "Theorem 1: storage S_mu (eq. 17), supply rhodot_mu^T tauhat "
             "and dissipation (1 - mu) q_ed^T D q_ed (eq. 18)", [(X, pd.x), (TAU, pd.tau), (MU, pd.mu)],
             [(Arg("terms", 3, dims=("3",)), pd.terms)], True, "verify"),
        ]
    kernels, M, routes = [], None, {}
    for i, (name, doc, inputs, *rest) in enumerate(specs):
        if progress:
            progress(i, len(specs), name)
        if name == "mass_matrix":
            kernel, routes[name], M = choose_mass_matrix(model, [(PARAMS, sx.P), (Q, q)], mass_matrix, fold)
        elif name == "bias":
            kernel, routes[name] = choose_bias(model, [(PARAMS, sx.P), (Q, q), (QD, qd)], fold)
        elif name == "gravity":
            kernel, routes[name] = choose_gravity(model, [(PARAMS, sx.P), (Q, q)], fold)
        else:
            kernel = kernel_from_sx(name, doc, [(PARAMS, sx.P)] + list(inputs), *rest, fold=fold)
        kernels.append(kernel)
    if progress:
        progress(len(specs), len(specs), "forward dynamics")
    hg = bias_and_gravity_expression(model, routes["bias"].route)
    fd_kernel, route = choose_forward_dynamics(model, [(PARAMS, sx.P), (Q, q), (QD, qd), (TAU, tau)],
                                               forward_dynamics, fold, M, hg)
    kernels.append(fd_kernel)
    return KernelSet(arm=arm, kernels=tuple(kernels), forward_dynamics=route,
                     mass_matrix=routes["mass_matrix"], bias=routes["bias"], gravity=routes["gravity"])


def mass_matrix_expression(model, route):
    """M(q) of `route` as SX of model.sx_runtime's P and q: "energy" sx.M (AD of T), "composite"
    the composite inertias (model.composite_inertia)."""
    sx, arm = model.sx_runtime, model.arm_data
    if route == "composite":
        return composite_inertia.composite_inertia_mass_matrix(sx, arm.nj, arm.ne, arm.planar)
    return sx.M


def _choose(name, doc, inputs, output, exprs, asked, order, route_type, fold):
    """(kernel, route, expression) of the kernel `name` by the route `asked` of {route:
    expression} `exprs`, or with "auto" the route of fewer operations (all lowered and counted;
    a tie keeps the first of `order`, the route of before)."""
    routes = list(exprs) if asked == "auto" else [asked]
    lowered = {r: kernel_from_sx(name, doc, inputs, [(output, exprs[r])], fold=fold) for r in routes}
    counts = {r: k.n_operations for r, k in lowered.items()}
    chosen = min(lowered, key=lambda r: (counts[r], order.index(r)))
    reason = ("asked for" if asked != "auto" else
              "the only route of this chain" if len(counts) == 1 else
              "kept on a tie" if list(counts.values()).count(counts[chosen]) > 1 else
              "chosen for fewer operations")
    return lowered[chosen], route_type(chosen, counts, reason), exprs[chosen]


def choose_mass_matrix(model, inputs, mass_matrix="auto", fold=True):
    """(kernel, MassMatrixRoute, M): the mass_matrix kernel of the route asked for, or with "auto"
    of whichever lowers to fewer operations (a tie keeps AD of T, the route of before), and its
    M expression (for the forward dynamics' mass-matrix route). inputs: [(p Arg, P), (q Arg, q)]."""
    n = model.arm_data.nq
    routes = MASS_MATRIX_ROUTES if mass_matrix == "auto" else (mass_matrix,)
    exprs = {r: mass_matrix_expression(model, r) for r in routes}
    return _choose("mass_matrix", MASS_MATRIX_DOC, inputs,
                   Arg("M", n, n, symmetric=True, dims=("NQ", "NQ")), exprs, mass_matrix,
                   MASS_MATRIX_ROUTES, MassMatrixRoute, fold)


def _bias_routes(model):
    """The routes of h and g this chain has: AD of T and V_g always, the recursive Newton-Euler
    algorithm for a spatial chain of joints and rigid bodies (model.newton_euler)."""
    sx, arm = model.sx_runtime, model.arm_data
    return BIAS_ROUTES if newton_euler.available(sx, arm.planar) else BIAS_ROUTES[:1]


def _gravity(model):
    """The base frame's gravity vector, None without gravity (g = 0)."""
    return None if model.sx_runtime.g.nnz() == 0 else model.gravity_vector


def bias_expression(model, route, velocity=True, gravity=False):
    """h (velocity), g (gravity) or h + g of `route` as SX of model.sx_runtime's P, q and qd."""
    sx, arm = model.sx_runtime, model.arm_data
    if route == "newton_euler":
        return newton_euler.newton_euler(sx, arm.nj, arm.ne, velocity,
                                         _gravity(model) if gravity else None)
    return (sx.h if velocity else 0) + (sx.g if gravity else 0)


def bias_and_gravity_expression(model, route):
    """h + g of `route` for the forward dynamics: one Newton-Euler pass, or sx.h + sx.g."""
    return None if route == "energy" else bias_expression(model, route, True, True)


def choose_bias(model, inputs, fold=True, routes=None):
    """(kernel, BiasRoute): the bias kernel (h) of whichever route lowers to fewer operations (a
    tie keeps AD of T). inputs: [(p Arg, P), (q Arg, q), (qd Arg, qd)]."""
    n = model.arm_data.nq
    exprs = {r: bias_expression(model, r) for r in routes or _bias_routes(model)}
    return _choose("bias", BIAS_DOC, inputs, Arg("h", n, dims=("NQ",)), exprs,
                   "auto" if routes is None else routes[0], BIAS_ROUTES, BiasRoute, fold)[:2]


def choose_gravity(model, inputs, fold=True, routes=None):
    """(kernel, GravityRoute): the gravity kernel (g; zero without gravity, by AD) of whichever
    route lowers to fewer operations. inputs: [(p Arg, P), (q Arg, q)]."""
    n = model.arm_data.nq
    available = routes or (_bias_routes(model) if _gravity(model) is not None else BIAS_ROUTES[:1])
    exprs = {r: bias_expression(model, r, False, True) for r in available}
    return _choose("gravity", GRAVITY_DOC, inputs, Arg("g", n, dims=("NQ",)), exprs,
                   "auto" if routes is None else routes[0], BIAS_ROUTES, GravityRoute, fold)[:2]


def mass_matrix_kernels(model, fold=True) -> dict:
    """{route: mass_matrix kernel} of every route, each lowered as the emitter lowers it (the
    tests and the benchmarks compare them); p a plain array of the runtime values."""
    sx, n = model.sx_runtime, model.arm_data.nq
    inputs = [(Arg("p", sx.P.numel(), dims=("NR",)), sx.P), (Arg("q", n, dims=("NQ",)), sx.q)]
    return {route: choose_mass_matrix(model, inputs, route, fold)[0] for route in MASS_MATRIX_ROUTES}


def bias_kernels(model, fold=True) -> dict:
    """{route: (bias kernel, gravity kernel)} of every route this chain has (_bias_routes), each
    lowered as the emitter lowers it; p a plain array of the runtime values."""
    sx, n = model.sx_runtime, model.arm_data.nq
    inputs = [(Arg("p", sx.P.numel(), dims=("NR",)), sx.P), (Arg("q", n, dims=("NQ",)), sx.q),
              (Arg("qd", n, dims=("NQ",)), sx.qd)]
    return {r: (choose_bias(model, inputs, fold, (r,))[0], choose_gravity(model, inputs[:2], fold, (r,))[0])
            for r in _bias_routes(model)}


FORWARD_DYNAMICS_DOCS = {
    "articulated": "qdd and the pivots of the articulated-body recursion's joint-space inertias",
    "mass_matrix": "qdd and the LDL^T pivots of M",
}


def forward_dynamics_expression(model, route, M=None, hg=None):
    """(qdd, pivots) of `route` as SX of model.sx_runtime's P, q, qd and tau; M: the mass-matrix
    route's M (default sx.M, AD of T); hg: h + g (default sx.h + sx.g)."""
    sx, arm = model.sx_runtime, model.arm_data
    if route == "articulated":
        return articulated_route(sx, arm.nj, arm.ne, arm.planar, hg)
    return mass_matrix_route(sx, arm.nj, arm.ne, M, hg)


def forward_dynamics_kernels(model, fold=True, mass_matrix="auto", bias="auto") -> dict:
    """{route: forward dynamics kernel} of every route, each lowered as the emitter lowers it
    (the tests and the benchmarks compare them; the mass-matrix route's M that of
    `mass_matrix`, h + g that of `bias`, each "auto" chosen as lower chooses it); p a plain array
    of the runtime values."""
    sx, n, nj = model.sx_runtime, model.arm_data.nq, model.arm_data.nj
    inputs = [(Arg("p", sx.P.numel(), dims=("NR",)), sx.P), (Arg("q", n, dims=("NQ",)), sx.q),
              (Arg("qd", n, dims=("NQ",)), sx.qd), (Arg("tau", nj, dims=("NJ",)), sx.tau)]
    M = choose_mass_matrix(model, inputs[:2], mass_matrix, fold)[2]
    if bias == "auto":
        bias = choose_bias(model, inputs[:3], fold)[1].route
    hg = bias_and_gravity_expression(model, bias)
    return {route: choose_forward_dynamics(model, inputs, route, fold, M, hg)[0] for route in ROUTES}


def choose_forward_dynamics(model, inputs, forward_dynamics="auto", fold=True, M=None, hg=None):
    """(kernel, ForwardDynamicsRoute): the forward dynamics kernel of the route asked for, or with
    "auto" of whichever route lowers to fewer operations (both are lowered and counted: the
    crossover depends on the chain's shape, not only on its size); M: the mass-matrix route's
    (choose_mass_matrix's; default AD of T), hg: h + g (bias_and_gravity_expression's; default
    AD)."""
    n = model.arm_data.nq
    routes = ROUTES if forward_dynamics == "auto" else (forward_dynamics,)
    lowered = {}
    for route in routes:
        qdd, pivots = forward_dynamics_expression(model, route, M, hg)
        lowered[route] = kernel_from_sx(
            "forward_dynamics_kernel", FORWARD_DYNAMICS_DOCS[route], inputs,
            [(Arg("qdd", n, dims=("NQ",)), qdd), (Arg("pivots", n, dims=("NQ",)), pivots)],
            False, fold=fold)
    chosen = min(lowered, key=lambda r: (lowered[r].n_operations, ROUTES.index(r)))
    return lowered[chosen], ForwardDynamicsRoute(
        chosen, {r: k.n_operations for r, k in lowered.items()},
        "chosen for fewer operations" if forward_dynamics == "auto" else "asked for")
