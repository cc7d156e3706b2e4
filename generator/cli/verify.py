"""`flexarm verify`: emit, compile and check one arm end to end."""
from __future__ import annotations

import json

from .common import (EXIT_FAILURE, EXIT_OK, add_region_flags, add_verbose, parse_margin, parse_pose,
                     pose_warnings, progress, spec_warnings)


def register(subparsers):
    verify = subparsers.add_parser("verify", help="emit, compile and check one arm end to end")
    verify.add_argument("spec", help="the arm's YAML spec")
    verify.add_argument("--pose", required=True, help="joint angles t1,t2,... (rad, one per joint, "
                        "planar or spatial) of the passivity analysis; write --pose=-pi/8,... for "
                        "a leading minus")
    verify.add_argument("--scenario", metavar="S.yaml", help="certify this scenario's controller "
                        "(default: the emitted defaults on the default motion)")
    add_region_flags(verify)
    verify.add_argument("--json", action="store_true", help="print the report as one JSON object")
    add_verbose(verify)
    verify.set_defaults(run=run)
    return verify


def run(args) -> int:
    from .. import derive, load_spec
    from ..spec.scenario import check_against_model, load_scenario
    from ..verify.checks import verify

    margin = parse_margin(args.margin)
    stages = progress(args)
    spec = load_spec(args.spec)
    stages.stage(f"loaded {args.spec}")
    spec_warnings(args, spec)
    theta = parse_pose(args.pose, len(spec.joints), [j.name for j in spec.joints])
    pose_warnings(args, theta)
    scenario = None
    if args.scenario:
        scenario = load_scenario(args.scenario)
        model = derive(spec)
        check_against_model(scenario, model, len(model.task.rows))
    report = verify(spec, theta, scenario=scenario, region=args.region, margin=margin)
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
                     f"payload-dominated model: {s['worst_relative_error']:.1e}"
                     + (f" (gravity {s['gravity']})" if s.get("gravity") else ""))
        cut = [t for t in s.get("durations", []) if t < s["duration"]]
        if cut:
            lines.append(f"    {len(cut)} run(s) ended early (at t = {min(cut):.3g} s of {s['duration']:g} s) "
                         "near a singular pose, where J_theta^-T tau blows up")
    else:
        lines.append(f"  [n/a ] Theorem 1 storage identity: {s['reason']}")
    p = r["passivity_deficit"]
    lines.append("  passivity deficit of tauhat -> rhodot_mu (0: passive; min eig(G + G^H) / peak |G|):")
    lines.append("    payload x " + "".join(f"{'mu = ' + format(mu, 'g'):>13s}" for mu in p["mu"]))
    for scale, row in zip(p["payload_scale"], p["deficit"]):
        lines.append(f"    {scale:9g} " + "".join(f"{v:13.3e}" for v in row))
    if p.get("note"):
        lines.append(f"    {p['note']}")
    lines += _controller_lines(r["controller"]) + _convergence_lines(r["mode_convergence"])
    lines.append("verified" if r["passed"] else "VERIFICATION FAILED")
    return "\n".join(lines)


def _controller_lines(c) -> list:
    if not c["available"]:
        return [f"  [n/a ] controller of {c['source']}: {c['reason']}"]
    cert = c["certificate"]
    worst = ", ".join(f"{v:.3g}" for v in cert["worst_pose"])
    scales = cert["payload_scales"]
    g = c["gains"]
    law = (f"lqg, bandwidth {g['lqg']['bandwidth']:g} rad/s, {g['lqg']['entries']} schedule entries"
           if g["mode"] == "lqg" else f"{g['mode']}, mu = {g['mu']:g}")
    lines = [f"  [{'pass' if c['passed'] else 'FAIL'}] controller of {c['source']} ({law}, "
             f"{cert['sample_rate_hz']:g} Hz): sampled closed loop at rest, "
             f"largest spectral radius {cert['max_spectral_radius']:.6f} "
             + ("< 1, certified" if c["passed"] else
                (">= 1: NOT certified" if not cert["undamped_self_motion"] else
                 "; NOT certified: the redundant arm's self-motion is undamped (no null_damping), it drifts"))
             + f" (worst at theta = ({worst}) rad, payload x{cert['worst_payload_scale']:g})",
             f"    region: {cert['region_words']}",
             f"    searched: {cert['method_words']}; the path and the corners:",
             "    pose (rad)" + " " * 22 + "".join(f"{'payload x' + format(s, 'g'):>14s}" for s in scales)]
    for pose, row in zip(cert["poses"], cert["spectral_radii"]):
        label = "(" + ", ".join(f"{v:.3g}" for v in pose) + ")"
        lines.append(f"    {label:32s}" + "".join(f"{v:14.6f}" for v in row))
    lines += [f"    the certificate leaves out: {item}" for item in c["leaves_out"]]
    if "passivity" in c:
        lines.append(f"    passivity at the start pose: {c['passivity']['verdict']}")
    return lines


def _convergence_lines(m) -> list:
    if not m.get("available"):
        return [f"  [n/a ] frequencies' convergence in the modes: {m['reason']}"]
    lines = ["  frequencies (Hz, joints free) with the spec's modes and with one more per beam:"]
    for k, (f, g, ch, ok) in enumerate(zip(m["frequencies_hz"], m["with_one_more_mode_hz"],
                                           m["relative_change"], m["resolved"]), start=1):
        words = "resolved" if ok else "NOT resolved: more modes per beam are needed to trust it"
        lines.append(f"    mode {k}: {f:10.4g} -> {g:10.4g} ({100 * ch:.2g} %), {words}")
    return lines
