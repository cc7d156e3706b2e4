"""`flexarm generate`: emit C99, C++ and Python for an arm, through the one pipeline."""
from __future__ import annotations

from .common import EXIT_OK, add_verbose, basis_warnings, progress, spec_warnings


def register(subparsers):
    generate = subparsers.add_parser("generate", help="emit C99, C++ and Python for an arm")
    generate.add_argument("spec", help="the arm's YAML spec")
    generate.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                          help="output directory (replaced atomically, only once complete)")
    generate.add_argument("--real", choices=("double", "float"), default="double",
                          help="floating type of the emitted C (float for single-precision FPUs)")
    generate.add_argument("--forward-dynamics", choices=("auto", "articulated", "mass-matrix"),
                          default="auto",
                          help="route of the emitted forward dynamics: the articulated-body "
                               "recursion, the mass matrix's LDL^T, or (auto) whichever takes "
                               "fewer operations for this arm")
    generate.add_argument("--mass-matrix", choices=("auto", "composite", "energy"), default="auto",
                          help="route of the emitted mass matrix: the composite-inertia "
                               "recursion, automatic differentiation of the kinetic energy, or "
                               "(auto) whichever takes fewer operations for this arm")
    add_verbose(generate)
    generate.set_defaults(run=run)
    return generate


def run(args) -> int:
    from .. import generate, load_spec
    from ..emit.output import check_output

    check_output(args.output)           # a path that cannot be written: refused before any work
    spec = load_spec(args.spec)
    spec_warnings(args, spec)
    # derives, lowers, renders and writes, reporting "derived/lowered/wrote"
    stages = progress(args)
    stages.stage(f"loaded {args.spec}")
    made = generate(spec, args.output, real=args.real, progress=stages,
                    forward_dynamics=args.forward_dynamics.replace("-", "_"),
                    mass_matrix=args.mass_matrix)
    basis_warnings(args, made.model)
    if not (args.verbose or args.quiet):   # the verbose progress has said it already
        print(f"forward dynamics: {made.kernels.forward_dynamics.description}")
        print(f"mass matrix: {made.kernels.mass_matrix.description}")
        print(f"bias: {made.kernels.bias.description}")
    return EXIT_OK
