"""The edges of the numeric CLI values of sweep, identify and simulate: every value a probe found
to end in a traceback, a hang or a memory blow-up is now refused in words before the work starts
(exit 2), or reported in words (exit 1), and what is accepted cannot break what follows it (the
sweep's figure, identify's filter and least squares, simulate's figures of a long run).

1. sweep --seed outside 0 .. 2**32 - 1 (numpy's "expected non-negative integer").
2. sweep values whose consequences overflow (payload_scale=1e308: matplotlib's "arange: cannot
   compute length"): each dimension bounded (sim.sweep.DOMAINS, RUNTIME_DOMAINS), and the figure
   drawn for any finite value.
3. a grid of 100^4 points: counted and refused before it is expanded (MemoryError before).
4. identify on a log of step 1e-300 s (scipy's "Maximum allowed size exceeded"), of cells of
   1e308 (numpy's "SVD did not converge"), with a regressor beyond what the least squares can
   square, or whose least squares fails.
5. identify's memory: the log read as one float64 array, not a list of strings per row.
6. simulate of a run predicted beyond an hour: a warning with the figures first, and the run
   goes on; figures of a long run drawn from a bounded number of points per line.
"""
from __future__ import annotations

import tracemalloc

import matplotlib
import matplotlib.figure
import numpy as np
import pytest

import flexarm
from helpers import ROOT
from flexarm import identify as ident
from flexarm.cli import main
from flexarm.sim import plots
from flexarm.sim import run as sim_run
from flexarm.sim import sweep as sw

matplotlib.use("Agg")
PENDULUM = str(ROOT / "robot_specs" / "pendulum.yaml")
PLANAR_2R = str(ROOT / "robot_specs" / "planar_2r.yaml")
HEADER = "t,theta_shoulder,theta_elbow,thetadot_shoulder,thetadot_elbow,tau_shoulder,tau_elbow"


def pendulum_scenario(tmp_path, duration, sample_rate=200.0, name="pendulum.yaml"):
    """The smallest closed loop: the pendulum's one joint, a quintic of 0.4 rad in 1 s."""
    path = tmp_path / name
    path.write_text(f"""name: pendulum_edge
duration: {duration}
sample_rate: {sample_rate}
substeps: 1
trajectory: {{kind: joint_quintic, start: [0.1], end: [0.5], move_time: 1.0, rest_time: 0.5,
             moves: 2}}
controller: {{mode: fixed, Kp: [40.0], Kd: [4.0]}}
""")
    return str(path)


