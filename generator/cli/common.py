"""What every `flexarm` command shares: the usage error, the parser that raises it, the pose
parser, the -v/--verbose and -q/--quiet flags, the warnings, and the output-path checks every
command makes before any work (a file where a folder goes, or the reverse, or no permission, or an
output that is an input: exit 2 with the path and the reason, nothing computed). The single-file
outputs' rules are flexarm.outputs'."""
from __future__ import annotations

import argparse
import math
import os
import sys
from pathlib import Path

from ..emit.output import name_problem
from ..errors import FlexarmError, OutputPathError
# the commands import the single-file checks from here, with the others
from ..outputs import check_output_file, check_output_files, writable_parent  # noqa: F401


# The exit codes of every command (cli/__init__.py's docstring says what each means).
EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2


class UsageError(FlexarmError):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse would sys.exit(2); raise so main() returns instead
        if "expected one argument" in message and "--pose" in message:
            message += " (a pose that starts with '-' needs '=': --pose=-pi/8,pi/4,0)"
        raise UsageError(f"{self.prog}: {message}")


def add_verbose(parser):
    """The -v/--verbose and -q/--quiet flags every command takes."""
    parser.add_argument("-v", "--verbose", action="store_true", help="show each stage and its time")
    parser.add_argument("-q", "--quiet", action="store_true",
                        help="do not print warnings (values far from real arms', a basis that "
                        "misses the arm's frequencies)")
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


MAX_ANGLE = 1e3     # rad: 160 turns; beyond, sums of angles lose every digit of their sine


def parse_pose(text, nj, joint_names):
    import numpy as np

    if text is None:
        return home_pose(nj)
    parts = text.split(",")
    if len(parts) != nj:
        raise UsageError(f"--pose: expected {nj} angles ({', '.join(joint_names)}), got {len(parts)}")
    pose = np.array([parse_angle(p) for p in parts])
    if not np.all(np.abs(pose) <= MAX_ANGLE):
        raise UsageError(f"--pose: angles must be finite and within +-{MAX_ANGLE:g} rad, got {text}")
    return pose


def warn(args, lines):
    """Print plausibility warnings (flexarm.spec.plausibility) to stderr, unless --quiet."""
    if not getattr(args, "quiet", False):
        for line in lines:
            print(line, file=sys.stderr)


def add_region_flags(parser):
    """--region and --margin: the region a controller's certificate claims (tuning.search)."""
    parser.add_argument("--region", choices=("box", "path"), default="box",
                        help="the region the certificate claims: the motion's path and its joint "
                        "box widened by --margin (box, the default), or the path alone")
    parser.add_argument("--margin", default="0.2", metavar="RAD",
                        help="how far the joint box reaches beyond the motion's joint range on "
                        "every side, rad (default 0.2)")


def parse_margin(text) -> float:
    """--margin's value: a finite angle in [0, pi] rad."""
    try:
        margin = float(text)
    except ValueError:
        raise UsageError(f"--margin: expected an angle in rad, got {text!r}") from None
    if not (math.isfinite(margin) and 0.0 <= margin <= math.pi):
        raise UsageError(f"--margin: need 0 <= RAD <= pi (3.14159), got {text!r}")
    return margin


def spec_warnings(args, spec):
    """The warnings the loader found in `spec` (file:line: warning: key: message)."""
    warn(args, spec.warnings)


def home_pose(nj):
    """The pose `check` analyses by default: 0 for the first joint, pi/4 for the others (the
    straight arm is kinematically singular)."""
    import numpy as np

    return np.array([0.0] + [math.pi / 4] * (nj - 1))


def basis_poses(model, trajectory=None, pose=None) -> list:
    """[(label, theta)] the basis check looks at: the given pose or the home pose, and the
    motion's start and end where a trajectory is given."""
    poses = [("given pose", list(pose)) if pose is not None
             else ("home pose", list(home_pose(model.nj)))]
    if trajectory is not None:
        poses += [("motion's start", list(trajectory.start)), ("motion's end", list(trajectory.end))]
    return poses


def basis_warnings(args, model, trajectory=None, sample_rate=None, basis=None):
    """The basis check's warnings (model.basis_check) on stderr, unless --quiet; returns the
    check (computed here unless given)."""
    import numpy as np

    from ..errors import SpecError
    from ..model.basis_check import band_of, basis_check, basis_warnings as words
    from ..model.derive import NUMERIC_FAILURES, numeric_failure

    if basis is None:
        if getattr(args, "quiet", False):
            return None
        try:
            with np.errstate(all="ignore"):
                basis = basis_check(model, basis_poses(model, trajectory), band_of(sample_rate))
        except NUMERIC_FAILURES as exc:   # as `check` reports it: the arm's numbers, not a bug
            raise SpecError([numeric_failure(model.spec.source, exc)]) from None
    warn(args, words(model.spec.source, basis))
    return basis


def load_model(args, stages):
    """args.spec loaded (its warnings printed) and derived, each stage shown with -v."""
    from .. import derive, load_spec

    spec = load_spec(args.spec)
    stages.stage(f"loaded {args.spec}")
    spec_warnings(args, spec)
    model = derive(spec)
    stages.stage(f"derived {model.name}: {model.nj} joints, {model.ne} elastic coordinates")
    return model


def pose_warnings(args, pose):
    from ..spec.plausibility import pose_warnings as check
    warn(args, [f"{key}: warning: {message}" for key, message in check(pose)])


def check_output_folder(path, flag: str):
    """A folder an option will write files into: refused before any work if it cannot be."""
    if path is None:
        return
    if name_problem(path):
        raise OutputPathError(f"{flag} {name_problem(path)}")
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputPathError(f"{flag} {path}: exists and is not a folder; give a folder")
    if path.is_dir() and not os.access(path, os.W_OK | os.X_OK):
        raise OutputPathError(f"{flag} {path}: is not writable")
    writable_parent(path, flag)
