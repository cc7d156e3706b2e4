"""`flexarm import-urdf`: a serial chain of a URDF robot as a spec (flexarm.spec.urdf)."""
from __future__ import annotations

import shlex
import sys

from ..errors import SpecError
from .common import EXIT_OK, UsageError, add_verbose, check_output_file, progress, warn


def register(subparsers):
    cmd = subparsers.add_parser("import-urdf", help="write a spec of a URDF robot's chain from a "
                                "base link to a tip link")
    cmd.add_argument("urdf", metavar="ROBOT.urdf", help="the robot's URDF file")
    cmd.add_argument("--tip", required=True, metavar="LINK",
                     help="the link whose frame is the end effector")
    cmd.add_argument("--base", metavar="LINK", help="the link whose frame is the spec's base "
                     "frame (default: the root link above the tip)")
    cmd.add_argument("--flexible", action="append", default=[], metavar="LINK:key=value,...",
                     help="make a moving link a flexible beam (repeatable); keys EI (required), "
                     "modes, shape, damping_ratio, EIz, GJ, polar_inertia, torsion_modes, "
                     "foreshortening, mass")
    cmd.add_argument("--gravity", metavar="GX,GY,GZ", help="gravity in the base frame (m/s^2), "
                     "default 0,0,-9.81 (URDF is z-up)")
    cmd.add_argument("--name", help="the spec's name (default: the URDF robot's name, made a "
                     "C identifier)")
    cmd.add_argument("-o", "--output", required=True, metavar="SPEC.yaml",
                     help="the spec file to write")
    add_verbose(cmd)
    cmd.set_defaults(run=run)
    return cmd


def _gravity(text):
    if text is None:
        from ..spec.urdf import DEFAULT_GRAVITY
        return DEFAULT_GRAVITY
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(abs(v) < 1e3 for v in values):
        raise UsageError(f"--gravity: expected three finite numbers gx,gy,gz (m/s^2, each within "
                         f"+-1000), got {text!r}")
    return values


def command_line(args) -> str:
    """The command as one shell line, options in a fixed order."""
    words = ["flexarm", "import-urdf", args.urdf, "--tip", args.tip]
    if args.base is not None:
        words += ["--base", args.base]
    for option in args.flexible:
        words += ["--flexible", option]
    if args.gravity is not None:
        words += [f"--gravity={args.gravity}"]
    if args.name is not None:
        words += ["--name", args.name]
    words += ["-o", args.output]
    return shlex.join(words)


def run(args) -> int:
    from ..outputs import write_output_file
    from ..spec import load_spec_text
    from ..spec.urdf import import_urdf, load_urdf, parse_flexible

    stages = progress(args)
    check_output_file(args.output, "-o", inputs=[args.urdf])
    gravity = _gravity(args.gravity)
    flexible = [parse_flexible(text) for text in args.flexible]
    robot = load_urdf(args.urdf)
    stages.stage(f"read {args.urdf}: {len(robot.links)} links, {len(robot.joints)} joints")
    result = import_urdf(robot, tip=args.tip, base=args.base, flexible=flexible, gravity=gravity,
                         name=args.name, command=command_line(args))
    try:
        spec = load_spec_text(result.text, args.output)
    except SpecError as exc:        # e.g. an EI beyond the spec's bounds: nothing is written
        raise SpecError([f"{args.urdf}: the imported spec does not validate:"] + exc.problems) \
            from None
    stages.stage(f"imported {len(result.joints)} joints ({', '.join(result.joints)}), validated")
    for line in result.warnings:
        print(line, file=sys.stderr)
    warn(args, spec.warnings)
    write_output_file(args.output, result.text.encode("utf-8"), "-o")
    stages.stage(f"wrote {args.output}")
    return EXIT_OK
