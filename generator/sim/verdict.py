"""The verdict every simulated run ends with: what its numbers say about the closed loop, in one
of a few words, at a sample, with the reason.

* settled            the tracking error in the settling window (from the scenario's settle_time,
                     default 1 s, after the end of the last move to the end of the run) is within
                     the scenario's settle_tolerance on every controlled task row;
* not settled        it is above the tolerance there (the row and by how much);
* diverged           the arm's mechanical energy (or its state) grew without bound: reported at the
                     sample where the growth starts, not where it is detected; a run the controller
                     or the plant stopped (a status caused by the motion: GROWTH_STATUSES) after its
                     energy grew is diverged too, the status being the consequence;
* outside the model  a beam's tip deflection beyond TIP_DEFLECTION_LIMIT of its length (the
                     assumed-mode model is a small-deflection one), or the arm's fastest mode beyond
                     RK4's stability bound at the plant step (the numbers are not the model's);
* too short to judge the run ends before its settling window starts (not a failure: a short run
                     shows the start of a motion, it cannot show where the motion ends);
* stopped            a status other than 0 without growth (a singular start pose, bad parameters);
* interrupted        Ctrl-C.

The first that applies of: interrupted, the plant step past RK4's bound, diverged, a deflection
past the limit (a diverging arm bends its beams past any limit: the growth is the cause), stopped;
then, for a run that ended normally, too short to judge, settled or not settled.

Everything is computed here, from the log and the scenario, with the same numpy code whichever
backend ran: the two backends' logs agree to rounding, so their verdicts agree.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..model.analysis import rigid_pose, rotation_errors, task_segment
from ..status import CONTROL_STATUS
from .integrators import NAMES, STABILITY, STEPS_PER_PERIOD
from .resolution import step_resolution

SETTLED, NOT_SETTLED, DIVERGED, OUTSIDE = "settled", "not settled", "diverged", "outside the model"
TOO_SHORT, STOPPED, INTERRUPTED = "too short to judge", "stopped", "interrupted"
KINDS = (SETTLED, NOT_SETTLED, DIVERGED, OUTSIDE, TOO_SHORT, STOPPED, INTERRUPTED)
# the CLI's exit code per verdict (130 = 128 + SIGINT, as a shell reports a Ctrl-C)
EXIT_CODES = {SETTLED: 0, TOO_SHORT: 0, NOT_SETTLED: 1, DIVERGED: 1, OUTSIDE: 1, STOPPED: 1,
              INTERRUPTED: 130}

# settle_tolerance when the scenario gives none, per task row (x, y, phi): 1 mm in position, and
# in angle the 5 mrad that move a point 0.2 m from the end effector (a payload's size) by 1 mm;
# a spatial arm's (x, y, z, rx, ry, rz): 1 mm, and 2 mrad per component of the orientation error
# log(R R_d^T) (as the rows are checked: its norm may reach sqrt(3) x 2 mrad)
DEFAULT_SETTLE_TOLERANCE = (0.001, 0.001, 0.005)
DEFAULT_SPATIAL_SETTLE_TOLERANCE = (0.001, 0.001, 0.001, 0.002, 0.002, 0.002)
TIP_DEFLECTION_LIMIT = 0.10         # of the beam's length: the assumed-mode model is linear in u
# omega h of each integrator on an undamped mode (integrators.STABILITY): past its bound the
# integrated mode grows by the step alone, whatever the arm does (RK4: |R(i omega h)| <= 1 up to
# 2 sqrt(2) = 2.83); and the project's rule, integrators.STEPS_PER_PERIOD steps per period of
# the fastest mode (RK4 10: omega h <= 2 pi / 10; DOP853 2)
# the energy test (energy_scale): diverged past DIVERGED_RATIO x the run's scale; the growth
# starts at the last sample before that with the energy within GROWTH_RATIO x the scale
DIVERGED_RATIO, GROWTH_RATIO = 1000.0, 10.0
# the statuses a diverging arm ends with: those caused by where the arm moved to
GROWTH_STATUSES = frozenset(c.value for c in CONTROL_STATUS if c.from_motion)
FLOOR_RATE = 1e-3                   # m/s and rad/s: the floor of the scale, a 1 mm, 1 s nudge
ENERGY_CHUNK = 20000                # samples whose mass matrices are evaluated at once


@dataclass(frozen=True)
class Verdict:
    kind: str
    sample: int | None        # the sample the verdict is about (None: no sample)
    t: float | None           # its time (s)
    reason: str

    def line(self) -> str:
        """`kind at sample k (t = ... s): reason`."""
        where = "" if self.sample is None else f" at sample {self.sample} (t = {self.t:.3f} s)"
        return f"{self.kind}{where}: {self.reason}"

    @property
    def exit_code(self) -> int:
        return EXIT_CODES[self.kind]


# -- the scenario's tolerance ---------------------------------------------------------------

def settle_tolerance(scenario, model) -> np.ndarray:
    """Per controlled task row (model.task.rows), the tolerance of the settling window."""
    given = getattr(scenario, "settle_tolerance", ())
    if given:
        return np.array(given, dtype=float)
    default = DEFAULT_SETTLE_TOLERANCE if model.planar else DEFAULT_SPATIAL_SETTLE_TOLERANCE
    return np.array([default[i] for i in model.task.rows])


PLANAR_ROWS = (("x", "mm", 1e3), ("y", "mm", 1e3), ("phi", "mrad", 1e3))
SPATIAL_ROWS = (("x", "mm", 1e3), ("y", "mm", 1e3), ("z", "mm", 1e3), ("rx", "mrad", 1e3),
                ("ry", "mrad", 1e3), ("rz", "mrad", 1e3))


def task_units(planar: bool) -> tuple:
    """(name, unit shown, factor from SI) of every task coordinate."""
    return PLANAR_ROWS if planar else SPATIAL_ROWS


def position_rows(model) -> list:
    """The columns of a logged pose that are positions (m): (x, y), or a spatial arm's (x, y, z)."""
    return [0, 1] if model.planar else [0, 1, 2]