def run_cli(capsys, *argv):
    """main(argv): (exit code, stdout, stderr), never a traceback."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


@pytest.fixture
def no_work(monkeypatch):
    """Fails the test if the sweep loads the spec or runs a point."""
    def refuse(*args, **kwargs):
        raise AssertionError("the sweep started working before refusing its arguments")
    monkeypatch.setattr(flexarm, "load_spec", refuse)
    monkeypatch.setattr(flexarm, "derive", refuse)
    monkeypatch.setattr(sw, "run_point", refuse)


def sweep_args(tmp_path, *extra):
    return ["sweep", PENDULUM, "--scenario", pendulum_scenario(tmp_path, 1.5), *extra,
            "-o", tmp_path / "sweep"]


# --- 1. the seed -----------------------------------------------------------------------------

@pytest.mark.parametrize("seed", ["-1", "4294967296", str(-2 ** 70)])
def test_a_seed_outside_numpys_range_exits_2_before_any_work(tmp_path, capsys, no_work, seed):
    code, _, err = run_cli(capsys, *sweep_args(tmp_path, "--ranges", "mu=0.8:1", "--seed", seed))
    assert code == 2
    assert f"--seed {seed}: must be an integer between 0 and 4294967295" in err
    assert not (tmp_path / "sweep").exists()


def test_the_largest_seed_is_a_sample():
    points = sw.parse_ranges("mu=0.8:1", 3, 2 ** 32 - 1)
    assert len(points) == 3 and all(0.8 <= p["mu"] <= 1 for p in points)


# --- 2. values whose consequences overflow ---------------------------------------------------

@pytest.mark.parametrize("grid, words", [
    ("payload_scale=1e308", "payload_scale=1e308: payload_scale must be > 0 and <= 1000"),
    ("payload_scale=1,1001", "payload_scale=1001: payload_scale must be > 0 and <= 1000"),
    ("gain_scale=1e308", "gain_scale=1e308: gain_scale must be >= 0 and <= 1e6"),
    ("parameter_error=1e300", "parameter_error=1e300: parameter_error must be > -1 and <= 1000"),
    ("mu=-1e308", "mu=-1e308: mu must be in [-10, 10]"),
    ("mu=nan", "mu=nan: mu must be finite and in [-10, 10]"),
])
def test_a_value_beyond_its_dimensions_range_exits_2_before_any_work(tmp_path, capsys, no_work,
                                                                    grid, words):
    code, _, err = run_cli(capsys, *sweep_args(tmp_path, "--grid", grid))
    assert code == 2 and f"--grid: {words}" in err


def test_ranges_are_bounded_like_the_grid(tmp_path, capsys, no_work):
    code, _, err = run_cli(capsys, *sweep_args(tmp_path, "--ranges", "payload_scale=0.5:1e308"))
    assert code == 2 and "payload_scale must be > 0 and <= 1000" in err


def test_a_runtime_value_beyond_the_specs_bound_exits_2_before_any_point(tmp_path, capsys,
                                                                        monkeypatch):
    """Runtime values are checked against the spec's own bounds (spec.types: a mass <= 1e6 kg, an
    inertia in [0, 1e9]) once the spec is read, before the arm is derived or a point runs."""
    def refuse(*args, **kwargs):
        raise AssertionError("a point ran")
    monkeypatch.setattr(flexarm, "derive", refuse)
    monkeypatch.setattr(sw, "run_point", refuse)
    code, _, err = run_cli(capsys, *sweep_args(tmp_path, "--grid",
                                               "payload.mass=1e308;payload.inertia=-1"))
    assert code == 2
    assert "payload.mass=1e+308: payload.mass must be >= 0 and <= 1e+06" in err
    assert "payload.inertia=-1: payload.inertia must be in [0, 1e+09]" in err


def _row(completed=True, residual=1e-3, **values):
    row = sw.failed_row(None, {"mu": 0.92, **values}, None)
    row.update(completed=completed, residual_position_error=residual if completed else None)
    return row


@pytest.mark.parametrize("dimension, values", [
    ("payload_scale", (1e308, 1.0)),                  # past the domain: the figure still draws
    ("mu", (-1e308, 1e308)),                          # the span overflows a linear axis
    ("payload_scale", (5e-324, 1e3)),                 # the domain's ends: a log axis
    ("gain_scale", (0.0, 1e-300, 1e6)),
])
# matplotlib warns (no more) that the margins of an axis reaching 1e308 overflow: values the CLI
# refuses, drawn here all the same
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_the_sweep_figure_draws_for_any_finite_values(tmp_path, dimension, values):
    rows = [_row(**{dimension: v}) for v in values] + [_row(False, **{dimension: values[0]})]
    rows.append(_row(residual=1.7e308, **{dimension: values[-1]}))   # a residual near the largest
    assert sw.plot_sweep(rows, tmp_path, swept=[dimension]).stat().st_size > 1000


def test_a_heatmap_draws_for_extreme_cells(tmp_path):
    rows = [_row(residual=r, payload_scale=p, gain_scale=g)
            for p, g, r in ((1e-300, 0.0, 0.0), (1e-300, 1e6, 1.7e308), (1e3, 0.0, 1e-300))]
    rows.append(_row(False, payload_scale=1e3, gain_scale=1e6))
    assert sw.plot_sweep(rows, tmp_path, swept=["payload_scale", "gain_scale"]).is_file()


def test_wide_positive_values_get_a_log_axis_and_others_a_linear_one():
    assert sw._x_scale([1e-3, 1.0, 1e3]) == "log"
    assert sw._x_scale([0.0, 0.5, 1.0]) == "linear"
    assert sw._x_scale([-1e308, 1e308]) == "symlog"


# --- 3. the grid's size ----------------------------------------------------------------------

def test_a_grid_of_100_to_the_4_points_is_counted_and_refused_before_it_is_made(
        tmp_path, capsys, no_work):
    values = ",".join(f"{1 + k / 100:g}" for k in range(100))
    grid = ";".join(f"{name}={values}" for name in ("payload_scale", "gain_scale",
                                                     "parameter_error", "mu"))
    tracemalloc.start()
    try:
        code, _, err = run_cli(capsys, *sweep_args(tmp_path, "--grid", grid))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert code == 2
    assert ("100 payload_scale x 100 gain_scale x 100 parameter_error x 100 mu values make "
            "100000000 points: the limit is 100000") in err
    # the 1e8 points were never made: a list of them takes gigabytes; the refusal, the text
    assert peak < 50e6, peak


def test_a_grid_at_the_limit_is_expanded_and_one_past_it_refused():
    assert len(sw.parse_grid(f"mu={','.join(['0.5'] * 1000)};gain_scale="
                             f"{','.join(['1'] * 100)}")) == sw.MAX_POINTS
    with pytest.raises(flexarm.SpecError, match="100001 points"):
        sw.parse_grid("mu=" + ",".join(["0.5"] * (sw.MAX_POINTS + 1)))


def test_many_bad_values_are_reported_as_the_first_twenty_and_a_count():
    with pytest.raises(flexarm.SpecError) as info:
        sw.parse_grid("mu=" + ",".join(["x"] * 500))
    lines = str(info.value).splitlines()
    assert len(lines) == sw.MAX_PROBLEMS + 1 and lines[-1] == "... and 480 more"


# --- 4. identify's step, numbers and least squares --------------------------------------------

def write_log(path, rows):
    path.write_text("\n".join([HEADER, *rows]) + "\n")
    return path


def uniform_rows(n, dt=1e-3, cells="0.1,0.2,0,0,1,1"):
    return [f"{k * dt!r},{cells}" for k in range(n)]


def test_a_step_of_1e_300_s_exits_2_naming_the_step_and_the_range(tmp_path, capsys):
    log = write_log(tmp_path / "tiny.csv", uniform_rows(2000, dt=1e-300))
    code, _, err = run_cli(capsys, "identify", PLANAR_2R, log)
    assert code == 2
    assert "tiny.csv:3: t: a step of 1e-300 s" in err
    assert "a step between 1e-06 s and 10 s" in err


def test_a_step_of_100_s_exits_2(tmp_path, capsys):
    log = write_log(tmp_path / "slow.csv", uniform_rows(2000, dt=100.0))
    code, _, err = run_cli(capsys, "identify", PLANAR_2R, log)
    assert code == 2 and "t: a step of 100 s (0.01 Hz)" in err


def test_cells_of_1e308_exit_2_naming_file_line_and_column(tmp_path, capsys):
    log = write_log(tmp_path / "big.csv", [",".join(["1e308"] * 7)] * 2000)
    code, _, err = run_cli(capsys, "identify", PLANAR_2R, log)
    assert code == 2
    assert "big.csv:2: t: 1e308 is beyond 1e+150 in magnitude" in err
    assert "big.csv:2: tau_elbow: 1e308 is beyond" in err
    assert f"... and {2000 * 7 - ident.MAX_PROBLEMS} more" in err


def test_a_regressor_beyond_the_least_squares_exits_2_naming_the_line_and_joint(tmp_path,
                                                                               capsys):
    """Rates of 1e60 rad/s are cells the log may hold (their square is finite), but the regressor
    squares them (centripetal terms): 1e120, which the least squares would square again."""
    log = write_log(tmp_path / "fast.csv", uniform_rows(2000, cells="0.1,0.2,1e60,1e60,1,1"))
    code, _, err = run_cli(capsys, "identify", PLANAR_2R, log)
    assert code == 2
    assert "fast.csv:27: the regressor row of joint shoulder reaches" in err
    assert "over the filter's lines 2 to 52, beyond 1e+100" in err


def test_a_failing_least_squares_exits_1_with_the_condition_number(tmp_path, capsys,
                                                                   monkeypatch):
    """numpy's LinAlgError (an SVD that does not converge) from the solve is a failure in
    words (exit 1) with the regressor's condition number, not a traceback."""
    def diverging(*args, **kwargs):
        raise np.linalg.LinAlgError("SVD did not converge")
    monkeypatch.setattr(ident, "solve", diverging)
    log = write_log(tmp_path / "log.csv", uniform_rows(2000))
    code, _, err = run_cli(capsys, "identify", PLANAR_2R, log)
    assert code == 1
    assert "log.csv: the least squares of the runtime values failed (SVD did not converge)" in err
    assert "the regressor's condition number is" in err


