"""Arms the tests make up at random (seeded): a chain of 2-5 joints, each link a run of rigid and
flexible bodies with every shape family, offsets off the axis, payloads, gravity and end-effector
offsets. For each: the spec loads, the emitted C equals the emitted Python (1e-12) and both equal
model.numeric() and the independent reference model (1e-10)."""
from __future__ import annotations

import numpy as np
import pytest

from helpers import CModel, compile_shared, generate, import_module
from helpers import relative_error
from flexarm import derive, load_spec_text
from flexarm.verify.reference import ReferenceModel

SHAPES = ["polynomial", "clamped_free", "clamped_mass"]


def random_spec(seed):
    rng = np.random.default_rng(seed)
    lines = [f"name: random_arm_{seed}"]
    if rng.random() < 0.5:
        lines.append(f"gravity: [{rng.uniform(-3, 3):.4f}, {rng.uniform(-9.81, 0):.4f}]")
    lines.append("chain:")
    nj = 2 + seed % 4            # seeds 1..4 cover 3, 4, 5 and 2 joints
    k = beams = 0
    for j in range(nj):
        lines.append(f"  - joint: {{name: j{j + 1}, rotor_inertia: {rng.uniform(0.01, 0.3):.4f}}}")
        for _ in range(int(rng.integers(1, 4))):
            k += 1
            if rng.random() < 0.45:
                beams += 1
                lines.append(f"  - body: {{name: b{k}, length: {rng.uniform(0.2, 0.6):.4f}, "
                             f"mass: {rng.uniform(0.1, 0.5):.4f}, flexible: {{EI: {rng.uniform(20, 90):.3f}, "
                             f"modes: {int(rng.integers(1, 4))}, shape: {SHAPES[(seed + beams) % 3]}, "
                             f"damping_ratio: {rng.uniform(0, 0.05):.4f}}}}}")
            else:
                m = rng.uniform(0.1, 3.0)
                length = rng.uniform(0.0, 0.3)
                cx, cy = m * rng.uniform(0, 0.2), m * rng.uniform(-0.02, 0.02)
                inertia = (cx**2 + cy**2) / m + m * rng.uniform(0.0005, 0.01)
                offset = (f", offset: [{length:.4f}, {rng.uniform(-0.05, 0.05):.4f}]"
                          if rng.random() < 0.4 else "")
                lines.append(f"  - body: {{name: b{k}, length: {length:.4f}, mass: {m:.4f}, "
                             f"first_moment: {cx:.5f}, first_moment_y: {cy:.5f}, inertia: {inertia:.6f}{offset}}}")
    pm = rng.uniform(0.5, 10)
    lines.append(f"payload: {{mass: {pm:.4f}, first_moment: {pm * 0.05:.4f}, inertia: {pm * 0.01:.5f}}}")
    if rng.random() < 0.5:
        lines.append(f"end_effector: {{offset: [{rng.uniform(0, 0.1):.4f}, {rng.uniform(-0.05, 0.05):.4f}]}}")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("seed", [1, 2, 3, 4])
def test_random_arm_end_to_end(seed, tmp_path):
    spec = load_spec_text(random_spec(seed), f"random_{seed}.yaml")
    m = derive(spec)
    made = generate(m, tmp_path / m.name)
    out, ks = made.outdir, made.kernels
    c = CModel(compile_shared(out, [f"{m.name}_model.c", f"{m.name}_control.c"], m.name), ks)
    py = import_module(out / f"{m.name}_model.py", f"{m.name}_model")
    import_module(out / f"{m.name}_control.py", f"{m.name}_control")   # importable on its own
    num, ref = m.numeric(), ReferenceModel(spec)
    rng = np.random.default_rng(seed)
    for _ in range(20):
        q = np.concatenate([rng.uniform(-np.pi, np.pi, m.nj), 0.02 * rng.standard_normal(m.ne)])
        qd = rng.standard_normal(m.n)
        want = ref.evaluate(q, qd)
        M = c("mass_matrix", q)
        assert relative_error(M, py.mass_matrix(py.Params(), q)) < 1e-12
        assert relative_error(M, num.mass_matrix(q)) < 1e-10
        assert relative_error(M, want["M"]) < 1e-10
        h = c("bias", q, qd)
        assert relative_error(h, py.bias(py.Params(), q, qd)) < 1e-12
        assert np.linalg.norm(h - want["h"]) < 1e-10 * want["h_scale"]
        assert relative_error(c("tip_pose", q), want["rho"]) < 1e-10
        Jt, Je = c("jacobians", q)
        assert relative_error(Jt, want["J_theta"]) < 1e-10
        assert relative_error(Je, want["J_e"]) < 1e-10
        assert relative_error(c("gravity", q), want["g"]) < 1e-10
        tau = rng.standard_normal(m.nj)
        status, qdd = c.forward_dynamics(q, qd, tau)
        assert status == 0
        assert relative_error(qdd, py.forward_dynamics(py.Params(), q, qd, tau)) < 1e-12 * np.linalg.cond(M)
    assert relative_error(c("stiffness"), ref.K) < 1e-10
    assert relative_error(c("damping"), ref.D) < 1e-10
