"""The `flexarm` command line: one module per subcommand, `main(argv=None) -> int`.

Exit codes: 0 success, 1 a failure flexarm detected (FlexarmError), 2 bad input (a spec error, a
usage error or an output path that cannot be written). A user's mistake never shows a traceback.
"""
from __future__ import annotations

import sys

from ..version import __version__
from ..errors import FlexarmError, OutputPathError, SpecError

from .common import (EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_OK, UsageError, _Parser, add_verbose,
                     parse_angle, parse_pose, progress)
# each command module imports at its top only what its parser needs; the work's imports (sympy,
# CasADi, SciPy) wait for its run(), so `flexarm --help` loads none of them
from . import check, fmu, generate, identify, import_urdf, schema, simulate, sweep, tune, verify
from .check import check_summary, format_check
from .simulate import format_summary
from .sweep import format_sweep
from .verify import format_verify

COMMANDS = (check, generate, tune, simulate, sweep, verify, fmu, schema, import_urdf, identify)

__all__ = ["main", "EXIT_OK", "EXIT_FAILURE", "EXIT_BAD_INPUT", "UsageError", "add_verbose",
           "progress", "parse_angle", "parse_pose", "check_summary", "format_check",
           "format_summary", "format_sweep", "format_verify"]


def _build_parser():
    parser = _Parser(prog="flexarm", description="Symbolic models and controllers of planar "
                     "flexible-link arms (Christoforou & Damaren 2000).")
    parser.add_argument("--version", action="version", version=f"flexarm {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for command in COMMANDS:
        command.register(sub)
    return parser


def main(argv=None) -> int:
    try:
        try:
            args = _build_parser().parse_args(argv)
        except SystemExit as exc:      # --help and --version end argparse; main still returns
            return exc.code if isinstance(exc.code, int) else EXIT_OK
        return args.run(args)
    except SpecError as exc:
        print(exc, file=sys.stderr)
        return EXIT_BAD_INPUT
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return EXIT_BAD_INPUT
    except OutputPathError as exc:
        print(f"flexarm: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except FlexarmError as exc:
        print(f"flexarm: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except OSError as exc:   # an output path that cannot be written, a missing compiler, ...
        print(f"flexarm: {exc}", file=sys.stderr)
        return EXIT_FAILURE
