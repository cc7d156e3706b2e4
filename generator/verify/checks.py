"""`flexarm verify`: emit, compile and check one arm end to end.

* the emitted C against the emitted Python against the independent reference model;
* M symmetric positive definite and Mdot - 2C skew-symmetric (Mdot by AD, not from C);
* the energy balance of the collocated map tau -> thetadot along random input runs: the integral
  of tau^T thetadot equals the change of T + V plus the dissipated energy;
* Theorem 1's storage identity (eqs. 17-19) on the emitted payload-dominated model;
* the passivity deficit of the linearised map tauhat -> rhodot_mu at a pose;
* the controller's certificate and the frequencies' convergence in the modes (controller.py).
"""
from __future__ import annotations

import dataclasses
import importlib.util
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from .. import pipeline
from ..errors import FlexarmError
from ..model import derive
from ..model.analysis import SINGULAR_CONDITION
from ..model.passivity import passivity_deficit_at
from ..spec.variants import plant_variant
from .clib import CModel, compile_shared
from .reference import ReferenceModel
from .reference_spatial import SpatialReferenceModel

AGREEMENT = {"c_vs_python": 1e-12, "c_vs_reference": 1e-10}
ENERGY_TOLERANCE = 1e-8        # relative, at DOP853 rtol = atol = 1e-11
RUN_CONDITION = 1e3            # cond(J_theta) at which a storage-identity run ends (near-singular)
MUS = (0.0, 0.5, 0.92, 1.0, 1.2)
PAYLOAD_SCALES = (1.0, 10.0, 100.0)


@dataclasses.dataclass
class Built:
    model: object
    kernels: object
    c: CModel
    py: object
    directory: Path


def build(model, directory) -> Built:
    out = Path(directory) / model.name
    ks = pipeline.generate(model, out).kernels
    lib = compile_shared(out, [f"{model.name}_model.c", f"{model.name}_verify.c"],
                         f"{model.name}_verify")
    spec = importlib.util.spec_from_file_location(f"{model.name}_model_verify", out / f"{model.name}_model.py")
    py = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(py)
    return Built(model, ks, CModel(lib, ks), py, out)


def _rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = np.linalg.norm(b)
    return float(np.linalg.norm(a - b) / (scale if scale > 0 else 1.0))


def _states(model, count, seed):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield (np.concatenate([rng.uniform(-np.pi, np.pi, model.nj), 0.02 * rng.standard_normal(model.ne)]),
               rng.standard_normal(model.n))


def reference_model(spec):
    """The independent reference of a spec: the planar one, or the spatial one (CONVENTIONS 7)."""
    return ReferenceModel(spec) if spec.is_planar else SpatialReferenceModel(spec)


def reference_values(ref, q, qd) -> dict:
    """M, pose (rho planar, the 4 x 4 transform spatial), J_theta, J_e, g, h, h_scale and the
    gravity potential Vg of either reference at (q, qd)."""
    if isinstance(ref, ReferenceModel):
        return ref.evaluate(q, qd)
    M = ref.mass_matrix(q)
    Jt, Je = ref.jacobians(q)
    # h is quadratic in the rates and may cancel at a state: measured against ||M|| |qd|^2
    return {"M": M, "rho": ref.tip_transform(q), "J_theta": Jt, "J_e": Je, "g": ref.gravity(q),
            "h": ref.bias(q, qd), "h_scale": float(np.linalg.norm(M) * (qd @ qd)),
            "Vg": ref.energies(q, qd)[2]}


