"""`flexarm verify`: emit, compile and check one arm end to end."""
from __future__ import annotations

import json

from . import EXIT_FAILURE, EXIT_OK
from .common import add_verbose, parse_pose, pose_warnings, progress, spec_warnings


def register(subparsers):
    verify = subparsers.add_parser("verify", help="emit, compile and check one arm end to end")
    verify.add_argument("spec", help="the arm's YAML spec")
    verify.add_argument("--pose", required=True, help="joint angles t1,t2,... (rad) of the "
                        "passivity analysis; write --pose=-pi/8,... for a leading minus")
    verify.add_argument("--json", action="store_true", help="print the report as one JSON object")
    add_verbose(verify)
    verify.set_defaults(run=run)
    return verify


def run(args) -> int:
    from .. import load_spec
    from ..verify.checks import verify

    stages = progress(args)
    spec = load_spec(args.spec)
    stages.stage(f"loaded {args.spec}")
    spec_warnings(args, spec)
    theta = parse_pose(args.pose, len(spec.joints), [j.name for j in spec.joints])
    pose_warnings(args, theta)
    report = verify(spec, theta)
    stages.stage(f"verified {report['name']}: " + ("passed" if report["passed"] else "FAILED"))
    if args.json:
        print(json.dumps(report, indent=2))
    else:
        print(format_verify(report))
    return EXIT_OK if report["passed"] else EXIT_FAILURE


def format_verify(r) -> str:
    def mark(ok):
        return "pass" if ok else "FAIL"
    c, m, e, s = r["codegen"], r["mass_matrix"], r["energy_balance"], r["storage_identity"]
    lines = [f"{r['name']} at theta = ({', '.join(f'{t:.4g}' for t in r['pose'])}) rad",
             f"  [{mark(c['passed'])}] emitted C vs Python {c['worst']['c_vs_python']:.1e}, "
             f"vs the reference model {c['worst']['c_vs_reference']:.1e} ({c['states']} states)",
             f"  [{mark(m['passed'])}] M positive definite (min eigenvalue {m['min_eigenvalue']:.3g}), "
             f"Mdot - 2C skew ({m['skew_error']:.1e})",
             f"  [{mark(e['passed'])}] energy balance of tau -> thetadot: {e['worst_relative_error']:.1e} "
             f"({e['runs']} random input runs)"]
    if s.get("available"):
        lines.append(f"  [{mark(s['passed'])}] Theorem 1 storage identity (eqs. 17-19) on the "
                     f"payload-dominated model: {s['worst_relative_error']:.1e}")
    else:
        lines.append(f"  [n/a ] Theorem 1 storage identity: {s['reason']}")
    p = r["passivity_deficit"]
    lines.append("  passivity deficit of tauhat -> rhodot_mu (0: passive; min eig(G + G^H) / peak |G|):")
    lines.append("    payload x " + "".join(f"{'mu = ' + format(mu, 'g'):>13s}" for mu in p["mu"]))
    for scale, row in zip(p["payload_scale"], p["deficit"]):
        lines.append(f"    {scale:9g} " + "".join(f"{v:13.3e}" for v in row))
    lines.append("verified" if r["passed"] else "VERIFICATION FAILED")
    return "\n".join(lines)