def angle_rows(model) -> list:
    """The columns of a logged pose that are angles (rad): phi, or the rotation vector's three."""
    return [2] if model.planar else [3, 4, 5]


def pose_errors(model, rho, rho_d) -> np.ndarray:
    """Per logged sample, the tracking error in the task coordinates: rho - rho_d, or a spatial
    arm's (p - p_d, log(R R_d^T)) (the orientation's error as a rotation vector, not the
    difference of two rotation vectors)."""
    if model.planar:
        return rho - rho_d
    out = np.array(rho - rho_d, dtype=float)
    if len(out):
        out[:, 3:] = rotation_errors(rho[:, 3:], rho_d[:, 3:])
    return out




# -- the plant step against the arm's modes --------------------------------------------------

def resolution_warning(model, scenario) -> str | None:
    """One line when the plant step resolves the fastest mode at the start pose with fewer than
    STEPS_PER_PERIOD steps a period; None when it does."""
    r = step_resolution(model, scenario.trajectory.start, scenario.sample_rate, scenario.substeps)
    method = scenario.integrator
    rule, bound, name = STEPS_PER_PERIOD[method], STABILITY[method], NAMES[method]
    if r is None or r["omega_h"] <= 2 * math.pi / rule:
        return None
    needed = math.ceil(rule * r["hz"] / scenario.sample_rate)
    beyond = (f"; past {name}'s stability bound (omega h = {r['omega_h']:.2f} > {bound:g}) "
              "the run's numbers are not the model's" if r["omega_h"] > bound else "")
    return (f"warning: the plant step ({_ms(r['h'])}, {scenario.sample_rate:g} Hz x "
            f"{scenario.substeps} {name} substeps) takes {r['steps_per_period']:.3g} steps per "
            f"period of the arm's fastest mode ({r['hz']:.4g} Hz, {r['which']}, at the start "
            f"pose), under the project's rule of {rule} for {name}: set substeps to {needed} or "
            f"more{beyond}")


