"""Emitted model code (NAME_model.c via ctypes, NAME_model.py, NAME_model.hpp) for every bundled
spec: compiled with -std=c99 -Wall -Wextra -Werror -pedantic, then compared at 50 seeded states:
C against Python (1e-12), and both against model.numeric() and the independent reference (1e-10)."""
from __future__ import annotations

import subprocess
from functools import lru_cache

import numpy as np
import pytest

from helpers import CModel, compile_shared, eigen_include, generate, import_module
from helpers import ALL_SPEC_IDS, SPATIAL_SPEC_IDS, SPEC_IDS, model_of, random_states, reference_of, relative_error

C_VS_PY = 1e-12
VS_REFERENCE = 1e-10


@lru_cache(maxsize=None)
def built(name, root):
    m = model_of(name)
    made = generate(m, f"{root}/{name}")
    out, ks = made.outdir, made.kernels
    lib = compile_shared(out, [f"{name}_model.c"], f"{name}_model")
    return m, ks, CModel(lib, ks), import_module(out / f"{name}_model.py", f"{name}_model"), out


@pytest.fixture(scope="module")
def root(tmp_path_factory):
    return str(tmp_path_factory.mktemp("generated"))


def _inputs(kernel, q, qd, rng, model):
    """Arguments of a kernel at a random state, by input name; the runtime parameters the
    spec's values, flat (test_runtime_params.py varies them)."""
    values = {"q": q, "qd": qd}
    out = []
    for arg in kernel.inputs:
        out.append(model.runtime_defaults if arg.params else
                   values[arg.name] if arg.name in values else
                   rng.uniform(-np.pi, np.pi, arg.size) if arg.name == "theta" else
                   0.02 * rng.standard_normal(arg.size) if arg.name == "tips" else
                   rng.standard_normal(arg.size))
    return out


@pytest.mark.parametrize("name", ALL_SPEC_IDS)
def test_every_c_function_equals_python(name, root):
    m, ks, c, py, _ = built(name, root)
    rng = np.random.default_rng(41)
    for kernel in ks.group("model"):
        if not kernel.public:
            continue
        for q, qd in random_states(m, 50, seed=42):
            args = _inputs(kernel, q, qd, rng, m)
            got_c, got_py = c(kernel.name, *args), getattr(py, kernel.name)(*args)
            if not isinstance(got_c, tuple):
                got_c, got_py = (got_c,), (got_py,)
            for a, b in zip(got_c, got_py):
                assert a.shape == b.shape
                assert relative_error(a, b) < C_VS_PY, kernel.name


@pytest.mark.parametrize("name", SPEC_IDS)
def test_c_equals_numeric_model_and_reference(name, root):
    m, ks, c, py, _ = built(name, root)
    num, ref = m.numeric(), reference_of(name)
    rng = np.random.default_rng(43)
    for q, qd in random_states(m, 50, seed=44):
        want = ref.evaluate(q, qd)
        Jt, Je = c("jacobians", q)
        checks = {
            "M": (c("mass_matrix", q), num.mass_matrix(q), want["M"]),
            "rho": (c("tip_pose", q), num.tip_pose(q), want["rho"]),
            "J_theta": (Jt, num.jacobians(q)[0], want["J_theta"]),
            "J_e": (Je, num.jacobians(q)[1], want["J_e"]),
            "g": (c("gravity", q), num.gravity(q), want["g"]),
            "Jdot": (c("jacobian_dot_theta", q, qd), num.jdot_theta(q, qd), want["Jdot_theta"]),
        }
        for key, (got, numeric, reference) in checks.items():
            assert relative_error(got, numeric) < VS_REFERENCE, key
            assert relative_error(got, reference) < VS_REFERENCE, key
        h = c("bias", q, qd)
        assert np.linalg.norm(h - want["h"]) < VS_REFERENCE * want["h_scale"]
        C = c("coriolis", q, qd)
        assert relative_error(C, num.coriolis(q, qd)) < VS_REFERENCE
        assert np.linalg.norm(C @ qd - h) < VS_REFERENCE * want["h_scale"]
        theta, thetadot, v, a = (rng.standard_normal(m.nj) for _ in range(4))
        Y = c("rigid_regressor", theta, thetadot, v, a)
        assert relative_error(Y, num.rigid_regressor(theta, thetadot, v, a)) < VS_REFERENCE
        assert relative_error(c("rigid_inverse_dynamics", theta, thetadot, v, a),
                              Y @ m.parameter_values) < VS_REFERENCE
        rigid = np.concatenate([theta, np.zeros(m.ne)])
        assert relative_error(c("rigid_tip_pose", theta), num.tip_pose(rigid)) < VS_REFERENCE
        assert relative_error(c("rigid_jacobian", theta), num.jacobians(rigid)[0]) < VS_REFERENCE
        rigid_rate = np.concatenate([thetadot, np.zeros(m.ne)])
        assert relative_error(c("rigid_jacobian_dot", theta, thetadot),
                              num.jdot_theta(rigid, rigid_rate)) < VS_REFERENCE
    assert relative_error(c("stiffness"), ref.K) < VS_REFERENCE
    assert relative_error(c("damping"), ref.D) < VS_REFERENCE