def test_the_condition_number_in_words():
    X = np.array([[1.0, 0.0], [0.0, 1e-3], [0.0, 0.0]])
    assert ident._condition_words(X).startswith("1 (")       # columns scaled to unit norm
    X[1, 0] = 1.0
    assert ident._condition_words(X).split()[0] != "unknown"


def test_a_window_beyond_the_filters_largest_is_an_argument_error():
    with pytest.raises(ident.ArgumentError) as info:
        ident.design_filter(1e-6, 0.2)
    assert info.value.option == "window"
    assert "0.2 s is 2e+05 samples at a step of 1e-06 s: the filter takes at most 100001" \
        in str(info.value)
    assert ident.design_filter(1e-6, 0.1).window == ident.MAX_WINDOW


@pytest.mark.parametrize("window, words", [
    ("1e-300", "--window: 1e-300 s is 1e-297 samples at 1000 Hz"),
    ("1e308", "--window: 1e+308 s is inf samples, longer than the log's 2000"),
    ("inf", "--window: need a length in seconds > 0, got inf"),
    ("-1", "--window: need a length in seconds > 0, got -1.0"),
])
def test_window_values_at_the_edges_exit_2(tmp_path, capsys, window, words):
    log = write_log(tmp_path / "log.csv", uniform_rows(2000))
    code, _, err = run_cli(capsys, "identify", PLANAR_2R, log, f"--window={window}")
    assert code == 2 and words in err


