"""Validation guarantees generation (a property test): any random arm that `load_spec` accepts
generates C that compiles with the strict flags, C++ that compiles, and Python that imports,
with every constant finite. The arms are drawn to hit the structural corners: zero-length and
massless bodies, a joint with nothing after it, offsets, every shape family, gravity.
Bounded: a fixed number of examples, derandomised, so CI's time is known."""
from __future__ import annotations

import importlib.util
import math
import re
import subprocess

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from helpers import STRICT, eigen_include
import flexarm
from flexarm.errors import SpecError

EXAMPLES = 24
NUMBER = re.compile(r"\b(inf|nan)\b")
GENERATED = []          # the arms that validated and were generated and built
MIN_GENERATED = 8       # of the EXAMPLES draws (most validate): the property was exercised


@pytest.fixture(scope="module", autouse=True)
def enough_arms_were_generated():
    yield
    assert len(GENERATED) >= MIN_GENERATED, f"only {len(GENERATED)} of {EXAMPLES} arms validated"


def _number(low, high):
    """Zero a third of the time (the structural corners), else a value in [low, high]."""
    value = st.floats(low, high, allow_nan=False, allow_infinity=False)
    return st.one_of(st.just(0.0), value, value)


@st.composite
def arm_text(draw):
    lines, k = ["name: prop", "chain:"], 0
    for j in range(draw(st.integers(1, 4))):
        lines.append(f"  - joint: {{name: j{j + 1}, rotor_inertia: {draw(_number(0.0, 0.05))!r}}}")
        for _ in range(draw(st.integers(1, 2))):   # no body between two joints is refused
            k += 1
            length = draw(_number(0.05, 0.6))
            if draw(st.booleans()) and length > 0:
                shape = draw(st.sampled_from(["polynomial", "clamped_free", "clamped_mass"]))
                lines.append(f"  - body: {{name: b{k}, length: {length!r}, mass: {draw(st.floats(0.05, 2.0))!r}, "
                             f"flexible: {{EI: {draw(st.floats(0.5, 200.0))!r}, modes: {draw(st.integers(1, 3))}, "
                             f"shape: {shape}, damping_ratio: 0.01}}}}")
            else:
                mass = draw(_number(0.0, 3.0))
                cx = mass * length / 2
                inertia = mass * length * length / 3 + draw(_number(0.0, 0.01))
                offset = draw(st.one_of(st.none(), st.tuples(_number(-0.3, 0.5), _number(-0.2, 0.2))))
                extra = f", offset: [{offset[0]!r}, {offset[1]!r}]" if offset else ""
                lines.append(f"  - body: {{name: b{k}, length: {length!r}, mass: {mass!r}, "
                             f"first_moment: {cx!r}, inertia: {inertia!r}{extra}}}")
    pm = draw(_number(0.0, 5.0))
    lines.append(f"payload: {{mass: {pm!r}, inertia: {pm * 0.01!r}}}")
    if draw(st.booleans()):
        lines.append(f"end_effector: {{offset: [{draw(_number(-0.1, 0.2))!r}, 0.0]}}")
    if draw(st.booleans()):
        lines.append("gravity: [0.0, -9.81]")
    return "\n".join(lines) + "\n"


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(text=arm_text())
def test_every_valid_arm_generates_finite_code_that_builds(text, tmp_path_factory):
    try:
        spec = flexarm.load_spec_text(text, "prop.yaml")
    except SpecError:
        return                      # refused with its reasons: nothing to generate
    out = tmp_path_factory.mktemp("prop") / "out"
    flexarm.generate(spec, out)
    for path in sorted(out.glob("*.[ch]")):   # the Python prints the same constants (and would
        code = re.sub(r"/\*.*?\*/|\"[^\"\n]*\"", "", path.read_text(), flags=re.S)  # not import)
        assert not NUMBER.search(code), (path.name, text)
    subprocess.run(["cc", *STRICT, "-c", "-I", str(out), *[str(p) for p in out.glob("*.c")]],
                   check=True, capture_output=True, text=True, cwd=out)
    (out / "use.cpp").write_text('#include "prop_model.hpp"\nint main() { return 0; }\n')
    subprocess.run(["c++", "-std=c++17", "-Wall", "-Wextra", "-Werror", "-I", str(out), "-I",
                    eigen_include(), "-c", "use.cpp", "-o", "use.o"], check=True,
                   capture_output=True, text=True, cwd=out)
    for module in ("prop_model", "prop_control"):
        loader = importlib.util.spec_from_file_location(f"prop_{module}", out / f"{module}.py")
        loaded = importlib.util.module_from_spec(loader)
        loader.loader.exec_module(loaded)
    assert all(math.isfinite(v) for v in loaded.model.rigid_parameters(loaded.model.Params()))
    GENERATED.append(text)