def codegen_agreement(b: Built, ref, count=20) -> dict:
    """Worst relative differences over `count` random states."""
    worst = {"c_vs_python": 0.0, "c_vs_reference": 0.0}
    rng = np.random.default_rng(7)
    p = b.py.Params()      # the spec's runtime values, as the reference has them
    pose = "tip_pose" if b.model.planar else "tip_transform"
    for q, qd in _states(b.model, count, 8):
        want = reference_values(ref, q, qd)
        Jt, Je = b.c("jacobians", q)
        pairs = [(b.c("mass_matrix", q), b.py.mass_matrix(p, q), want["M"]),
                 (b.c(pose, q), getattr(b.py, pose)(p, q), want["rho"]),
                 (Jt, b.py.jacobians(p, q)[0], want["J_theta"]),
                 (Je, b.py.jacobians(p, q)[1], want["J_e"]),
                 (b.c("gravity", q), b.py.gravity(p, q), want["g"])]
        for c_value, py_value, reference in pairs:
            worst["c_vs_python"] = max(worst["c_vs_python"], _rel(c_value, py_value))
            worst["c_vs_reference"] = max(worst["c_vs_reference"], _rel(c_value, reference))
        h = b.c("bias", q, qd)
        worst["c_vs_python"] = max(worst["c_vs_python"], _rel(h, b.py.bias(p, q, qd)))
        worst["c_vs_reference"] = max(worst["c_vs_reference"],
                                      float(np.linalg.norm(h - want["h"]) / want["h_scale"]))
        tau = rng.standard_normal(b.model.nj)
        status, qdd = b.c.forward_dynamics(q, qd, tau)
        if status != 0:
            raise FlexarmError(f"forward dynamics failed with status {status} at a random state")
    worst["c_vs_reference"] = max(worst["c_vs_reference"], _rel(b.c("stiffness"), ref.K),
                                  _rel(b.c("damping"), ref.D))
    return {"worst": worst, "tolerance": AGREEMENT,
            "passed": bool(all(worst[k] < AGREEMENT[k] for k in worst)), "states": count}


def mass_matrix_properties(b: Built, count=50) -> dict:
    sx = b.model.sx
    mdot = ca.Function("Mdot", [sx.q, sx.qd], [ca.jtimes(sx.M, sx.q, sx.qd)])
    min_eig, worst_sym, worst_skew = np.inf, 0.0, 0.0
    for q, qd in _states(b.model, count, 9):
        M = b.c("mass_matrix", q)
        min_eig = min(min_eig, float(np.linalg.eigvalsh(M).min()))
        worst_sym = max(worst_sym, float(np.abs(M - M.T).max() / np.abs(M).max()))
        Md, C = np.array(mdot(q, qd)), b.c("coriolis", q, qd)
        N = Md - 2 * C
        worst_skew = max(worst_skew, float(np.linalg.norm(N + N.T) /
                                           max(np.linalg.norm(Md) + 2 * np.linalg.norm(C), 1e-300)))
    return {"min_eigenvalue": min_eig, "symmetry_error": worst_sym, "skew_error": worst_skew,
            "passed": bool(min_eig > 0 and worst_sym < 1e-14 and worst_skew < 1e-12), "states": count}


def _random_torque(rng, nj):
    """A smooth random input: a few sines per joint."""
    amp, freq, phase = rng.uniform(0.2, 1.0, (3, nj)), rng.uniform(0.3, 3.0, (3, nj)), \
        rng.uniform(0, 2 * np.pi, (3, nj))
    return lambda t: (amp * np.sin(freq * 2 * np.pi * t + phase)).sum(axis=0)