# --- 5. identify's memory ---------------------------------------------------------------------

def test_reading_a_log_holds_about_its_numbers(tmp_path):
    """A 9 MB log of 60,000 rows (3.4 MB of numbers): the peak of read_log is within 2.5 times
    the numbers: the log's float64 array (1x), a line number per row (1/7 of it) and the uniform
    check's differences of the time column (a few columns' worth), where reading every row as a
    list of strings first took about 20 times (a 50 MB log: 388 MB)."""
    n = 60_000
    rng = np.random.default_rng(0)
    data = np.column_stack([np.arange(n) * 1e-3, rng.standard_normal((n, 6))])
    path = tmp_path / "log.csv"
    np.savetxt(path, data, delimiter=",", header=HEADER, comments="", fmt="%.17g")
    numeric = n * 7 * 8
    tracemalloc.start()
    try:
        log = ident.read_log(path, ["shoulder", "elbow"])
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert len(log.t) == n and log.lines[0] == 2 and log.lines[-1] == n + 1
    np.testing.assert_array_equal(log.tau[:, 1], data[:, 6])
    assert peak < 2.5 * numeric, (peak, numeric)


def test_a_log_that_grows_between_the_two_passes_is_refused(tmp_path, monkeypatch):
    path = write_log(tmp_path / "log.csv", uniform_rows(20))
    real = ident._samples

    def grow_then_read(*args):
        with open(path, "a") as f:
            f.write("0.02,0.1,0.2,0,0,1,1\n")
        return real(*args)
    monkeypatch.setattr(ident, "_samples", grow_then_read)
    with pytest.raises(flexarm.SpecError, match="log.csv:22: the log grew while it was read"):
        ident.read_log(path, ["shoulder", "elbow"])


# --- 6. a long simulation, and its figures -----------------------------------------------------