def test_c_sections_compute_the_same_functions(tmp_path):
    """Every kernel of the paper's arm emitted as a chain of 10-operation C sections (long kernels
    are cut so for compile time, printer.c_sections), so nearly every work slot crosses a section
    boundary through `carry`: every function must still equal the emitted Python."""
    m = model_of("canterbury_arm")
    ks = generate(m, tmp_path / "out", section_operations=40).kernels
    source = (tmp_path / "out" / "canterbury_arm_model.c").read_text()
    assert source.count("_section") > 200
    c = CModel(compile_shared(tmp_path / "out", ["canterbury_arm_model.c"], "sectioned"), ks)
    py = import_module(tmp_path / "out" / "canterbury_arm_model.py", "sectioned_model")
    rng = np.random.default_rng(47)
    for q, qd in random_states(m, 20, seed=48):
        for kernel in ks.group("model"):
            if kernel.public:
                args = _inputs(kernel, q, qd, rng, m)
                got_c, got_py = c(kernel.name, *args), getattr(py, kernel.name)(*args)
                for a, b in zip(*((got_c, got_py) if isinstance(got_c, tuple) else ((got_c,), (got_py,)))):
                    assert relative_error(a, b) < C_VS_PY, kernel.name
        tau = rng.standard_normal(m.nj)
        status, qdd = c.forward_dynamics(q, qd, tau)
        assert status == 0 and relative_error(qdd, py.forward_dynamics(py.Params(), q, qd, tau)) < C_VS_PY


@pytest.mark.parametrize("name", ALL_SPEC_IDS)
def test_forward_dynamics_c_python_numeric(name, root):
    m, ks, c, py, _ = built(name, root)
    num = m.numeric()
    rng = np.random.default_rng(45)
    for q, qd in random_states(m, 50, seed=46):
        tau = rng.standard_normal(m.nj)
        status, qdd = c.forward_dynamics(q, qd, tau)
        assert status == 0
        want = num.forward_dynamics(q, qd, tau)
        # LDL^T against LAPACK's Cholesky: both backward-stable, so compare residuals' scale
        M = num.mass_matrix(q)
        assert np.linalg.norm(M @ (qdd - want)) < VS_REFERENCE * np.linalg.norm(M) * np.linalg.norm(want)
        assert relative_error(py.forward_dynamics(py.Params(), q, qd, tau), qdd) < C_VS_PY * np.linalg.cond(M)


@pytest.mark.parametrize("name", SPEC_IDS)
def test_tip_pose_from_beam_tips_is_the_model_kinematics(name, root):
    """The strain-gauge kinematics: rho from (u_L, u'_L) of each beam equals tip_pose(q)."""
    m, ks, c, py, _ = built(name, root)
    for q, _ in random_states(m, 20, seed=47):
        tips = []
        for beam in m.spec.beams:
            bi, coords = m.integrals[beam.name], list(m.beam_coords[beam.name])
            tips += [bi.psi_tip @ q[coords], bi.slope_tip @ q[coords]]
        assert relative_error(c("tip_pose_from_beam_tips", q[:m.nj], np.array(tips)),
                              c("tip_pose", q)) < C_VS_PY


@pytest.mark.parametrize("name", ALL_SPEC_IDS)
def test_cpp_wrapper_compiles_and_agrees(name, root, tmp_path):
    m, ks, c, py, out = built(name, root)
    rows = 3 if m.planar else 6
    program = tmp_path / "main.cpp"
    program.write_text(f"""
#include <cstdio>
#include "{name}_model.hpp"
int main() {{
    {name}::VectorQ q;
    for (int i = 0; i < {name}::NQ; ++i) q(i) = 0.1 * (i + 1);
    const {name}::Params &p = {name}::params_default();
    {name}::MatrixQ M = {name}::mass_matrix(p, q);
    {name}::Matrix{rows}J Jt; {name}::Matrix{rows}E Je;
    {name}::jacobians(p, q, Jt, Je);
    std::printf("%.17g %.17g\\n", M(0, {m.n - 1}), Jt(1, 0));
    return 0;
}}
""")
    exe = tmp_path / "main"
    # -O0: what is checked is that the wrapper and the model compile as C++ and agree with the C
    # (no -ffast-math, no FMA contraction on x86-64: the same IEEE operations at any -O)
    subprocess.run(["g++", "-std=c++17", "-Wall", "-Wextra", "-Werror", "-O0", "-I", str(out),
                    "-I", eigen_include(), str(program), str(out / f"{name}_model.c"), "-o", str(exe)],
                   check=True, capture_output=True, text=True)
    printed = [float(x) for x in subprocess.run([str(exe)], check=True, capture_output=True,
                                                text=True).stdout.split()]
    q = 0.1 * np.arange(1, m.n + 1)
    assert printed[0] == pytest.approx(c("mass_matrix", q)[0, m.n - 1], rel=1e-15, abs=1e-300)
    assert printed[1] == pytest.approx(c("jacobians", q)[0][1, 0], rel=1e-15, abs=1e-300)