def energy_balance(b: Built, ref, runs=3, duration=1.0) -> dict:
    """Integral of tau^T thetadot = change of T + V + integral of qd^T D qd, on the emitted C;
    V = 1/2 q^T K q + V_g, gravity's potential from the independent reference (the emitted g is
    its gradient, so a wrong g shows here as a residual)."""
    m, c = b.model, b.c
    n, nj = m.n, m.nj
    K, D = c("stiffness"), c("damping")
    worst = 0.0
    rng = np.random.default_rng(10)
    for _ in range(runs):
        torque = _random_torque(rng, nj)

        def rhs(t, x):
            q, qd = x[:n], x[n:2 * n]
            tau = torque(t)
            status, qdd = c.forward_dynamics(q, qd, tau)
            if status != 0:
                raise FlexarmError(f"forward dynamics failed with status {status}")
            return np.concatenate([qd, qdd, [qd[:nj] @ tau, qd @ D @ qd]])

        x0 = np.concatenate([rng.uniform(-1, 1, nj), 0.01 * rng.standard_normal(m.ne),
                             0.3 * rng.standard_normal(n), [0.0, 0.0]])
        sol = solve_ivp(rhs, (0, duration), x0, method="DOP853", rtol=1e-11, atol=1e-11)

        def energy(x):
            q, qd = x[:n], x[n:2 * n]
            return 0.5 * qd @ c("mass_matrix", q) @ qd + 0.5 * q @ K @ q + reference_values(ref, q, qd)["Vg"]
        E0, E1 = energy(sol.y[:, 0]), energy(sol.y[:, -1])
        work, dissipated = sol.y[2 * n, -1], sol.y[2 * n + 1, -1]
        scale = max(abs(E0), abs(E1), abs(work), abs(dissipated), 1e-12)
        worst = max(worst, abs(work - (E1 - E0) - dissipated) / scale)
    return {"worst_relative_error": worst, "tolerance": ENERGY_TOLERANCE, "runs": runs,
            "passed": bool(worst < ENERGY_TOLERANCE)}


def storage_identity(b: Built, mu_values=MUS, duration=1.0, theta=None) -> dict:
    """S_mu(T) - S_mu(0) = integral of rhodot_mu^T tauhat - (1 - mu) qd^T D qd (eqs. 17-19) along
    the emitted payload-dominated model, for random inputs, each run from the joint angles theta
    (default a fixed pose of up to three joints, random beyond)."""
    names = {k.name for k in b.kernels.kernels}
    if "payload_dominated_storage" not in names:
        return {"available": False, "reason": "needs flexible links and a square task Jacobian"}
    m, c = b.model, b.c
    n, nj = m.n, m.nj
    rows, straight = list(m.task.rows), np.zeros(m.ne)
    rng = np.random.default_rng(11)
    worst, reached = 0.0, []
    for mu in mu_values:
        torque = _random_torque(rng, nj)

        def rhs(t, z):
            x = z[:2 * n]
            tau = torque(t)
            terms = c("payload_dominated_storage", x, tau, [mu])
            return np.concatenate([c("payload_dominated_dynamics", x, tau), [terms[1], terms[2]]])

        def singular_values(th):
            return np.linalg.svd(c("jacobians", np.concatenate([th, straight]))[0][rows], compute_uv=False)

        theta0 = np.asarray(theta, float) if theta is not None else \
            np.array([0.1, 0.9, 0.3][:nj] if nj <= 3 else rng.uniform(-1, 1, nj))
        s0 = singular_values(theta0)
        limit = max(RUN_CONDITION, 10 * s0[0] / s0[-1])

        def regular(t, z):
            # random torques can drive a light wrist into a singular pose, where tauhat = J^-T tau
            # and the integration error blow up: the run ends where cond(J) reaches the limit
            s = singular_values(z[:nj])
            return s[-1] * limit - s[0]
        regular.terminal = True

        x0 = np.concatenate([theta0, 0.005 * rng.standard_normal(m.ne), 0.2 * rng.standard_normal(n)])
        sol = solve_ivp(rhs, (0, duration), np.concatenate([x0, [0.0, 0.0]]), method="DOP853",
                        rtol=1e-11, atol=1e-11, events=regular)
        reached.append(float(sol.t[-1]))
        zero_tau = np.zeros(nj)
        S0 = c("payload_dominated_storage", sol.y[:2 * n, 0], zero_tau, [mu])[0]
        S1 = c("payload_dominated_storage", sol.y[:2 * n, -1], zero_tau, [mu])[0]
        supply, dissipated = sol.y[2 * n, -1], sol.y[2 * n + 1, -1]
        scale = max(abs(S0), abs(S1), abs(supply), abs(dissipated), 1e-12)
        worst = max(worst, abs((S1 - S0) - (supply - dissipated)) / scale)
    # the paper's eqs. 6-8 have no gravity: the identity is checked on the model as written,
    # gravity's potential is in the energy balance of the full model instead
    return {"available": True, "worst_relative_error": worst, "tolerance": ENERGY_TOLERANCE,
            "mu": list(mu_values), "passed": bool(worst < ENERGY_TOLERANCE),
            "duration": duration, "durations": reached,   # shorter where a run neared a singular pose
            "gravity": "left out, as in the paper's model" if m.spec.has_gravity else None}


