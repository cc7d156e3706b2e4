"""What every `flexarm` command shares: the usage error, the parser that raises it, the pose
parser, the -v/--verbose flag and its Progress."""
from __future__ import annotations

import argparse
import math

from ..errors import FlexarmError


class UsageError(FlexarmError):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse would sys.exit(2); raise so main() returns instead
        if "expected one argument" in message and "--pose" in message:
            message += " (a pose that starts with '-' needs '=': --pose=-pi/8,pi/4,0)"
        raise UsageError(f"{self.prog}: {message}")


def add_verbose(parser):
    """The -v/--verbose flag every command takes."""
    parser.add_argument("-v", "--verbose", action="store_true", help="show each stage and its time")
    return parser


def progress(args):
    """The Progress of a command: stage lines on stderr with -v."""
    from ..progress import Progress

    return Progress(args.verbose)


def parse_angle(text: str) -> float:
    """A number or a small arithmetic expression of numbers and pi, e.g. 7*pi/16."""
    from ..spec.expressions import number_expression

    value = number_expression(text)
    if value is None:
        raise UsageError(f"--pose: cannot read {text!r} as an angle (numbers, pi, + - * /)")
    return value


def parse_pose(text, nj, joint_names):
    import numpy as np

    if text is None:
        return np.array([0.0] + [math.pi / 4] * (nj - 1))
    parts = [p for p in text.split(",")]
    if len(parts) != nj:
        raise UsageError(f"--pose: expected {nj} angles ({', '.join(joint_names)}), got {len(parts)}")
    return np.array([parse_angle(p) for p in parts])