def test_a_run_predicted_beyond_the_hour_says_so_first_and_goes_on(tmp_path, capsys,
                                                                    monkeypatch):
    """The 30,000 s scenario on the Python backend (6e6 steps): the warm-up measures the
    backend's rate on this arm and the warning comes before the run, which then starts (here
    stopped at its first step, as by a Ctrl-C). The hour is lowered to a minute so that the test
    does not depend on this machine's speed (the pendulum's run takes about 45 minutes to 1.5
    hours here)."""
    monkeypatch.setattr(sim_run, "LONG_RUN_S", 60.0)
    started = []
    real = sim_run.run_python

    def run_python(controller, plant, setup, x0, timer=None):
        if setup.n_steps > 10_000:                 # the run itself, not its warm-up
            started.append(setup.n_steps)
            raise KeyboardInterrupt
        return real(controller, plant, setup, x0, timer)
    monkeypatch.setattr(sim_run, "run_python", run_python)
    code, _, err = run_cli(capsys, "simulate", PENDULUM, "--scenario",
                           pendulum_scenario(tmp_path, 30000.0), "--backend", "python")
    assert code == 130 and started == [6_000_000]
    assert "flexarm: warning: this run will take about" in err
    assert "with the python backend: 6e6 plant RK4 steps (6000000 samples x 1 substeps)" in err
    assert "measured on 167 steps of this arm" in err
    assert "--backend c, or a shorter --duration, would be faster" in err


def test_a_short_run_is_not_predicted(tmp_path, capsys, monkeypatch):
    """A run the generic step cost puts under a minute runs without a warm-up: one simulate."""
    calls = []
    real = sim_run.simulate
    monkeypatch.setattr(sim_run, "simulate", lambda *a, **k: calls.append(1) or real(*a, **k))
    code, _, err = run_cli(capsys, "simulate", PENDULUM, "--scenario",
                           pendulum_scenario(tmp_path, 0.2))
    assert code == 0 and calls == [1] and "warning: this run will take" not in err


def test_a_refused_run_is_not_predicted_but_refused(tmp_path, capsys):
    """Beyond the Python backend's step bound (2e7 RK4 steps) the run is refused as before."""
    code, _, err = run_cli(capsys, "simulate", PENDULUM, "--scenario",
                           pendulum_scenario(tmp_path, 25000.0, sample_rate=1000.0),
                           "--backend", "python")
    assert code == 2 and "the log would take" in err and "warning: this run" not in err


def test_the_envelope_keeps_the_peaks_in_a_bounded_number_of_points():
    t = np.arange(1_000_003) * 1e-3
    y = np.sin(t)
    y[777_777], y[123_457] = 5.0, -7.0                # one sample spikes
    ts, ys = plots.thinned(t, y, limit=2000)
    assert len(ys) <= 2000 and ys.max() == 5.0 and ys.min() == -7.0
    assert np.all(np.diff(ts) >= 0) and ts[0] == 0.0 and ts[-1] <= t[-1]
    short = np.arange(10.0)
    assert plots.thinned(short, short)[1] is short
    assert list(plots.spread(5, limit=3)) == [0, 2, 4]


def test_the_figures_of_a_long_run_draw_a_bounded_number_of_points(tmp_path, monkeypatch):
    """With MAX_PLOT_POINTS lowered to 300, a 2,000-sample run's figures draw no line of more
    than 300 points, and the rigid robot's motion (an inverse kinematics a sample) is computed
    at 300 samples: what makes a 6e6-sample run's figures take seconds (about 5 s here, where
    they took about 12 s per 1e5 samples)."""
    from flexarm import derive, load_spec
    from flexarm.spec.scenario import load_scenario
    monkeypatch.setattr(plots, "MAX_PLOT_POINTS", 300)
    saved = []
    real_save = matplotlib.figure.Figure.savefig

    def keep(fig, path, *args, **kwargs):
        saved.append(fig)
        return real_save(fig, path, *args, **kwargs)
    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    run = sim_run.simulate(derive(load_spec(PENDULUM)), load_scenario(
        pendulum_scenario(tmp_path, 10.0)), "c")
    assert len(run.t) == 2000
    calls = []
    real_rigid = plots.rigid_joint_motion
    monkeypatch.setattr(plots, "rigid_joint_motion",
                        lambda run, index=None: calls.append(len(index)) or real_rigid(run, index))
    paths = plots.write_plots(run, tmp_path / "plots")
    assert {p.name for p in paths} >= {"tracking.png", "errors.png", "torques.png"}
    lengths = [len(line.get_xdata()) for fig in saved for ax in fig.axes for line in ax.get_lines()]
    assert max(lengths) <= 300 and calls == [300]
