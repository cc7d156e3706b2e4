"""Figures of a run in the manner of the paper's figures 2-9 (matplotlib, PNG)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .run import Run, phases, pose_errors
from .setup import last_move_end

TASK = [("x", "m"), ("y", "m"), ("phi", "rad")]
SPATIAL_TASK = [("x", "m"), ("y", "m"), ("z", "m"), ("rx", "rad"), ("ry", "rad"), ("rz", "rad")]
PARAMETER_UNITS = {"m": "kg", "mx": "kg m", "my": "kg m", "mz": "kg m"}   # the rest are inertias
# points of one plotted line: a figure of a 6e6-sample run then draws in seconds, and a line of
# more points than a figure has pixels across shows nothing more
MAX_PLOT_POINTS = 20_000


def _parameter_unit(name) -> str:
    return PARAMETER_UNITS.get(name.split(".")[1], "kg m^2")


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _task_and_joint_grid(plt, nt, nj):
    """A top row for the nt controlled task coordinates, a bottom row for the joints; unused
    cells blank."""
    cols = max(nt, nj)
    fig, axes = plt.subplots(2, cols, figsize=(4 * cols, 6.5), squeeze=False)
    for k in range(nt, cols):
        axes[0, k].axis("off")
    for k in range(nj, cols):
        axes[1, k].axis("off")
    return fig, axes


def _mark_motion_end(ax, t_end):
    """A dotted line where the desired motion ends (the settling starts)."""
    ax.axvline(t_end, color="0.5", ls=":", lw=1.0, label="end of motion")


def _mark_events(ax, setup):
    """A dash-dot line at each payload event after the start (a grasp or a release)."""
    for k, event in enumerate(e for e in setup.events if e.step > 0):
        ax.axvline(event.step * setup.dt, color="tab:purple", ls="-.", lw=1.0,
                   label="payload event" if k == 0 else None)


def thinned(t, y, limit=None):
    """(t, y) of one line with at most `limit` (default MAX_PLOT_POINTS) points: all of them
    when they fit, else the smallest and the largest y of each run of consecutive samples, in
    time order (a vibration's envelope stays, where taking every k-th sample would alias it)."""
    limit = limit or MAX_PLOT_POINTS
    if len(y) <= limit:
        return t, y
    index = _envelope(y, math.ceil(len(y) / (limit // 2 - 1)))
    return t[index], y[index]


def _envelope(y, size) -> np.ndarray:
    """The indices of the smallest and the largest value of each run of `size` samples of y (the
    last run may be shorter), in order."""
    full = len(y) // size * size
    runs = y[:full].reshape(-1, size)
    starts = np.arange(0, full, size)[:, None]
    pairs = [starts + np.stack([runs.argmin(axis=1), runs.argmax(axis=1)], axis=1)]
    if full < len(y):
        tail = y[full:]
        pairs.append(np.array([[full + tail.argmin(), full + tail.argmax()]]))
    return np.sort(np.concatenate(pairs), axis=1).ravel()


def spread(n, limit=None) -> np.ndarray:
    """At most `limit` (default MAX_PLOT_POINTS) sample indices spread evenly over n samples,
    the first and the last among them: where a curve is computed per sample for the figure."""
    limit = limit or MAX_PLOT_POINTS
    if n <= limit:
        return np.arange(n)
    return np.unique(np.linspace(0, n - 1, limit).round().astype(int))


def _true_parameters(run, index):
    """The rigid parameters of the plant at the samples `index` (they change at the payload
    events)."""
    alpha = np.zeros((len(index), len(run.model.parameter_names)))
    for start, plant, _, _ in phases(run.setup):
        alpha[index >= start] = run.model.rigid_parameters(plant)
    return alpha


def _mark_verdict(ax, verdict, dt):
    """A dashed line at the verdict's sample, labelled with the verdict (none without a sample)."""
    if verdict.sample is None:
        return
    ax.axvline(verdict.sample * dt, color="tab:red", ls="--", lw=1.0,
               label=f"{verdict.kind} (sample {verdict.sample})")


def rigid_joint_motion(run: Run, index=None):
    """The joint motion (and rates) the corresponding rigid robot would need for the desired tip
    path, theta = F_r^-1(rho_d), by the emitted inverse kinematics warm-started along the run: at
    the samples `index` (default every one)."""
    from ..controller import coordinates_transform
    from .backends import python_modules
    from .run import rendered
    made = rendered(run.model)            # the code the run itself used (rendered once per model)
    ctl, _ = python_modules(made, made)
    p = ctl.ControlParams()
    num = run.model.numeric()
    theta = np.array(run.setup.theta0, dtype=float)
    angles, rates = [], []
    rows = list(ctl.TASK_ROWS)
    index = np.arange(len(run.t)) if index is None else index
    for rho_d, rhodot_d in zip(run["rho_d"][index], run["rhodot_d"][index]):
        pose = rho_d if run.model.planar else coordinates_transform(rho_d)
        status, sol = ctl.inverse_kinematics(p, pose, theta)
        theta = sol if status == 0 else theta
        J = num.jacobians(np.concatenate([theta, np.zeros(run.model.ne)]))[0][rows]
        angles.append(theta)
        rates.append(np.linalg.lstsq(J, rhodot_d[rows], rcond=None)[0])
    return np.array(angles), np.array(rates)


def write_plots(run: Run, directory) -> list:
    """Write the figures into `directory`; returns their paths."""
    plt = _pyplot()
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    t, m = run.t, run.model
    nj = m.nj
    x = run["x"]
    theta, thetadot = x[:, :nj], x[:, m.n:m.n + nj]
    some = spread(len(t))          # the samples of the curves computed for the figure alone
    rigid_theta, rigid_rate = rigid_joint_motion(run, some)
    mus = [mu for _, _, _, mu in phases(run.setup)]
    title = f"{m.name}, {run.scenario.name}, mu = " + " then ".join(
        f"{mu:g}" for k, mu in enumerate(mus) if k == 0 or mu != mus[k - 1])
    paths = []

    def save(fig, name):
        fig.suptitle(title)
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

    rows = list(m.task.rows)                 # only the task coordinates the arm controls
    task = TASK if m.planar else SPATIAL_TASK
    realistic = run.setup.realistic
    t_end = last_move_end(run.setup)
    verdict = run.verdict
    title += f" ({verdict.kind})"

    # Fig. 2: task-space tracking (top) and joint motion against the rigid joint motion (bottom)
    fig, axes = _task_and_joint_grid(plt, len(rows), nj)
    for k, i in enumerate(rows):
        name, unit = task[i]
        ax = axes[0, k]
        ax.plot(*thinned(t, run["rho"][:, i]), "-", label="actual")
        if realistic:        # what the controller saw: the strain-gauge reconstruction
            ax.plot(*thinned(t, run["rho_measured"][:, i]), "-", lw=0.8, alpha=0.8, label="measured")
        ax.plot(*thinned(t, run["rho_d"][:, i]), "--", label="desired")
        _mark_motion_end(ax, t_end)
        _mark_events(ax, run.setup)
        _mark_verdict(ax, verdict, run.setup.dt)
        ax.set(xlabel="time (s)", ylabel=f"{name} ({unit})", title=f"tip {name}")
        ax.legend(fontsize=8)
    for j in range(nj):
        ax = axes[1, j]
        ax.plot(*thinned(t, theta[:, j]), "-", label="actual")
        ax.plot(t[some], rigid_theta[:, j], "--", label="rigid (same tip path)")
        _mark_verdict(ax, verdict, run.setup.dt)
        ax.set(xlabel="time (s)", ylabel=f"theta_{j + 1} (rad)", title=f"joint {m.joint_names[j]}")
        ax.legend(fontsize=8)
    save(fig, "tracking.png")

    # Fig. 3 / 7: tracking errors
    fig, axes = plt.subplots(len(rows), 1, figsize=(8, 2.4 * len(rows) + 0.5), sharex=True,
                             squeeze=False)
    error = pose_errors(m, run["rho"], run["rho_d"])
    measured_error = pose_errors(m, run["rho_measured"], run["rho_d"]) if realistic else None
    for k, i in enumerate(rows):
        name, unit = task[i]
        ax = axes[k, 0]
        shown = "mm" if unit == "m" else "mrad"
        ax.plot(*thinned(t, 1e3 * error[:, i]), label="actual")
        if realistic:
            ax.plot(*thinned(t, 1e3 * measured_error[:, i]), lw=0.8, alpha=0.8, label="measured")
        ax.axhline(0.0, color="0.6", lw=0.8)
        _mark_motion_end(ax, t_end)
        _mark_events(ax, run.setup)
        _mark_verdict(ax, verdict, run.setup.dt)
        ax.set(ylabel=f"{name} error ({shown})")
        ax.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set(xlabel="time (s)")
    save(fig, "errors.png")

    # Fig. 4: rates, task and joint
    fig, axes = _task_and_joint_grid(plt, len(rows), nj)
    for k, i in enumerate(rows):
        name, unit = task[i]
        ax = axes[0, k]
        ax.plot(*thinned(t, run["rhodot"][:, i]), "-", label="actual")
        ax.plot(*thinned(t, run["rhodot_d"][:, i]), "--", label="desired")
        ax.set(xlabel="time (s)", ylabel=f"d{name}/dt ({unit}/s)")
        ax.legend(fontsize=8)
    for j in range(nj):
        ax = axes[1, j]
        ax.plot(*thinned(t, thetadot[:, j]), "-", label="actual")
        ax.plot(t[some], rigid_rate[:, j], "--", label="rigid")
        ax.set(xlabel="time (s)", ylabel=f"thetadot_{j + 1} (rad/s)")
        ax.legend(fontsize=8)
    save(fig, "rates.png")

    # Fig. 5: deflection at the outboard end of each flexible link, every family it has
    if m.spec.beams:
        fig, axes = plt.subplots(len(m.spec.beams), 1, figsize=(8, 2.6 * len(m.spec.beams)),
                                 sharex=True, squeeze=False)
        for b, beam in enumerate(m.spec.beams):
            ax = axes[b, 0]
            families = _tip_families(m, beam, x)
            for label, values, _ in families:
                ax.plot(*thinned(t, 1e3 * values), label=label)
            _mark_motion_end(ax, t_end)
            _mark_events(ax, run.setup)
            _mark_verdict(ax, verdict, run.setup.dt)
            units = sorted({unit for _, _, unit in families})
            ax.set(ylabel=f"{beam.name} tip ({', '.join(units)})")
            ax.legend(fontsize=8, loc="upper right")
        axes[-1, 0].set(xlabel="time (s)")
        save(fig, "deflections.png")

    if not m.planar:        # the tip's path in space, actual against desired
        fig = plt.figure(figsize=(7, 6))
        ax = fig.add_subplot(projection="3d")
        ax.plot(*run["rho_d"][some, :3].T, "--", label="desired")
        ax.plot(*run["rho"][some, :3].T, "-", lw=1.0, label="actual")
        ax.scatter(*run["rho"][0, :3], color="tab:green", label="start")
        ax.scatter(*run["rho"][-1, :3], color="tab:red", label="end")
        ax.set(xlabel="x (m)", ylabel="y (m)", zlabel="z (m)", title="tip path")
        ax.legend(fontsize=8)
        save(fig, "tip_path.png")

    # Fig. 9: feedforward against feedback torque
    fig, axes = plt.subplots(nj, 1, figsize=(8, 2.4 * nj), sharex=True, squeeze=False)
    for j in range(nj):
        ax = axes[j, 0]
        ax.plot(*thinned(t, run["tau_ff"][:, j]), label="feedforward")
        ax.plot(*thinned(t, run["tau_fb"][:, j]), label="feedback")
        ax.plot(*thinned(t, run["tau"][:, j]), ":", color="0.3", label="total")
        _mark_events(ax, run.setup)
        ax.set(ylabel=f"tau_{j + 1} (N m)")
        ax.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set(xlabel="time (s)")
    save(fig, "torques.png")

    if run.scenario.controller.mode == "adaptive":
        from .run import cycle_rms_position_error
        # Fig. 8: parameter estimates (dashed: the arm's values)
        adapted = [i for i, a in enumerate(run.setup.adapt) if a]
        true = _true_parameters(run, some)
        cols = 2
        rows = (len(adapted) + 1) // cols
        fig, axes = plt.subplots(rows, cols, figsize=(10, 2.0 * rows), sharex=True, squeeze=False)
        for k, i in enumerate(adapted):
            ax = axes[k // cols, k % cols]
            ax.plot(*thinned(t, run["alpha_hat"][:, i]), label="estimate")
            ax.plot(t[some], true[:, i], ls="--", color="0.5", label="the plant's")
            if k == 0:
                ax.legend(fontsize=8)
            ax.set(ylabel=f"{m.parameter_names[i]} ({_parameter_unit(m.parameter_names[i])})")
        for k in range(len(adapted), rows * cols):
            axes[k // cols, k % cols].axis("off")
        for ax in axes[-1]:
            ax.set(xlabel="time (s)")
        save(fig, "parameters.png")
        # the adaptive errors over the cycles
        rms = cycle_rms_position_error(run)
        fig, ax = plt.subplots(figsize=(7, 3.5))
        ax.bar(np.arange(1, len(rms) + 1), 1e3 * np.array(rms))
        ax.set(xlabel="move (with the rest after it)", ylabel="RMS position error (mm)")
        save(fig, "cycles.png")
    if run.setup.events:
        save(_phase_figure(plt, run), "phases.png")
    return paths


def _tip_families(model, beam, x) -> list:
    """(label, values, unit) of a beam's tip motion per deformation family: a planar beam's
    deflection v(L); a spatial one's v(L) (along y), w(L) (along z) and twist phi(L), each it has.
    Deflections in mm, the twist in mrad (values x 1e3)."""
    q = x[:, list(model.beam_coords[beam.name])]
    integrals = model.integrals[beam.name]
    if model.planar:
        return [("tip deflection v(L)", q @ integrals.psi_tip, "mm")]
    ny, nz, nt = integrals.ny, integrals.nz, integrals.nt
    out = [("v(L), along y", q[:, :ny] @ integrals.psi_y_tip, "mm")]
    if nz:
        out.append(("w(L), along z", q[:, ny:ny + nz] @ integrals.psi_z_tip, "mm"))
    if nt:
        out.append(("twist phi(L)", q[:, ny + nz:] @ integrals.chi_tip, "mrad"))
    return out


def _phase_figure(plt, run):
    """Per phase of a run with payload events: the RMS and the largest tip position error (mm),
    each bar labelled with the payload the plant carries and whether the controller knew it."""
    from .run import phase_metrics
    phases = phase_metrics(run)
    fig, ax = plt.subplots(figsize=(7.5, 3.8))
    k = np.arange(len(phases))
    rms = [1e3 * (p["rms_position_error_m"] or np.nan) for p in phases]
    peak = [1e3 * (p["max_position_error_m"] or np.nan) for p in phases]
    ax.bar(k - 0.2, rms, 0.4, label="RMS")
    ax.bar(k + 0.2, peak, 0.4, label="largest")
    labels = [f"{p['start_s']:g}-{p['end_s']:g} s\n"
              + (f"payload {p['payload_mass_kg']:g} kg" if p["payload_mass_kg"] is not None else "")
              + f"\n{'told' if p['controller_told'] else 'not told'}, mu {p['mu']:g}"
              for p in phases]
    ax.set_xticks(k, labels, fontsize=8)
    ax.set(ylabel="tip position error (mm)", title="tracking error per phase")
    ax.legend(fontsize=8)
    return fig
