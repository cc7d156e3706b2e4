"""`flexarm identify`: an arm's runtime mass properties and its base parameters by least squares
on the emitted rigid-robot regressor, from a log of joint angles, rates and torques
(docs/commands/identify.md).

The model is the rigid robot's, Y(theta, thetadot, thetaddot) alpha = tau, linear in
alpha = alpha_fixed + A p (Model.rigid_parameter_map), so the runtime values p that enter it (the
mass properties; stiffness and damping do not) solve tau - Y (alpha_fixed + A_held p_held) =
(Y A_est) p_est, the values not estimated held at the spec's, and the base parameters solve
tau = Y[:, columns] beta. Y is the emitted Python model's `rigid_regressor`: what is identified
is the model the emitted code computes.

Filtering. The acceleration is the Savitzky-Golay derivative (cubic, W samples, centred) of the
logged rates. Every other signal goes through the filter that derivative applies to the
acceleration ("parallel filtering"): thetadot_k is a sum of held torques' effects, so for a
log whose torque is held between samples (a zero-order hold, what a digital controller applies
and logs) the derivative kernel c acts on the torques as G_r = dt * sum_{m > r} c_m, r = -h ..
h-1: a smooth, symmetric kernel centred half a sample before k, where the held torques that
make the rates at t_k are centred. Filtering tau by G makes the torque's filter exactly the
acceleration's (for any torque, not only smooth ones) and removes the half-sample lag of the
hold. Angles and rates (sampled at t_k) take G's trapezoidal form, centred on k, as does a
torque sampled at the instants (`torque="sampled"`). The plain derivative-0 Savitzky-Golay
smoother would not do: its response differs from the derivative's, and with the hold's
half-sample lag that biases the fit by far more than the noise (tests/test_identify.py).

Rows. Only every W-th sample is used, the centres of non-overlapping windows: the filtered
noise of two rows then comes from disjoint samples, independent for white noise, which is what
the least-squares statistics below assume (consecutive filtered samples are strongly
correlated, and using them all would make the intervals several times too narrow).

Statistics: least squares on the columns scaled to unit norm, each joint's rows weighted by
1 / sigma_j, its noise level from an ordinary least-squares pass (solve); sigma^2 = RSS / (N - k),
covariance sigma^2 (W^T W)^-1, Student-t intervals at the confidence asked. Noise in the rates
enters the regressor itself (the acceleration), which these statistics do not model: the
intervals then err on the wide side (tests/test_identify.py states the coverage). Refusal: the data
does not excite a value when the scaled regressor is rank-deficient (the values in its null
space named), or when a value's half-width exceeds its scale: the norm of the spec's values of
that value (or base parameter), at least FLOOR_FRACTION of the arm's own mass M, first moment
M L or inertia M L^2 (M the total mass, L the sum of the body lengths and the end-effector
offset): the data then cannot tell the value from zero, or from twice the spec's. Before any of
this, values that no motion can separate are refused (_check_separable).

Bounds, so that no log ends in an overflow: every cell within MAX_MAGNITUDE, a step within
[MIN_STEP, MAX_STEP], a filter of at most MAX_WINDOW samples, each regressor entry and filtered
torque within MAX_REGRESSOR (each a SpecError naming the file, line and column); a least squares
that still fails is a FlexarmError (exit 1) giving the regressor's condition number.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass

import numpy as np

from .errors import FlexarmError, SpecError, capped
from .spec.runtime import runtime_slices

DEFAULT_WINDOW_S = 0.05     # s: passes motion below about 1.25 / window = 25 Hz
MIN_WINDOW = 7              # samples: a cubic fit with some smoothing left
POLYORDER = 3
TIME_TOLERANCE = 0.01       # of the sample period: the jitter a uniform log may have
MIN_DOF = 10                # equations beyond the unknowns: a Student-t with some support
FLOOR_FRACTION = 0.01       # of the arm's mass, first moment, inertia: the smallest scale
MAX_PROBLEMS = 20           # cells reported at once
MAX_MAGNITUDE = 1e150       # of a log's cell: its square, which the least squares forms, is finite
MAX_REGRESSOR = 1e100       # of a regressor entry or filtered torque: times the spec's parameters
                            # (masses up to 1e6, inertias up to 1e9) and squared, still finite
MIN_STEP, MAX_STEP = 1e-6, 10.0   # s: a 1 MHz to a 0.1 Hz log; beyond, t is not in seconds
MAX_WINDOW = 100_001        # samples of the filter: 0.1 s at 1 MHz; a longer one is a typo of
                            # --window or of the step (and its weights are an O(window) build)
TORQUE_TIMINGS = ("held", "sampled")
DIMENSION_UNITS = {"mass": "kg", "first_moment": "kg m", "inertia": "kg m^2"}


class NotExcited(SpecError):
    """The log does not excite the values to be identified (exit 2 with the reasons)."""


class ArgumentError(ValueError):
    """A bad argument of identify(); `option` names it (the CLI's --OPTION), None when it is the
    defaults' (every runtime value of the rigid model) that do not work."""

    def __init__(self, option: str, message: str):
        self.option = option
        super().__init__(message)


# -- the log -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Log:
    """A log's samples (N rows), each signal N x nj (views of one array of the log's numbers),
    and the file line of each row."""
    source: str
    t: np.ndarray
    theta: np.ndarray
    thetadot: np.ndarray
    tau: np.ndarray
    lines: np.ndarray

    @property
    def dt(self) -> float:
        return float((self.t[-1] - self.t[0]) / (len(self.t) - 1))


def log_columns(joint_names) -> list:
    """The columns a log must have: t, then theta_, thetadot_ and tau_ of every joint."""
    return ["t"] + [f"{kind}_{j}" for kind in ("theta", "thetadot", "tau") for j in joint_names]


def _records(path, source):
    """(line, cells) of the CSV file's records that hold something and are not comments, one at
    a time (the file is never held whole)."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            reader = csv.reader(f)
            for row in reader:
                if any(c.strip() for c in row) and not row[0].lstrip().startswith("#"):
                    yield reader.line_num, row
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise SpecError([f"{source}: cannot read the log: {exc}"]) from None


class _Problems:
    """The first MAX_PROBLEMS problems of a log and the count of the rest (a log of bad cells
    is not held as millions of messages)."""

    def __init__(self):
        self.kept, self.count = [], 0

    def add(self, message: str):
        self.count += 1
        if len(self.kept) < MAX_PROBLEMS:
            self.kept.append(message)

    def raise_any(self):
        if self.count:
            raise SpecError(capped(self.kept, MAX_PROBLEMS, self.count))


def read_log(path, joint_names) -> Log:
    """The log at `path` (CSV with a header; blank lines and lines starting with # skipped; extra
    columns ignored). Every problem is a SpecError `file:line: column: message`, the cells'
    all at once (up to MAX_PROBLEMS). Read in two passes: the first counts the samples, the
    second fills one float64 array of them, so that the log in memory is its numbers (8 bytes a
    cell) and a line number per row."""
    source = str(path)
    wanted = log_columns(joint_names)
    records = _records(path, source)
    first = next(records, None)
    if first is None:
        raise SpecError([f"{source}: empty log: expected a header row {', '.join(wanted)}"])
    header_line, header = first
    index = _column_index(source, header_line, [h.strip() for h in header], wanted, joint_names)
    samples = sum(1 for _ in records)
    data, lines = _samples(path, source, samples, index, len(header), wanted)
    if len(data) < 2:
        raise SpecError([f"{source}: {len(data)} samples: a log needs at least {MIN_WINDOW}"])
    nj = len(joint_names)
    log = Log(source, data[:, 0], data[:, 1:1 + nj], data[:, 1 + nj:1 + 2 * nj],
              data[:, 1 + 2 * nj:], lines)
    _check_uniform(log)
    _check_step(log)
    return log


def _column_index(source, header_line, header, wanted, joint_names) -> list:
    """The header's index of each wanted column; a SpecError for one missing or given twice."""
    missing = [c for c in wanted if c not in header]
    if missing:
        raise SpecError([f"{source}:{header_line}: header: missing column"
                         f"{'s' if len(missing) > 1 else ''} {', '.join(missing)} (expected t, "
                         f"then theta_<joint>, thetadot_<joint>, tau_<joint> for the joints "
                         f"{', '.join(joint_names)})"])
    twice = sorted({c for c in wanted if header.count(c) > 1})
    if twice:
        raise SpecError([f"{source}:{header_line}: header: column {c} appears twice" for c in twice])
    return [header.index(c) for c in wanted]


def _samples(path, source, count, index, width, wanted):
    """(values, lines): the wanted columns of the log's `count` samples (the records after the
    header), read into a preallocated count x columns float64 array, and each one's line."""
    data = np.empty((count, len(wanted)))
    lines = np.empty(count, dtype=np.int64)
    problems = _Problems()
    records = _records(path, source)
    next(records)                                        # the header, checked
    k = 0
    for n, row in records:
        if k == count:
            raise SpecError([f"{source}:{n}: the log grew while it was read: read it again"])
        if len(row) < width:
            problems.add(f"{source}:{n}: {len(row)} cells, the header has {width}")
            continue
        data[k] = [_number(row[i], source, n, name, problems) for name, i in zip(wanted, index)]
        lines[k] = n
        k += 1
    problems.raise_any()
    return data[:k], lines[:k]


def _number(cell: str, source: str, line: int, column: str, problems) -> float:
    """The cell's value; a problem for one that is not a number, not finite, or beyond
    MAX_MAGNITUDE (the least squares squares the log's values)."""
    try:
        value = float(cell)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        problems.add(f"{source}:{line}: {column}: {cell.strip()!r} is not a finite number")
    elif abs(value) > MAX_MAGNITUDE:
        problems.add(f"{source}:{line}: {column}: {cell.strip()} is beyond {MAX_MAGNITUDE:g} in "
                     "magnitude: the least squares would overflow on its square (check the "
                     "column's unit)")
    return value


def _check_uniform(log):
    """Strictly increasing times, each step within TIME_TOLERANCE of the median step (the
    filter's weights assume uniform samples; the median, so that one bad step is the one named)."""
    steps = np.diff(log.t)
    dt = float(np.median(steps))
    bad = np.flatnonzero(~(np.abs(steps - dt) <= TIME_TOLERANCE * abs(dt)) | (steps <= 0))
    if bad.size:
        k = int(bad[0])
        raise SpecError([f"{log.source}:{log.lines[k + 1]}: t: {log.t[k + 1]:.9g} s after "
                         f"{log.t[k]:.9g} s: the samples must be uniform in time (a step of "
                         f"{dt:.6g} s, within {TIME_TOLERANCE:.0%}; {bad.size} of "
                         f"{steps.size} steps are not)"])


def _check_step(log):
    """A uniform step within [MIN_STEP, MAX_STEP]: the filter's window in samples (its length
    in seconds over the step) must stay a count a filter can have."""
    dt = log.dt
    if not MIN_STEP <= dt <= MAX_STEP:
        raise SpecError([f"{log.source}:{log.lines[1]}: t: a step of {dt:.6g} s "
                         f"({1 / dt:.6g} Hz): identify takes logs with a step between "
                         f"{MIN_STEP:g} s and {MAX_STEP:g} s ({1 / MIN_STEP:g} Hz to "
                         f"{1 / MAX_STEP:g} Hz): is t in seconds?"])


# -- the filter ----------------------------------------------------------------------------


@dataclass(frozen=True)
class Filter:
    """The parallel filter (module docstring): W = 2h + 1 samples, used every `step` samples."""
    window: int
    dt: float
    torque: str                 # "held" or "sampled"
    derivative: np.ndarray      # W weights on thetadot[k-h .. k+h] -> thetaddot at k
    smooth: np.ndarray          # W weights on a sampled signal [k-h .. k+h]
    held: np.ndarray            # W-1 weights on held torques [k-h .. k+h-1]

    @property
    def half(self) -> int:
        return self.window // 2

    @property
    def step(self) -> int:
        return self.window

    def centres(self, n: int) -> np.ndarray:
        return np.arange(self.half, n - self.half, self.step)

    def apply(self, log: Log, k: int):
        """(theta, thetadot, thetaddot, tau) filtered at sample k."""
        h = self.half
        theta, rate = log.theta[k - h:k + h + 1], log.thetadot[k - h:k + h + 1]
        tau = self.held @ log.tau[k - h:k + h] if self.torque == "held" \
            else self.smooth @ log.tau[k - h:k + h + 1]
        return self.smooth @ theta, self.smooth @ rate, self.derivative @ rate, tau

    def describe(self) -> str:
        return (f"Savitzky-Golay cubic derivative over {self.window} samples "
                f"({self.window * self.dt:.4g} s) for the accelerations; the angles, rates and "
                f"the {self.torque} torques through the same filter; one sample in {self.step} "
                f"used (non-overlapping windows)")

    def to_json(self) -> dict:
        return {"kind": "savitzky_golay", "polyorder": POLYORDER, "window_samples": self.window,
                "window_s": self.window * self.dt, "step_samples": self.step,
                "torque": self.torque, "passband_hz": 1.25 / (self.window * self.dt)}


def design_filter(dt: float, window_s=None, torque: str = "held", longest: int = None) -> Filter:
    """The filter of W samples nearest window_s (odd; default DEFAULT_WINDOW_S, at least
    MIN_WINDOW samples). A window_s shorter than MIN_WINDOW samples, or longer than `longest`
    samples (the log's), is an ArgumentError."""
    from scipy.signal import savgol_coeffs

    samples = DEFAULT_WINDOW_S / dt if window_s is None else window_s / dt
    if window_s is not None and not samples >= MIN_WINDOW - 0.5:
        raise ArgumentError("window", f"{window_s:g} s is {samples:.3g} samples at {1 / dt:.6g} Hz: "
                            f"the cubic filter needs at least {MIN_WINDOW} ({MIN_WINDOW * dt:.4g} s)")
    if longest is not None and window_s is not None and samples > longest:
        raise ArgumentError("window", f"{window_s:g} s is {samples:.6g} samples, longer than the "
                            f"log's {longest}")
    if not samples <= MAX_WINDOW:
        what = f"{window_s:g} s" if window_s is not None else f"the default {DEFAULT_WINDOW_S:g} s"
        raise ArgumentError("window", f"{what} is {samples:.3g} samples at a step of {dt:.3g} s: "
                            f"the filter takes at most {MAX_WINDOW} samples "
                            f"({MAX_WINDOW * dt:.4g} s at this step)")
    window = max(MIN_WINDOW, int(round(samples)))
    window += 1 - window % 2
    derivative = savgol_coeffs(window, POLYORDER, deriv=1, delta=dt, use="dot")
    # G_r = dt * sum_{m > r} c_m, r = -h .. h-1: the derivative's suffix sums after the first
    held = dt * np.cumsum(derivative[::-1])[::-1][1:]
    smooth = 0.5 * (np.r_[held, 0.0] + np.r_[0.0, held])
    return Filter(window, dt, torque, derivative, smooth, held)


# -- least squares -------------------------------------------------------------------------


@dataclass(frozen=True)
class Estimate:
    """One identified value: its name (key and component), estimate, standard error, half-width
    of the interval, unit, the spec's value and the scale of the refusal test."""
    name: str
    estimate: float
    std_error: float
    half_width: float
    unit: str
    spec: float
    scale: float
    key: str = ""
    component: str = None
    expression: str = None

    def to_json(self) -> dict:
        out = {"name": self.name, "estimate": self.estimate, "half_width": self.half_width,
               "std_error": self.std_error, "unit": self.unit, "spec": self.spec,
               "scale": self.scale}
        if self.expression is None:
            out.update(key=self.key, component=self.component)
        else:
            out["expression"] = self.expression
        return out


@dataclass(frozen=True)
class Fit:
    """One least-squares problem solved: its values, the equations, degrees of freedom, the
    condition number of the scaled regressor and the residual RMS torque per joint."""
    values: tuple
    equations: int
    dof: int
    condition: float
    residual_rms: dict

    def to_json(self) -> dict:
        return {"values": [v.to_json() for v in self.values], "equations": self.equations,
                "dof": self.dof, "condition": self.condition,
                "residual_rms_Nm": self.residual_rms}


def solve(X, y, confidence, joints: int = 1):
    """(estimate, std error, half-width, condition, residual) of y = X x, or (None, null-space
    participation of each unknown) when X is rank-deficient. The rows cycle through `joints`
    joints, each its own noise level (a shoulder's torque is noisier than a wrist's): ordinary
    least squares on unit-norm columns gives each joint's sigma_j from its residual, then the
    rows are weighted by 1 / sigma_j and solved again (weighted least squares, Gautier's
    practice in robot identification); one pooled sigma would make the intervals of the values
    the quiet joints determine too wide, the others' too narrow."""
    n, k = X.shape
    first = _ols(X, y, confidence)
    if first[0] is None or joints == 1:
        return first
    r = first[0][4].reshape(-1, joints)
    sigma = np.sqrt((r ** 2).sum(axis=0) / (r.shape[0] - k / joints))
    if not np.all(sigma > 0):
        return first
    weight = np.tile(1 / sigma, n // joints)
    second = _ols(X * weight[:, None], y * weight, confidence)
    if second[0] is None:
        return second
    x, std, half, condition, _ = second[0]
    return (x, std, half, condition, y - X @ x), None


def _solved(X, y, confidence, joints, log, what):
    """solve(X, y, ...), or a FlexarmError (exit 1) naming the scaled regressor's condition
    number when numpy's least squares fails (an SVD that does not converge) or gives values
    that are not finite."""
    try:
        result = solve(X, y, confidence, joints)
    except np.linalg.LinAlgError as exc:
        raise FlexarmError(f"{log.source}: the least squares of {what} failed ({exc}): the "
                           f"regressor's condition number is {_condition_words(X)}") from None
    solution = result[0]
    if solution is not None and not all(np.isfinite(v).all() for v in solution[:3]):
        raise FlexarmError(f"{log.source}: the least squares of {what} gave values that are not "
                           f"finite: the regressor's condition number is "
                           f"{_condition_words(X)}")
    return result


def _condition_words(X) -> str:
    """The condition number of X with unit-norm columns, in words: from its singular values, or
    where those fail, the ratio of the largest to the smallest |diagonal| of its QR factor R (a
    lower bound)."""
    with np.errstate(all="ignore"):
        Xs = X / np.linalg.norm(X, axis=0)
        try:
            S = np.linalg.svd(Xs, compute_uv=False)
            return (f"{S[0] / S[-1]:.3g} (hopeless beyond 1 / the double precision, "
                    f"{1 / np.finfo(float).eps:.2g})")
        except np.linalg.LinAlgError:
            pass
        try:
            d = np.abs(np.diag(np.linalg.qr(Xs, mode="r")))
            return f"at least {d.max() / d.min():.3g} (from its QR factor)"
        except np.linalg.LinAlgError:
            return "unknown: neither its SVD nor its QR factor can be computed"


def _ols(X, y, confidence):
    from scipy import stats

    n, k = X.shape
    norms = np.linalg.norm(X, axis=0)
    zero = norms <= np.finfo(float).eps * max(norms.max(initial=0.0), 1.0) * n
    if zero.any():
        return None, zero.astype(float)
    Xs = X / norms
    U, S, Vt = np.linalg.svd(Xs, full_matrices=False)
    rank = int(np.sum(S > S[0] * max(n, k) * np.finfo(float).eps))
    if rank < k:
        return None, np.sqrt((Vt[rank:] ** 2).sum(axis=0))
    z = Vt.T @ ((U.T @ y) / S)
    x = z / norms
    residual = y - X @ x
    dof = n - k
    sigma2 = residual @ residual / dof
    std = np.sqrt(sigma2 * ((Vt.T / S) ** 2).sum(axis=1)) / norms
    half = stats.t.ppf(0.5 + confidence / 2, dof) * std
    return (x, std, half, float(S[0] / S[-1]), residual), None


# -- identification ------------------------------------------------------------------------


@dataclass(frozen=True)
class Identification:
    """What `flexarm identify` found (to_json: the --json object, docs/commands/identify.md)."""
    model: object
    log: Log
    filter: Filter
    confidence: float
    runtime: Fit             # None when no runtime value is estimated
    held: tuple              # (key, reason) of the runtime values held at the spec's
    base: Fit                # None with base=False

    def to_json(self) -> dict:
        log = self.log
        return {"name": self.model.name, "spec": self.model.spec.source, "log": log.source,
                "samples": len(log.t), "sample_rate_hz": 1 / log.dt,
                "start_s": float(log.t[0]), "end_s": float(log.t[-1]),
                "filter": self.filter.to_json(), "confidence": self.confidence,
                "elastic_coordinates": self.model.ne,
                "runtime": None if self.runtime is None else {
                    **self.runtime.to_json(),
                    "held_at_spec": [{"key": k, "reason": r} for k, r in self.held]},
                "base": None if self.base is None else self.base.to_json()}


def rigid_runtime_keys(model) -> list:
    """The runtime keys that enter the rigid model (their columns of A are not all zero)."""
    _, A = model.rigid_parameter_map
    return [r.key for r, at in runtime_slices(model.runtime) if np.any(A[:, at] != 0)]


def _check_separable(model, chosen, option):
    """Refuse values no motion can tell apart: (Y A) p = Y_b (base_map A) p, Y_b of full rank for
    an exciting motion, so they are separable exactly when base_map A's columns are independent
    (a beam's lumped mass against the payload's four values, say)."""
    _, A = model.rigid_parameter_map
    names, columns = [], []
    for r, at in runtime_slices(model.runtime):
        if r.key in chosen:
            names += r.names
            columns += range(at.start, at.stop)
    if not columns:
        return
    B = model.base.base_map @ A[:, columns]
    norms = np.linalg.norm(B, axis=0)
    unseen = [n for n, c in zip(names, norms) if not c > 1e-9 * max(1.0, norms.max())]
    if unseen:
        raise ArgumentError(option, f"no motion can show {', '.join(unseen)}: the torques do not "
                            "depend on them (they enter no base parameter); pick others with "
                            "--estimate")
    _, S, Vt = np.linalg.svd(B / norms)
    rank = int(np.sum(S > 1e-9 * S[0]))
    if rank < len(columns):
        weight = np.sqrt((Vt[rank:] ** 2).sum(axis=0))
        tied = [n for n, w in zip(names, weight) if w > 0.1]
        raise ArgumentError(option, f"no motion can tell {', '.join(tied)} apart: the rigid model "
                            f"sees them only through {rank} combinations; pick fewer with "
                            "--estimate")


def identify(model, log_path, window_s=None, confidence=0.95, estimate=None, base=True,
             torque="held", emitted=None) -> Identification:
    """Identify `model`'s runtime values (`estimate`: keys, `payload` for all of its; default
    every one that enters the rigid model) and, with `base`, its base parameters from the log at
    `log_path`. Raises SpecError for a bad log, NotExcited when it does not excite them,
    ArgumentError for a bad argument. `emitted`: the emitted Python model module (default:
    rendered and imported)."""
    if not 0 < confidence < 1:
        raise ArgumentError("confidence", f"the confidence must be in (0, 1), got {confidence}")
    if torque not in TORQUE_TIMINGS:
        raise ArgumentError("torque", f"the torque timing must be one of "
                            f"{', '.join(TORQUE_TIMINGS)}, got {torque!r}")
    rigid = rigid_runtime_keys(model)
    payload = [r.key for r in model.runtime if r.owner == "payload"]
    asked = [] if estimate is None else [k for key in estimate
                                         for k in (payload if key == "payload" else [key])]
    chosen = rigid if estimate is None else list(dict.fromkeys(asked))
    unknown = [k for k in chosen if k not in rigid]
    if unknown:
        raise ArgumentError("estimate", f"cannot estimate {', '.join(unknown)}: the runtime values "
                            f"that enter the rigid model are {', '.join(rigid) or '(none)'}")
    held = [(r.key, "stiffness and damping do not enter the rigid model" if r.key not in rigid
             else "not asked for") for r in model.runtime if r.key not in chosen]
    _check_separable(model, chosen, "estimate" if estimate is not None else None)
    if not chosen and not base:
        raise ArgumentError("no-base", "nothing to identify: no runtime value enters the rigid "
                            "model and the base parameters were left out")
    log = read_log(log_path, model.joint_names)
    filt = design_filter(log.dt, window_s, torque, longest=len(log.t))
    unknowns = max(len(chosen), len(model.base.columns) if base else 0)
    W, b = _stacked(model, log, filt, emitted, unknowns)
    runtime, refused = _runtime_fit(model, W, b, chosen, confidence, log) if chosen else (None, [])
    base_fit, refused_base = _base_fit(model, W, b, confidence, log) if base else (None, [])
    if refused or refused_base:
        raise NotExcited(refused + refused_base)
    return Identification(model, log, filt, confidence, runtime, tuple(held), base_fit)


def _emitted_model(model):
    from . import pipeline
    from .sim.backends import model_module

    return model_module(pipeline.render(model, model_only=True))


def _stacked(model, log, filt, emitted, unknowns):
    """(W, b): the emitted regressor and the filtered torques at the filter's centres, stacked
    (nj rows per sample); refuses a log too short for the filter and the unknowns."""
    from .sim.backends import params_of

    centres = filt.centres(len(log.t))
    per_sample = model.nj
    needed_rows = unknowns + MIN_DOF
    if len(centres) * per_sample < needed_rows:
        samples = (math.ceil(needed_rows / per_sample) - 1) * filt.step + filt.window
        raise SpecError([f"{log.source}: {len(log.t)} samples ({log.t[-1] - log.t[0]:.4g} s): too "
                         f"few for the {filt.window}-sample filter used every {filt.step} "
                         f"samples and {unknowns} unknowns: at least {samples} samples "
                         f"({(samples - 1) * log.dt:.4g} s) are needed, or a shorter --window"])
    module = emitted or _emitted_model(model)
    params = params_of(module, model.runtime_defaults)
    nj, n_alpha = model.nj, len(model.parameter_names)
    W, b = [], []
    for k in centres:
        theta, rate, accel, tau = filt.apply(log, int(k))
        Y = np.asarray(module.rigid_regressor(params, theta, rate, rate, accel), dtype=float)
        W.append(Y.reshape(nj, n_alpha))
        b.append(tau)
    W, b = np.vstack(W), np.concatenate(b)
    _check_regressor(model, log, filt, centres, W, b)
    return W, b


def _check_regressor(model, log, filt, centres, W, b):
    """A SpecError naming the first sample (file:line) whose regressor row or filtered torque is
    not finite or beyond MAX_REGRESSOR (values the log's cells reach only in the wrong units),
    before the least squares would overflow on it."""
    bad = ~(np.abs(W) <= MAX_REGRESSOR).all(axis=1) | ~(np.abs(b) <= MAX_REGRESSOR)
    if not bad.any():
        return
    row = int(np.argmax(bad))
    k, joint = int(centres[row // model.nj]), model.joint_names[row % model.nj]
    lines = f"lines {log.lines[k - filt.half]} to {log.lines[k + filt.half]}"
    if not abs(b[row]) <= MAX_REGRESSOR:
        what = f"tau_{joint}: the filtered torque is {b[row]:.3g}"
    else:
        what = (f"the regressor row of joint {joint} reaches {np.nanmax(np.abs(W[row])):.3g} (from "
                "the angles and rates and the accelerations derived from them)")
    raise SpecError([f"{log.source}:{log.lines[k]}: {what} over the filter's {lines}, beyond "
                     f"{MAX_REGRESSOR:g}: the least squares would overflow ({int(bad.sum())} of "
                     f"its {bad.size} rows are beyond; check the log's units: rad, rad/s, N m)"])


def _scales(model) -> dict:
    """The arm's own mass, first moment and inertia: FLOOR_FRACTION of them floors the scales."""
    spec = model.spec
    mass = sum(b.mass for b in spec.bodies) + spec.payload.mass
    length = sum(b.length for b in spec.bodies) + float(np.linalg.norm(model.ee_offset))
    mass = mass if mass > 0 else 1.0
    length = length if length > 0 else 1.0
    return {"mass": mass, "first_moment": mass * length, "inertia": mass * length ** 2}


def _dimension(parameter_name: str) -> str:
    field = parameter_name.split(".")[1]
    return "mass" if field == "m" else "first_moment" if field.startswith("m") else "inertia"


def _residual_rms(model, residual) -> dict:
    r = residual.reshape(-1, model.nj)
    return {j: float(np.sqrt(np.mean(r[:, i] ** 2))) for i, j in enumerate(model.joint_names)}


def _refusals(result, names, scales, log, what, hint=""):
    """The reasons the data does not excite `names` (module docstring), [] when it does."""
    solution, null = result
    if solution is None:
        named = [n for n, p in zip(names, null) if p > 0.1] or list(names)
        return [f"{log.source}: the log does not excite {what}: the regressor is rank-deficient "
                f"in {', '.join(named)} (a combination of them leaves the torques unchanged: the "
                f"motion does not reach them){hint}"]
    bad = [f"{n} (+-{h:.3g} against its scale {s:.3g})" for n, h, s in zip(names, solution[2], scales)
           if not h <= s]
    if bad:
        return [f"{log.source}: the log does not excite {what}: the confidence half-width exceeds "
                f"the value's scale (the data cannot tell it from zero) for {', '.join(bad)}; log "
                f"a motion that moves the joints independently through a range of poses, rates "
                f"and accelerations{hint}"]
    return []


def _runtime_fit(model, W, b, chosen, confidence, log) -> Fit:
    fixed, A = model.rigid_parameter_map
    p = model.runtime_defaults
    columns, held_columns, rows = [], [], []
    floors = _scales(model)
    for r, at in runtime_slices(model.runtime):
        cols = list(range(at.start, at.stop))
        if r.key in chosen:
            scale = max(float(np.linalg.norm(r.values)), FLOOR_FRACTION * floors[r.quantity])
            for c, (name, value) in enumerate(zip(r.names, r.values)):
                component = r.components[c] if r.components else None
                rows.append((name, r.key, component, r.unit, float(value), scale))
            columns += cols
        else:
            held_columns += cols
    alpha_known = fixed + A[:, held_columns] @ p[held_columns]
    X, y = W @ A[:, columns], b - W @ alpha_known
    result = _solved(X, y, confidence, model.nj, log, "the runtime values")
    refused = _refusals(result, [r[0] for r in rows], [r[5] for r in rows], log,
                        "the runtime values", " (or estimate fewer with --estimate)")
    if refused:
        return None, refused
    x, std, half, condition, residual = result[0]
    values = tuple(Estimate(name, float(e), float(s), float(h), unit, spec, scale, key, component)
                   for (name, key, component, unit, spec, scale), e, s, h in zip(rows, x, std, half))
    return Fit(values, len(y), len(y) - len(columns), condition, _residual_rms(model, residual)), []


def _base_fit(model, W, b, confidence, log) -> Fit:
    base = model.base
    spec_values = model.base_parameter_values
    floors = _scales(model)
    dims = [_dimension(n) for n in base.names]
    scales = [max(abs(float(v)), FLOOR_FRACTION * floors[d]) for v, d in zip(spec_values, dims)]
    X = W[:, list(base.columns)]
    result = _solved(X, b, confidence, model.nj, log, "the base parameters")
    refused = _refusals(result, base.names, scales, log, "the base parameters",
                        " (--no-base identifies the runtime values alone)")
    if refused:
        return None, refused
    x, std, half, condition, residual = result[0]
    values = tuple(Estimate(n, float(e), float(s), float(h), DIMENSION_UNITS[d], float(v), sc,
                            expression=expr)
                   for n, e, s, h, d, v, sc, expr in zip(base.names, x, std, half, dims,
                                                         spec_values, scales, base.expressions))
    return Fit(values, len(b), len(b) - len(base.columns), condition,
               _residual_rms(model, residual)), []