def passivity_table(spec, theta, mus=MUS, scales=PAYLOAD_SCALES) -> dict:
    deficits = []
    for scale in scales:
        model = derive(plant_variant(spec, scale, name=spec.name))
        deficits.append([passivity_deficit_at(model, theta, mu) for mu in mus])
    p = spec.payload
    empty = p.scaled(2.0) == p     # no mass, moment or inertia: scaling leaves the arm as it is
    return {"mu": list(mus), "payload_scale": list(scales), "deficit": deficits,
            "note": "the spec has no payload: scaling it changes nothing, so the rows are equal "
                    "(the theory's payload dominance needs a payload)" if empty else None}


def check_pose(model, theta):
    if len(theta) != model.nj:
        raise FlexarmError(f"--pose: expected {model.nj} angles, got {len(theta)}")
    if model.ne == 0:
        raise FlexarmError("verify needs a flexible arm: the passivity of tauhat -> rhodot_mu is "
                           "about elastic modes")
    rows = list(model.task.rows)
    if len(rows) != model.nj:
        # tauhat = J^-T tau (eq. 7) and Theorem 1 need J square: a redundant arm's tau has a
        # null-space part no task force accounts for
        raise FlexarmError(f"the passivity analysis needs a square task Jacobian: {model.nj} joints "
                           f"but {len(rows)} task rows ({', '.join(model.task.names)}): give the "
                           "arm as many task coordinates as joints (by default a planar arm of 1 to "
                           "3 joints, a spatial one of 3 (position) or 6 (full pose))")
    J = model.numeric().jacobians(np.concatenate([theta, np.zeros(model.ne)]))[0][rows]
    if np.linalg.cond(J) > SINGULAR_CONDITION:
        pose = ", ".join(f"{float(t):.4g}" for t in theta)
        raise FlexarmError(f"the pose ({pose}) is kinematically singular "
                           "(J_theta is not invertible there): pick another --pose")


def verify(spec, theta, directory=None, scenario=None, region="box", margin=None) -> dict:
    """Every check of the module docstring, and the controller's of verify/controller.py (the
    scenario's gains, or the emitted defaults without one, certified over `region`)."""
    from .controller import controller_certificate, mode_convergence
    model = derive(spec)
    check_pose(model, np.asarray(theta, float))
    with tempfile.TemporaryDirectory() as tmp:
        b = build(model, directory or tmp)
        ref = reference_model(spec)
        report = {
            "name": model.name, "pose": list(map(float, theta)),
            "codegen": codegen_agreement(b, ref),
            "mass_matrix": mass_matrix_properties(b),
            "energy_balance": energy_balance(b, ref),
            # from the pose check_pose found regular
            "storage_identity": storage_identity(b, theta=np.asarray(theta, float)),
        }
    report["passivity_deficit"] = passivity_table(spec, np.asarray(theta, float))
    report["controller"] = controller_certificate(spec, model, scenario, region=region, margin=margin)
    report["mode_convergence"] = mode_convergence(spec, model, np.asarray(theta, float))
    report["passed"] = bool(all(report[k]["passed"] for k in ("codegen", "mass_matrix", "energy_balance"))
                            and report["controller"]["passed"] is not False
                            and report["storage_identity"].get("passed", True))
    return report
