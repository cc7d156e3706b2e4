"""The figures read right: the sweep figure is one panel per swept dimension (a heatmap for a
two-dimensional grid, scatter for Monte Carlo samples, failed points marked), and a run's
figures show only the task rows the arm controls, mark the end of the motion, and under
realistic sensing show the measured tip beside the true one. Each figure is inspected as
matplotlib drew it (its axes, lines, images and labels), and was looked at while writing this."""
from __future__ import annotations

import matplotlib
import matplotlib.figure
import pytest

from helpers import ROOT, model_of
from flexarm.sim import sweep as sw
from flexarm.sim.plots import write_plots
from flexarm.sim.run import simulate
from flexarm.spec.scenario import load_scenario_text

matplotlib.use("Agg")
FIXED = ROOT / "robot_specs" / "scenarios" / "paper_fixed.yaml"


@pytest.fixture
def figures(monkeypatch):
    """Every figure saved, by file name, kept open for inspection."""
    saved = {}
    real = matplotlib.figure.Figure.savefig

    def keep(fig, path, *args, **kwargs):
        saved[str(path).rsplit("/", 1)[-1]] = fig
        return real(fig, path, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", keep)
    return saved


def _row(mu, payload=1.0, gain=1.0, ok=True):
    return {"mu": mu, "payload_scale": payload, "parameter_error": 0.0, "gain_scale": gain,
            "completed": ok, "residual_position_error": 1e-3 * (1 + mu) / payload if ok else None}


def _data_axes(fig):
    return [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]


def test_a_one_dimensional_grid_is_one_line(tmp_path, figures):
    sw.plot_sweep([_row(m) for m in (0, 0.5, 0.92, 1)], tmp_path, swept=["mu"])
    (ax,) = _data_axes(figures["sweep.png"])
    (line,) = ax.get_lines()
    assert line.get_linestyle() == "-" and list(line.get_xdata()) == [0, 0.5, 0.92, 1]
    assert ax.get_xlabel() == "mu"


def test_a_two_dimensional_grid_is_a_heatmap_with_failures_marked(tmp_path, figures):
    rows = [_row(m, p, ok=(m, p) != (1.0, 10.0)) for m in (0, 0.5, 1.0) for p in (1.0, 10.0)]
    sw.plot_sweep(rows, tmp_path, swept=["mu", "payload_scale"])
    fig = figures["sweep.png"]
    ax = _data_axes(fig)[0]
    assert len(ax.get_images()) == 1 and ax.get_images()[0].get_array().shape == (2, 3)
    assert [t.get_text() for t in ax.texts].count("x") == 1
    assert "did not complete" in fig._suptitle.get_text()


def test_gain_points_on_a_grid_do_not_zigzag_along_mu(tmp_path, figures):
    """Three or more dimensions (or gain scale beside mu and payload) are scatter panels, one per
    dimension: no line joins points that differ in another dimension."""
    rows = [_row(m, p, g) for m in (0, 0.92) for p in (1.0, 2.0) for g in (0.5, 1.0, 2.0)]
    sw.plot_sweep(rows, tmp_path, swept=["mu", "payload_scale", "gain_scale"])
    axes = _data_axes(figures["sweep.png"])
    assert [ax.get_xlabel() for ax in axes] == [sw.LABELS[d] for d in ("mu", "payload_scale", "gain_scale")]
    assert all(line.get_linestyle() == "None" for ax in axes for line in ax.get_lines())


def test_monte_carlo_samples_are_scatter_with_no_legend_entry_per_sample(tmp_path, figures):
    rows = [_row(0.8 + 0.01 * k, 0.5 + 0.1 * k) for k in range(15)] + [_row(0.9, 1.0, ok=False)]
    sw.plot_sweep(rows, tmp_path, swept=["mu", "payload_scale"], monte_carlo=True)
    axes = _data_axes(figures["sweep.png"])
    assert len(axes) == 2 and all(ax.get_legend() is None for ax in axes)
    for ax in axes:
        markers = [line for line in ax.get_lines() if line.get_linestyle() == "None"]
        assert len(markers) == 2 and any(line.get_color() == "red" for line in markers)


def _short_run(name, joints, sensing="ideal"):
    text = FIXED.read_text()
    start = ", ".join(["0.3"] + ["0.8"] * (joints - 1))
    end = ", ".join(["0.5"] + ["1.0"] * (joints - 1))
    text = text.replace("start: [-pi/8, pi/4, 0]", f"start: [{start}]").replace(
        "end: [pi/8, 7*pi/16, pi/3]", f"end: [{end}]")
    if joints < 3:
        text = text.replace("Kp: [420.0, 560.0, 16.8]", "Kp: [420.0, 560.0]").replace(
            "Kd: [12.0, 16.0, 0.48]", "Kd: [12.0, 16.0]")
    text = text.replace("sensing: {model: ideal}", f"sensing: {{model: {sensing}}}")
    return simulate(model_of(name), load_scenario_text(text, "short.yaml"), "c", duration=0.4)


def test_an_arm_without_phi_shows_only_x_and_y_and_the_end_of_the_motion(tmp_path, figures):
    run = _short_run("planar_2r", 2)
    assert len(run.t) > 2
    write_plots(run, tmp_path)
    tracking = figures["tracking.png"]
    titles = [ax.get_title() for ax in tracking.axes if ax.get_title()]
    assert "tip x" in titles and "tip y" in titles and "tip phi" not in titles
    errors = figures["errors.png"]
    assert [ax.get_ylabel() for ax in errors.axes] == ["x error (mm)", "y error (mm)"]
    for ax in errors.axes:
        assert "end of motion" in [line.get_label() for line in ax.get_lines()]


def test_realistic_sensing_shows_the_measured_tip_beside_the_true_one(tmp_path, figures):
    run = _short_run("canterbury_arm", 3, sensing="realistic")
    write_plots(run, tmp_path)
    for name in ("tracking.png", "errors.png"):
        labels = {line.get_label() for ax in figures[name].axes for line in ax.get_lines()}
        assert {"actual", "measured"} <= labels, name


def test_the_crossover_figure_and_table_are_the_measurements(tmp_path, figures):
    """The README's crossover (docs/figures/crossover.png and its table) is drawn from
    bench/crossover.json, as bench/crossover.py wrote them: two log-log panels (planar, spatial),
    per modes-per-family one solid line (the recursion) and one dashed (the mass matrix) through
    the measured times; the README's table is readme_table() of the same file."""
    import json
    import sys
    sys.path.insert(0, str(ROOT / "bench"))
    import crossover

    results = json.loads(crossover.RESULTS.read_text())
    assert crossover.FIGURE.exists()
    crossover.plot_crossover(results, tmp_path / "crossover.png")
    axes = _data_axes(figures["crossover.png"])
    assert [ax.get_title().split()[0] for ax in axes] == ["planar", "spatial"]
    assert all(ax.get_xscale() == ax.get_yscale() == "log" for ax in axes)
    for ax, kind in zip(axes, ("planar", "spatial")):
        lines = {line.get_label(): line for line in ax.get_lines()}
        for modes in sorted({r["modes"] for r in results["rows"] if r["kind"] == kind}):
            rows = sorted((r for r in results["rows"] if r["kind"] == kind and r["modes"] == modes),
                          key=lambda r: r["n"])
            word = "modes" if modes > 1 else "mode"
            for route, style in (("articulated", "-"), ("mass_matrix", "--")):
                line = lines[f"{modes} {word}: {route.replace('_', ' ')}"]
                assert line.get_linestyle() == style
                assert list(line.get_xdata()) == [r["n"] for r in rows]
                assert list(line.get_ydata()) == [r["ns"][route] / 1000 for r in rows]
    assert crossover.readme_table(results) in (ROOT / "README.md").read_text()
