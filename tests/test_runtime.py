"""The header-only C runtime (runtime_c/), exported through tests/runtime_exports.c: the
Butterworth design against scipy.signal, RK4's fourth-order convergence on an oscillator with a
known solution, LU solves against numpy, and the back-and-forth schedule."""
from __future__ import annotations

import ctypes
import re
import subprocess

import numpy as np
import pytest
import scipy.signal

from helpers import STRICT
from helpers import ROOT

D = ctypes.c_double
P = ctypes.POINTER(D)


@pytest.fixture(scope="module")
def rt(tmp_path_factory):
    out = tmp_path_factory.mktemp("runtime")
    lib = out / "libruntime.so"
    subprocess.run(["cc", *STRICT, "-shared", "-fPIC", "-I", str(ROOT / "runtime_c"),
                    str(ROOT / "tests" / "runtime_exports.c"), "-o", str(lib), "-lm"],
                   check=True, capture_output=True, text=True)
    lib = ctypes.CDLL(str(lib))
    for name in ("rt_butter2_design", "rt_rates", "rt_rk4_oscillator", "rt_solve"):
        getattr(lib, name).restype = ctypes.c_int
    lib.rt_butter2_design.argtypes = [D, D, P]
    lib.rt_rates.argtypes = [D, D, ctypes.c_int, P, P]
    lib.rt_rk4_oscillator.argtypes = [D, D, D, ctypes.c_int, P]
    lib.rt_solve.argtypes = [ctypes.c_int, P, P, P, P, D]
    lib.rt_back_and_forth.argtypes = [D, D, D, ctypes.c_int, P]
    return lib


def ptr(a):
    return a.ctypes.data_as(P)


@pytest.mark.parametrize("fc,fs", [(10.0, 200.0), (30.0, 200.0), (5.0, 1000.0)])
def test_butterworth_equals_scipy(rt, fc, fs):
    coefficients = np.zeros(5)
    assert rt.rt_butter2_design(fc, fs, ptr(coefficients)) == 0
    b, a = scipy.signal.butter(2, fc / (fs / 2))       # the same bilinear, pre-warped design
    assert np.allclose(coefficients[:3], b, rtol=1e-13, atol=0)
    assert np.allclose(coefficients[3:], a[1:], rtol=1e-13, atol=0)


def test_butterworth_refuses_a_cutoff_above_nyquist(rt):
    assert rt.rt_butter2_design(150.0, 200.0, ptr(np.zeros(5))) != 0


def test_filtered_rate_of_a_ramp_settles_on_its_slope(rt):
    fs, n = 200.0, 400
    x = 0.7 * np.arange(n) / fs
    rate = np.zeros(n)
    rt.rt_rates(20.0, fs, n, ptr(x), ptr(rate))
    assert rate[0] == 0.0 and abs(rate[-1] - 0.7) < 1e-12
    # and it is scipy's filter applied to the backward difference
    raw = np.concatenate([[0.0], np.diff(x) * fs])
    b, a = scipy.signal.butter(2, 20.0 / (fs / 2))
    assert np.allclose(rate, scipy.signal.lfilter(b, a, raw), rtol=0, atol=1e-12)


def test_rk4_converges_at_fourth_order(rt):
    """x'' = -w^2 x + u: x(T) = u/w^2 + (x0 - u/w^2) cos wT + v0/w sin wT."""
    w, u, T, x0, v0 = 3.0, 0.5, 2.0, 1.0, -0.4
    exact = u / w**2 + (x0 - u / w**2) * np.cos(w * T) + v0 / w * np.sin(w * T)
    errors = []
    for n in (20, 40, 80, 160, 320, 640):
        x = np.array([x0, v0])
        assert rt.rt_rk4_oscillator(w, u, T, n, ptr(x)) == 0
        errors.append(abs(x[0] - exact))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.9)                    # approaches 4 from above as h shrinks
    assert abs(orders[-1] - 4.0) < 0.1


def test_lu_solves_and_transposed_solves(rt):
    rng = np.random.default_rng(61)
    for n in (1, 2, 3, 7, 12):
        A = rng.standard_normal((n, n))
        b = rng.standard_normal(n)
        x, xt = np.zeros(n), np.zeros(n)
        LU = A.copy()
        assert rt.rt_solve(n, ptr(LU), ptr(b), ptr(x), ptr(xt), 1e-12) == 0
        assert np.allclose(x, np.linalg.solve(A, b), rtol=1e-10)
        assert np.allclose(xt, np.linalg.solve(A.T, b), rtol=1e-10)


def test_lu_reports_singular(rt):
    from flexarm.emit.api import RUNTIME_STATUS
    singular = next(c.value for c in RUNTIME_STATUS if c.name == "ERR_SINGULAR")   # flexarm_real.h
    A = np.array([[1.0, 2.0], [2.0, 4.0]])
    assert rt.rt_solve(2, ptr(A.copy()), ptr(np.ones(2)), ptr(np.zeros(2)), ptr(np.zeros(2)), 1e-8) == singular
    near = np.array([[1.0, 0.0], [0.0, 1e-9]])
    assert rt.rt_solve(2, ptr(near.copy()), ptr(np.ones(2)), ptr(np.zeros(2)), ptr(np.zeros(2)), 1e-6) == singular


def test_back_and_forth_schedule(rt):
    out = np.zeros(3)
    expected = {0.0: 0.0, 1.5: 0.5, 3.0: 1.0, 4.0: 1.0, 7.5: 0.5, 9.0: 0.0, 12.0: 0.0, 13.5: 0.5,
                100.0: 1.0}   # 3 moves of 3 s with 3 s rests: A -> B, B -> A, A -> B, then hold B
    for t, lam in expected.items():
        rt.rt_back_and_forth(t, 3.0, 3.0, 3, ptr(out))
        assert abs(out[0] - lam) < 1e-15, t


BANNED_CALL = re.compile(r"\b(malloc|calloc|realloc|free|printf|fprintf|puts|exit|abort)\s*\(")
FILE_SCOPE_STATIC_DATA = re.compile(r"^static\s+(?!inline|const)\w", re.M)


def test_runtime_has_no_allocation_io_or_global_state():
    for path in sorted((ROOT / "runtime_c").glob("*.h")):
        text = path.read_text()
        assert not BANNED_CALL.search(text), path.name
        assert not FILE_SCOPE_STATIC_DATA.search(text), path.name