def _ms(h):
    return f"{h * 1e3:.3g} ms" if h >= 1e-4 else f"{h * 1e6:.3g} us"


# -- energy ------------------------------------------------------------------------------------

def mechanical_energy(model, x) -> np.ndarray:
    """E_k = 1/2 qd^T M(q) qd + 1/2 q_e^T K_ee q_e of each state x_k = (q, qd) (rows of x). The
    gravity potential is left out: it is bounded by the arm's weight times its reach, so it
    cannot hide a growth without bound. NaN where a state is not finite."""
    n, nj = model.n, model.nj
    x = np.asarray(x, dtype=float)
    count = len(x)
    if not count:
        return np.zeros(0)
    finite = np.isfinite(x).all(axis=1)
    safe = np.where(finite[:, None], x[:, :2 * n], 0.0)
    q, qd = safe[:, :n], safe[:, n:]
    kinetic = np.empty(count)
    mass_matrix = model.sx.functions["mass_matrix"]
    for start in range(0, count, ENERGY_CHUNK):      # M of a chunk at once, in bounded memory
        stop = min(start + ENERGY_CHUNK, count)
        M = np.array(mass_matrix.map(stop - start)(q[start:stop].T)).reshape(n, stop - start, n)
        kinetic[start:stop] = 0.5 * np.einsum("ki,ikj,kj->k", qd[start:stop], M, qd[start:stop])
    qe = q[:, nj:]
    elastic = 0.5 * np.einsum("ki,ij,kj->k", qe, model.K[nj:, nj:], qe) if model.ne else 0.0
    energy = kinetic + elastic
    return np.where(finite & np.isfinite(energy), energy, np.nan)


def _task_inertia(num, model, theta, rows):
    """Lambda = (J M_tt^-1 J^T)^-1 of the rigid arm at theta, on the controlled rows; None at a
    singular pose."""
    q = np.concatenate([theta, np.zeros(model.ne)])
    M = num.mass_matrix(q)[:model.nj, :model.nj]
    J = num.jacobians(q)[0][rows]
    try:
        A = J @ np.linalg.solve(M, J.T)
        if np.linalg.cond(A) > 1e12:
            return None
        return np.linalg.inv(A)
    except np.linalg.LinAlgError:
        return None