def test_forward_dynamics_reports_bad_input(root):
    m, ks, c, py, _ = built("canterbury_arm", root)
    q, qd, tau = np.zeros(m.n), np.zeros(m.n), np.zeros(m.nj)
    for bad in (np.nan, np.inf, -np.inf):
        for which in range(3):
            args = [q.copy(), qd.copy(), tau.copy()]
            args[which][0] = bad
            status, qdd = c.forward_dynamics(*args)
            assert status == 1 and np.all(qdd == 0.0)
            with pytest.raises(py.ModelError) as info:
                py.forward_dynamics(py.Params(), *args)
            assert info.value.code == 1
    status, qdd = c.forward_dynamics(np.full(m.n, 1e300), qd, tau)   # finite but absurd
    assert status in (0, 2, 3) and np.all(np.isfinite(qdd))


def test_emitted_c_allocates_nothing_and_has_no_mutable_state():
    """Every emitted .c/.h in generated/: no allocation or I/O calls, file-scope data only const,
    and no function calls itself (the emitted kernels are straight-line code)."""
    import re
    from helpers import ROOT
    banned = re.compile(r"\b(malloc|calloc|realloc|free|printf|fprintf|puts|exit|abort|alloca)\s*\(")
    mutable_static = re.compile(r"^static\s+(?!inline\b|const\b)(?:\w+\s+)+\**\w+\s*(\[[^\]]*\])*\s*(=|;)", re.M)
    mutable_global = re.compile(r"^(?!static|extern|typedef|const|#|\s|/|\*|\})\w[\w\s\*]*\s\**\w+\s*(\[[^\]]*\])*\s*(=|;)", re.M)
    # a function definition, its name written out or through the controller library's FX(name)
    definition = re.compile(r"^(?:static\s+)?(?:int|void)\s+(FX\(\w+\)|\w+)\s*\(", re.M)
    files = sorted((ROOT / "generated").glob("*/*.[ch]"))
    assert files
    for path in files:
        text = path.read_text()
        if path.name == "example_main.c":
            continue        # a user's program around the library: it prints and owns its state
        assert not banned.search(text), path
        assert not mutable_static.search(text), path
        assert not mutable_global.search(text), path
        bodies = re.split(r"^(?=(?:static\s+)?(?:int|void)\s+(?:FX\(\w+\)|\w+)\s*\()", text, flags=re.M)
        for body in bodies:
            head = definition.match(body)
            if head and "{" in body:
                inner = body[body.index("{"):]
                assert not re.search(rf"\b{re.escape(head.group(1))}\s*\(", inner), (path, head.group(1))


@pytest.mark.parametrize("name", SPATIAL_SPEC_IDS)
def test_spatial_c_equals_the_spatial_reference(name, root):
    """A spatial arm's emitted plant (its controllers are emitted beside it): the transform and
    six-row Jacobians against the independent 3-D model, the rigid robot's against numeric()."""
    from flexarm.verify.reference_spatial import SpatialReferenceModel
    m, ks, c, py, out = built(name, root)
    assert (out / f"{name}_control.c").exists()
    ref, num = SpatialReferenceModel(m.spec), m.numeric()
    for q, qd in random_states(m, 5, seed=63):
        assert relative_error(c("tip_transform", q), ref.tip_transform(q)) < VS_REFERENCE
        for got, want in zip(c("jacobians", q), ref.jacobians(q)):
            assert relative_error(got, want) < VS_REFERENCE
        assert relative_error(c("mass_matrix", q), ref.mass_matrix(q)) < VS_REFERENCE
        theta = q[:m.nj]
        assert relative_error(c("rigid_tip_transform", theta), num.rigid_tip_transform(theta)) < C_VS_PY
        J_rigid = num.jacobians(np.concatenate([theta, np.zeros(m.ne)]))[0]
        assert relative_error(c("rigid_jacobian", theta), J_rigid) < C_VS_PY


@pytest.mark.parametrize("name", SPATIAL_SPEC_IDS)
def test_a_spatial_header_names_the_twist_rows(name, root):
    m, *_, out = built(name, root)
    header = (out / f"{name}_model.h").read_text()
    P = name.upper()
    for k, row in enumerate(("X", "Y", "Z", "RX", "RY", "RZ")):
        assert f"#define {P}_ROW_{row} {k}\n" in header
    assert f"#define {P}_NT {len(m.task.rows)}\n" in header
