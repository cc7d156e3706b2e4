"""`flexarm fmu`: export an arm as an FMU (FMI 2.0 or 3.0): the plant for Model Exchange, or the
closed loop of a scenario for Co-Simulation."""
from __future__ import annotations

from .common import EXIT_OK, UsageError, add_verbose, check_output_file, load_model, progress


def register(subparsers):
    fmu = subparsers.add_parser("fmu", help="export the plant (Model Exchange) or a scenario's "
                                "closed loop (Co-Simulation) as an FMU")
    fmu.add_argument("spec", help="the arm's YAML spec")
    fmu.add_argument("--scenario", metavar="S.yaml",
                     help="the closed loop to export (--kind cs; default: the arm's default motion "
                     "under its emitted default gains); with --kind me, the start pose and stop time")
    fmu.add_argument("-o", "--output", required=True, metavar="OUT.fmu",
                     help="the FMU file (written atomically, only once complete)")
    fmu.add_argument("--fmi", choices=("2", "3"), default="2", help="the FMI version (default 2)")
    fmu.add_argument("--kind", choices=("me", "cs"), default="me",
                     help="me: Model Exchange of the plant (default); cs: Co-Simulation of the "
                     "closed loop")
    add_verbose(fmu)
    fmu.set_defaults(run=run)
    return fmu


def run(args) -> int:
    from ..fmu import build_fmu, write_fmu
    from ..fmu.build import FmuRefused
    from ..spec.scenario import load_scenario
    from ..tuning.report import default_scenario

    check_output_file(args.output, "-o", inputs=[args.spec, args.scenario])   # before any work
    stages = progress(args)
    model = load_model(args, stages)
    scenario = load_scenario(args.scenario) if args.scenario else None
    if scenario is None and args.kind == "cs":
        scenario = default_scenario(model)
        stages.stage(f"no --scenario: the default closed loop ({scenario.name})")
    try:
        made = build_fmu(model, args.kind, args.fmi, scenario)
    except FmuRefused as exc:
        raise UsageError(f"flexarm fmu: {exc}") from None
    stages.stage("compiled the FMU")
    path = write_fmu(made, args.output, "-o")
    print(summary(made, path))
    return EXIT_OK


def summary(made, path) -> str:
    """What was written, for the terminal: the file, its kind, and its variables by kind."""
    layout = made.layout
    counts = {}
    for v in layout.variables:
        counts[v.kind] = counts.get(v.kind, 0) + 1
    kind = "Model Exchange (the plant)" if layout.kind == "me" else "Co-Simulation (the closed loop)"
    parts = ", ".join(f"{n} {k}" for k, n in counts.items() if k != "independent")
    version = "3.0" if 'fmiVersion="3.0"' in made.model_description else "2.0"
    # a device or a FIFO has no size to show (/dev/null's would read 0 KiB)
    size = f" ({path.stat().st_size / 1024:.0f} KiB)" if path.is_file() else ""
    return (f"wrote {path}{size}: FMI {version} {kind}, "
            f"{len(layout.variables)} variables ({parts})")