def energy_scale(model, setup) -> tuple:
    """(scale in J, what it is in words): the largest kinetic energy the desired motion needs.

    The choice: 1/2 rhodot_d^T Lambda rhodot_d, Lambda = (J M_tt^-1 J^T)^-1 the rigid arm's
    task-space inertia on the controlled rows, along the rigid joint motion of the desired tip
    path (F_r^-1 of it, by Newton from the start pose). With J square this is 1/2 thetadot_d^T
    M_tt thetadot_d, what the joints must put into the arm to follow the path; with more joints
    than task rows it is the least any joint motion that gives the path needs, so the scale never
    exaggerates the motion. For a joint quintic, 1/2 thetadot_d^T M_tt thetadot_d along it. M is
    the plant's (the true arm, rotors and payload included). It is computed from the scenario
    alone, not from the run's states, so it is the same whichever backend ran and however early a
    run stopped; one move suffices (the moves go back and forth along the same path).

    The floor, for a motion too small to have a scale (a scenario holding its pose): the kinetic
    energy of moving the tip at FLOOR_RATE (1 mm/s and 1 mrad/s on the rows controlled: a 1 mm
    disturbance over 1 s) at the start pose."""
    num = model.numeric()
    rows = list(model.task.rows)
    nj = model.nj
    theta0 = np.asarray(setup.theta0, dtype=float)
    floor_inertia = _task_inertia(num, model, theta0, rows)
    nudge = np.full(len(rows), FLOOR_RATE)
    floor = 0.5 * nudge @ floor_inertia @ nudge if floor_inertia is not None else 0.0
    if not floor > 0:       # a singular start pose: the joints' own inertia at 1 mrad/s
        M = num.mass_matrix(np.concatenate([theta0, np.zeros(model.ne)]))[:nj, :nj]
        floor = 0.5 * FLOOR_RATE ** 2 * float(np.trace(M))
    T = setup.move_time
    r = np.linspace(0.0, 1.0, 201)
    lam = r ** 3 * (10 - 15 * r + 6 * r ** 2)                # the quintic (flexarm.controller)
    lamd = 30 * r ** 2 * (1 - r) ** 2 / T
    peak = 0.0
    if setup.trajectory_kind == 1:                           # joint quintic
        start = setup.trajectory_start[:nj]
        delta = setup.trajectory_end[:nj] - start
        for l, ld in zip(lam, lamd):
            q = np.concatenate([start + l * delta, np.zeros(model.ne)])
            thetadot = ld * delta
            peak = max(peak, float(0.5 * thetadot @ num.mass_matrix(q)[:nj, :nj] @ thetadot))
    else:                            # task quintic: rho_d along its segment (analysis.task_segment)
        nv = 3 if model.planar else 6         # the task coordinates
        point, delta = task_segment(setup.trajectory_start[:nv], setup.trajectory_end[:nv])
        theta = theta0.copy()
        for l, ld in zip(lam, lamd):
            theta = rigid_pose(num, point(l), theta, rows)
            if theta is None:          # a pose out of reach (the run stops there): go on from the
                theta = theta0.copy()  # start pose, the scale is an estimate
                continue
            inertia = _task_inertia(num, model, theta, rows)
            if inertia is not None:
                rate = ld * delta[rows]
                peak = max(peak, float(0.5 * rate @ inertia @ rate))
    scale = max(peak, floor) if math.isfinite(peak) else floor
    if not (scale > 0 and math.isfinite(scale)):   # no inertia to speak of: any energy is growth
        scale = 1e-12
    words = (f"the largest kinetic energy the desired motion needs, {scale:.3g} J" if peak >= floor
             else f"the floor of a 1 mm, 1 s nudge at the start pose, {scale:.3g} J (the desired "
             "motion needs less)")
    return float(scale), words


def divergence(model, setup, x, status) -> dict | None:
    """Where the energy (or the state) grows without bound, or None.

    Detected: at the first sample whose E exceeds DIVERGED_RATIO x energy_scale or whose state is
    not finite; or, for a run stopped with a GROWTH_STATUSES status, at the first sample above
    GROWTH_RATIO x the scale since E was last within the scale itself (the energy the motion
    needs): the stop is then the consequence of the growth.

    Where the growth starts (the verdict's sample): the last sample before the exceedance at
    which E was still within GROWTH_RATIO x the scale, the exceedance being E's first rise above
    GROWTH_RATIO x after it was last within the scale. (A growing oscillation trades its energy
    with the controller, so E dips on its way up; counting from its last calm sample keeps a dip
    below 10x late in the growth from being taken for its start.)"""
    energy = mechanical_energy(model, x)
    if not len(energy):
        return None
    scale, words = energy_scale(model, setup)
    ratio = energy / scale
    finite = np.isfinite(ratio)
    bad = ~finite | (ratio > DIVERGED_RATIO)
    if bad.any():
        detected = int(np.argmax(bad))
    elif status in GROWTH_STATUSES:
        calm = np.flatnonzero(ratio <= 1.0)
        last_calm = int(calm[-1]) if len(calm) else -1
        high = np.flatnonzero(ratio[last_calm + 1:] > GROWTH_RATIO)
        if not len(high):
            return None
        detected = last_calm + 1 + int(high[0])
    else:
        return None
    calm = np.flatnonzero(ratio[:detected] <= 1.0)
    last_calm = int(calm[-1]) if len(calm) else -1
    rise = np.flatnonzero(~finite[last_calm + 1:detected + 1]
                          | (ratio[last_calm + 1:detected + 1] > GROWTH_RATIO))
    exceeds = last_calm + 1 + int(rise[0])
    start = max(exceeds - 1, 0)
    return {"start": start, "detected": detected, "scale": scale, "scale_words": words,
            "energy": energy, "ratio": ratio}


