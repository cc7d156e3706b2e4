"""`flexarm generate`: emit C99, C++ and Python for an arm, through the one pipeline."""
from __future__ import annotations

from . import EXIT_OK
from .common import add_verbose, progress


def register(subparsers):
    generate = subparsers.add_parser("generate", help="emit C99, C++ and Python for an arm")
    generate.add_argument("spec", help="the arm's YAML spec")
    generate.add_argument("-o", "--output", required=True, metavar="OUTDIR",
                          help="output directory (replaced atomically, only once complete)")
    generate.add_argument("--real", choices=("double", "float"), default="double",
                          help="floating type of the emitted C (float for single-precision FPUs)")
    add_verbose(generate)
    generate.set_defaults(run=run)
    return generate


def run(args) -> int:
    from .. import generate

    # loads, derives, lowers, renders and writes, reporting "loaded/derived/lowered/wrote"
    generate(args.spec, args.output, real=args.real, progress=progress(args))
    return EXIT_OK
