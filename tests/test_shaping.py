"""Input shaping (flexarm.shapers, flexarm.tuning.shaping, trajectory.shaper, the runtime's shaped
timing law):

* the shapers are the literature's: ZV's amplitudes 1/(1 + K), K/(1 + K) half a damped period
  apart (Singer and Seering 1990), ZVD's (1, 2K, K^2)/(1 + K)^2 over a period with zero
  vibration and zero slope at the design frequency, EI's residual equal to its tolerance there
  and at most it over a band about it (Singhose, Seering and Singer 1994); the residual of a
  convolution is the product of its factors', computed here by direct simulation of the mode;
* the emitted C applies a shaper step for step as the Python twin (1e-12), and refuses a shaper
  that is not one (amplitudes not summing to 1, times out of order, too many impulses);
* a shaped move ends the shaper's duration later, the timing law's convolution with the
  impulses, and the summary says so; a scenario's bad shaper is an error with its line;
* `tune --shaper ei` designs a shaper for the certified loop's ringing modes whose reported
  worst residual over each band holds at 20 times as many frequencies, and writes a scenario
  that runs.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from helpers import CControl, ROOT, compile_shared, generate, import_module, model_of
from flexarm.cli import main
from flexarm.controller import SHAPER_MAX, Trajectory, _shaped_back_and_forth
from flexarm.errors import SpecError
from flexarm.sim.cstructs import fill
from flexarm.sim.run import last_move_end, metrics, simulate
from flexarm.spec.scenario import load_scenario, load_scenario_text
from flexarm.shapers import MAX_IMPULSES, ShaperError, ei, shaper, zv, zvd
from flexarm.tuning.shaping import ModeBand, worst_residual

PAPER = ROOT / "robot_specs" / "canterbury_arm.yaml"
FIXED = ROOT / "robot_specs" / "scenarios" / "paper_fixed.yaml"


def simulated_residual(s, f, zeta):
    """The residual vibration of a unit step through the shaper on x'' + 2 zeta w x' + w^2 x =
    w^2 u, integrated (DOP853, 1e-11): the amplitude after the last impulse over the unshaped
    step's, from the state's energy norm."""
    w = 2 * math.pi * f

    def amplitude(amplitudes, times):
        def rhs(t, y):
            u = sum(a for a, ti in zip(amplitudes, times) if t >= ti)
            return [y[1], w * w * (u - y[0]) - 2 * zeta * w * y[1]]
        end = times[-1]
        y = solve_ivp(rhs, (0, end + 1e-12), [0.0, 0.0], method="DOP853", rtol=1e-11, atol=1e-13,
                      max_step=min(1 / (40 * f), max(end, 1e-3)), t_eval=[end + 1e-12]).y[:, -1]
        x, v = y[0] - 1.0, y[1]
        wd = w * math.sqrt(1 - zeta * zeta)
        return math.hypot(x, (v + zeta * w * x) / wd)

    return amplitude(s.amplitudes, s.times) / amplitude((1.0,), (0.0,))


def test_zv_and_zvd_are_the_literatures():
    f, zeta = 2.0, 0.05
    K = math.exp(-zeta * math.pi / math.sqrt(1 - zeta ** 2))
    half = 0.5 / (f * math.sqrt(1 - zeta ** 2))
    s = zv(f, zeta)
    np.testing.assert_allclose(s.amplitudes, [1 / (1 + K), K / (1 + K)], rtol=1e-14)
    np.testing.assert_allclose(s.times, [0, half], rtol=1e-14)
    d = zvd(f, zeta)
    np.testing.assert_allclose(d.amplitudes, np.array([1, 2 * K, K * K]) / (1 + K) ** 2, rtol=1e-14)
    np.testing.assert_allclose(d.times, [0, half, 2 * half], rtol=1e-14)
    for one in (s, d):
        assert one.residual(f, zeta) < 1e-14
        assert simulated_residual(one, f, zeta) < 1e-6
    # ZVD's slope at the design frequency is zero: its residual grows quadratically, ZV's linearly
    assert d.residual(1.02 * f, zeta) < 0.1 * s.residual(1.02 * f, zeta)


def test_ei_holds_its_tolerance_over_a_band():
    """Undamped, the residual is exactly the tolerance at the design frequency and zero at two
    frequencies on either side; between them it stays below the tolerance (the band)."""
    f, V = 3.0, 0.05
    s = ei(f, 0.0, V)
    assert s.residual(f) == pytest.approx(V, abs=1e-14)
    band = np.linspace(0.85 * f, 1.15 * f, 301)
    assert max(s.residual(x) for x in band) <= V + 1e-12
    assert min(s.residual(x) for x in band) < 1e-3           # the zeros on either side
    assert simulated_residual(s, f, 0.0) == pytest.approx(V, abs=1e-6)
    damped = ei(f, 0.03, V)
    assert simulated_residual(damped, 1.1 * f, 0.03) == pytest.approx(damped.residual(1.1 * f, 0.03), abs=1e-6)


def test_the_residual_of_a_convolution_is_the_product():
    a, b = ei(2.0, 0.01), zvd(7.0, 0.02)
    both = a.convolve(b)
    assert len(both.times) == 9 and math.fsum(both.amplitudes) == pytest.approx(1.0, abs=1e-15)
    for f in (1.7, 2.0, 5.0, 7.3):
        assert both.residual(f, 0.01) == pytest.approx(a.residual(f, 0.01) * b.residual(f, 0.01), rel=1e-9)
    assert simulated_residual(both, 2.2, 0.01) == pytest.approx(both.residual(2.2, 0.01), abs=1e-6)
    with pytest.raises(ShaperError, match="more than the runtime's 27"):
        shaper("ei", [1, 2, 3, 4])


def test_the_runtime_bounds_agree():
    assert SHAPER_MAX == MAX_IMPULSES
    text = (ROOT / "runtime_c" / "flexarm_trajectory.h").read_text()
    assert f"#define FLEXARM_SHAPER_MAX_IMPULSES {MAX_IMPULSES}" in text


def shaped_scenario(extra=""):
    text = FIXED.read_text()
    assert "  move_time: 3.0\n" in text
    return text.replace("  move_time: 3.0\n", "  move_time: 3.0\n  shaper: {kind: ei, frequencies_hz: "
                        "[4.4, 8.4], damping_ratios: [0.1, 0.02]" + extra + "}\n")


def test_c_applies_a_shaper_as_python_and_the_move_ends_later():
    model = model_of("canterbury_arm")
    scenario = load_scenario_text(shaped_scenario(), "shaped.yaml")
    c, py = simulate(model, scenario, "c", duration=4.0), simulate(model, scenario, "python", duration=4.0)
    for key in ("tau", "rho_d", "x"):
        np.testing.assert_allclose(c[key], py[key], rtol=0, atol=1e-12 * max(1.0, np.abs(py[key]).max()))
    s = c.setup.shaper
    assert len(s.times) == 9 and last_move_end(c.setup) == pytest.approx(3.0 + s.duration)
    # the desired motion is the timing law convolved with the impulses: at rest only after t_N
    plain = simulate(model, load_scenario(FIXED), "c", duration=4.0)
    moving = np.abs(np.diff(c["rho_d"], axis=0)).max(axis=1) > 0
    assert c.t[1:][moving].max() == pytest.approx(3.0 + s.duration, abs=c.setup.dt)
    assert np.abs(c["rho_d"][-1] - plain["rho_d"][-1]).max() < 1e-12
    assert metrics(c)["shaper"] == {"kind": "ei", "impulses": 9, "extra_move_time_s": s.duration}


def test_the_timing_law_is_the_convolution():
    s = zvd(2.0, 0.05)
    tr = Trajectory(3, 0, [0, 0, 0], [1, 0, 0], 1.0, 0.0, 1, s.amplitudes, s.times)
    for t in np.linspace(-0.1, 2.0, 23):
        expected = sum(a * (lambda r: 0 if r <= 0 else 1 if r >= 1 else r ** 3 * (10 - 15 * r + 6 * r * r))(t - ti)
                       for a, ti in zip(s.amplitudes, s.times))
        assert _shaped_back_and_forth(t, tr)[0] == pytest.approx(expected, abs=1e-15)


@pytest.fixture(scope="module")
def emitted(tmp_path_factory):
    """The paper's arm's emitted C controller and its Python twin (as tests/test_control.py)."""
    m = model_of("canterbury_arm")
    made = generate(m, tmp_path_factory.mktemp("shaped") / "canterbury_arm")
    lib = compile_shared(made.outdir, ["canterbury_arm_model.c", "canterbury_arm_control.c"],
                         "canterbury_arm_all")
    py = import_module(made.outdir / "canterbury_arm_control.py", "canterbury_arm_control_shaped")
    return CControl(lib, made.kernels), py


@pytest.mark.parametrize("amplitudes, times", [
    ((0.5, 0.4), (0.0, 0.1)),                 # do not sum to 1
    ((0.5, 0.5), (0.2, 0.1)),                 # out of order
    ((0.5, 0.5), (-0.1, 0.1)),                # before the start
    ((0.5, float("nan")), (0.0, 0.1)),
    ((1.0,) * 28, tuple(range(28))),          # more than the runtime holds
])
def test_a_shaper_that_is_not_one_is_refused_by_c_and_python(emitted, amplitudes, times):
    c, py = emitted
    start, end = [0.1, 0.2, 0.0], [0.2, 0.3, 0.0]
    n = len(amplitudes)
    tr = py.Trajectory(py.TRAJ_TASK_QUINTIC, start, end, 1.0, 0.0, 1)
    tr.shaper_impulses = n       # as a C caller may set it: the twin's arrays hold SHAPER_MAX
    tr.shaper_amplitude[:min(n, SHAPER_MAX)] = amplitudes[:SHAPER_MAX]
    tr.shaper_time[:min(n, SHAPER_MAX)] = times[:SHAPER_MAX]
    assert py.trajectory_point(tr, 0.5)[0] == py.ERR_BAD_PARAMETERS
    trc = fill(c.Trajectory(), kind=0, start=start, end=end, move_time=1.0, rest_time=0.0, moves=1,
               shaper_impulses=n, shaper_amplitude=list(amplitudes[:SHAPER_MAX]),
               shaper_time=list(times[:SHAPER_MAX]))
    assert c.trajectory_point(trc, 0.5)[0] == py.ERR_BAD_PARAMETERS
    # the same impulses made a shaper (normalised, in order, within the bound) pass both
    if n <= SHAPER_MAX and all(math.isfinite(v) for v in amplitudes):
        good = shaper("zv", [2.0])
        ok = py.Trajectory(py.TRAJ_TASK_QUINTIC, start, end, 1.0, 0.0, 1, good.amplitudes, good.times)
        status, d_py = py.trajectory_point(ok, 0.5)
        trc = fill(c.Trajectory(), kind=0, start=start, end=end, move_time=1.0, rest_time=0.0, moves=1,
                   shaper_impulses=2, shaper_amplitude=list(good.amplitudes), shaper_time=list(good.times))
        status_c, d_c = c.trajectory_point(trc, 0.5)
        assert status == status_c == 0
        np.testing.assert_allclose(list(d_c.rho), d_py.rho, rtol=0, atol=1e-15)


@pytest.mark.parametrize("extra, words", [
    (", tolerance: 0.9", "tolerance"),
])
def test_a_bad_shaper_in_a_scenario_names_its_line(extra, words):
    with pytest.raises(SpecError) as err:
        load_scenario_text(shaped_scenario(extra), "shaped.yaml")
    assert "shaped.yaml:" in str(err.value) and words in str(err.value)


@pytest.mark.parametrize("text, words", [
    ("{kind: ei}", "needs frequencies_hz"),
    ("{kind: zv, frequencies_hz: [2, 3], damping_ratios: [0.1]}", "2 frequencies but 1 damping ratios"),
    ("{kind: zv, frequencies_hz: [-2]}", "positive number of Hz"),
    ("{kind: none, frequencies_hz: [2]}", "kind is none"),
    ("{kind: ei, frequencies_hz: [1, 2, 3, 4]}", "more than the runtime's 27"),
])
def test_an_impossible_shaper_is_an_error_in_words(text, words):
    scenario = FIXED.read_text().replace("  move_time: 3.0\n", f"  move_time: 3.0\n  shaper: {text}\n")
    with pytest.raises(SpecError) as err:
        load_scenario_text(scenario, "s.yaml")
    message = str(err.value)
    assert words in message and "trajectory.shaper" in message and "s.yaml:" in message


def test_tune_designs_a_shaper_whose_reported_residuals_hold(tmp_path, capsys):
    out, js = tmp_path / "t.yaml", tmp_path / "t.json"
    assert main(["tune", str(PAPER), "--shaper", "ei", "-o", str(out), "--json", str(js)]) == 0
    assert "input shaper: ei at" in capsys.readouterr().out
    report = json.loads(js.read_text())["shaper"]
    assert report["kind"] == "ei" and report["bands"]
    s = shaper("ei", report["frequencies_hz"], report["damping_ratios"], report["tolerance"])
    assert report["duration_s"] == pytest.approx(s.duration)
    for band in report["bands"]:
        fine = max(s.residual(f, band["damping_ratio"])
                   for f in np.geomspace(band["low_hz"], band["high_hz"], 820))
        assert fine <= band["worst_residual"] * 1.01 + 1e-12
        assert worst_residual(s, ModeBand(band["low_hz"], band["high_hz"], band["damping_ratio"])) \
            == pytest.approx(band["worst_residual"])
    run = simulate(model_of("canterbury_arm"), load_scenario(out))
    m = metrics(run)
    assert m["verdict"] == "settled"
    assert m["shaper"]["extra_move_time_s"] == pytest.approx(s.duration)
    # the README's account of this design and its run (section "Gain synthesis")
    readme = " ".join((ROOT / "README.md").read_text().split())
    bands = report["bands"]
    assert "three bands: " + ", ".join(f"{b['low_hz']:.3g}-{b['high_hz']:.3g} Hz" for b in bands[:2]) \
        + f" and {bands[2]['low_hz']:.3g}-{bands[2]['high_hz']:.3g} Hz" in readme
    worst = max(b["worst_residual"] for b in bands)
    assert f"worst residual vibration is {100 * worst:.2g} % of the unshaped, and every move ends " \
           f"{s.duration:.2f} s later" in readme
    x, y, phi = m["residual_error_after_motion"][:3]
    assert f"to {1e3 * x:.1g}, {1e3 * y:.2g} mm, and in phi from" in readme
    assert f"to {1e3 * phi:.3g} mrad" in readme