def deflection_excess(model, x) -> dict | None:
    """The first sample at which a beam's tip deflection exceeds TIP_DEFLECTION_LIMIT of its
    length (the first beam to do so; its largest deflection over the run and where), or None."""
    from ..model.analysis import beam_tips
    x = np.asarray(x, dtype=float)
    first = None
    tips = beam_tips(model, x)
    for beam in model.spec.beams:
        u = tips[beam.name][0]
        over = ~(u <= TIP_DEFLECTION_LIMIT * beam.length)       # a NaN is over too
        if over.any():
            k = int(np.argmax(over))
            if first is None or k < first["sample"]:
                peak = int(np.nanargmax(u)) if np.isfinite(u).any() else k
                first = {"sample": k, "beam": beam.name, "deflection": float(u[k]),
                         "length": beam.length, "peak_sample": peak, "peak": float(u[peak])}
    return first


# -- the verdict --------------------------------------------------------------------------------

def judge(run) -> Verdict:
    """The verdict of a Run (flexarm.sim.run), interrupted or not."""
    with np.errstate(all="ignore"):       # a diverged run's numbers overflow: that is the point
        return _judge(run)


def _judge(run) -> Verdict:
    from ..status import run_status_text as status_text
    from .setup import last_move_end

    setup, model = run.setup, run.model
    plant = getattr(run, "plant_model", None) or model
    dt = setup.dt
    x = run["x"]
    n = len(x)

    def at(kind, k, reason):
        return Verdict(kind, None if k is None else int(k), None if k is None else k * dt, reason)

    def stop_words():
        return (f"the run stopped at sample {n} of {setup.n_steps}: {status_text(run.status)} "
                f"(status {run.status})")

    if run.interrupted:
        return at(INTERRUPTED, n, f"Ctrl-C stopped the run at sample {n} of {setup.n_steps}; "
                  "the figures cover the samples before it")
    steps = step_resolution(plant, setup.theta0, 1.0 / dt, setup.substeps)
    bound, name = STABILITY[setup.integrator], NAMES[setup.integrator]
    if steps is not None and steps["omega_h"] > bound:
        return at(OUTSIDE, 0, f"the arm's fastest mode ({steps['hz']:.4g} Hz, {steps['which']}, "
                  f"at the start pose) has omega h = {steps['omega_h']:.2f} with the plant step "
                  f"h = {_ms(steps['h'])}, beyond {name}'s stability bound ({bound:g}): the "
                  "numbers are the integrator's, not the model's; raise substeps"
                  + (f"; then {stop_words()}" if run.status != 0 else ""))
    grown = divergence(plant, setup, x, run.status)
    bent = deflection_excess(plant, x)
    # a diverging arm bends its beams past any limit: the growth is the cause, the verdict
    if grown is not None:
        k, d = grown["start"], grown["detected"]
        e, ratio = grown["energy"], grown["ratio"]
        if not np.isfinite(ratio[d]):
            found = f"the state is not finite at sample {d} (t = {d * dt:.3f} s)"
        elif ratio[d] > DIVERGED_RATIO:
            found = (f"it passes {DIVERGED_RATIO:g}x at sample {d} (t = {d * dt:.3f} s), "
                     f"{e[d]:.3g} J ({ratio[d]:.3g}x)")
        else:
            m = d + int(np.nanargmax(ratio[d:]))
            found = (f"it passes {GROWTH_RATIO:g}x at sample {d} (t = {d * dt:.3f} s) and "
                     f"reaches {e[m]:.3g} J ({ratio[m]:.3g}x) at sample {m} before the stop")
        reason = (f"the arm's mechanical energy grows from here, where it is {e[k]:.3g} J "
                  f"({ratio[k]:.3g}x the run's scale, {grown['scale_words']}): {found}")
        if bent is not None and bent["sample"] < k:
            b = bent["sample"]
            reason += (f"; beam {bent['beam']}'s tip deflection had passed "
                       f"{100 * TIP_DEFLECTION_LIMIT:.0f}% of its length at sample {b} "
                       f"(t = {b * dt:.3f} s), outside the small-deflection model from there")
        if run.status != 0:
            reason += f"; then {stop_words()}"
        return at(DIVERGED, k, reason)
    if bent is not None:
        k = bent["sample"]
        b = bent
        reason = (f"beam {b['beam']}'s tip deflection passes {100 * TIP_DEFLECTION_LIMIT:.0f}% of "
                  f"its length ({b['length']:g} m) here, {1e3 * b['deflection']:.1f} mm "
                  f"({100 * b['deflection'] / b['length']:.1f}%), and reaches "
                  f"{1e3 * b['peak']:.1f} mm ({100 * b['peak'] / b['length']:.0f}%) at sample "
                  f"{b['peak_sample']} (t = {b['peak_sample'] * dt:.3f} s): the assumed-mode "
                  "model is a small-deflection one, its numbers no longer the arm's")
        if run.status != 0:
            reason += f"; then {stop_words()}"
        return at(OUTSIDE, k, reason)
    if run.status != 0:
        return at(STOPPED, n, f"{status_text(run.status)} (status {run.status}) at sample {n} of "
                  f"{setup.n_steps}, with no growth of the arm's energy before it")
    end_of_moves = last_move_end(setup)
    settle = end_of_moves + run.scenario.settle_time
    t = run.t
    window = t >= settle
    if not window.any():
        ends = (f"the run ends at t = {n * dt:.3f} s" if n else
                f"the run logged no sample (its duration is under one control period, {dt:g} s)")
        return at(TOO_SHORT, None,
                  f"{ends}, before the settling window starts at t = {settle:.3f} s "
                  f"({run.scenario.settle_time:g} s after the last move ends at {end_of_moves:g} s): "
                  f"run it longer than {settle:g} s to judge whether it settles")
    rows = list(model.task.rows)
    tolerance = settle_tolerance(run.scenario, model)
    error = np.abs(pose_errors(model, run["rho"], run["rho_d"]))[:, rows]
    units = task_units(model.planar)

    def _row_units(row):
        return units[row]
    first = int(np.argmax(window))
    excess = np.nan_to_num(error[window] / tolerance, nan=np.inf)
    worst_k, worst_row = np.unravel_index(np.argmax(excess), excess.shape)
    if excess[worst_k, worst_row] > 1.0:
        k = first + int(worst_k)
        row = rows[worst_row]
        name, unit, f = _row_units(row)
        value, tol = error[k, worst_row], tolerance[worst_row]
        others = [f"{_row_units(r)[0]} {_row_units(r)[2] * error[window, i].max():.3g} of "
                  f"{_row_units(r)[2] * tolerance[i]:.3g} {_row_units(r)[1]}"
                  + (" (above too)" if excess[:, i].max() > 1.0 else "")
                  for i, r in enumerate(rows) if i != worst_row]
        return at(NOT_SETTLED, k,
                  f"the {name} error is {f * value:.3g} {unit} in the settling window "
                  f"(t >= {settle:.3f} s), {f * (value - tol):.3g} {unit} above its tolerance of "
                  f"{f * tol:.3g} {unit} ({value / tol:.3g}x)"
                  + (f"; the largest of the other rows: {', '.join(others)}" if others else ""))
    # settled: report the settling time, the first sample from which every row stays within
    outside = np.flatnonzero((error / tolerance > 1.0).any(axis=1))
    k = int(outside[-1] + 1) if len(outside) else 0
    largest = ", ".join(f"{_row_units(r)[0]} {_row_units(r)[2] * error[window, i].max():.3g} "
                        f"of {_row_units(r)[2] * tolerance[i]:.3g} {_row_units(r)[1]}"
                        for i, r in enumerate(rows))
    return at(SETTLED, k, f"the tracking error is within the tolerance on every controlled row "
              f"from here to the end; the largest in the settling window (t >= {settle:.3f} s): "
              f"{largest}")
