"""Input shapers for the lightly damped modes of a closed loop (Singer and Seering 1990; Singhose,
Seering and Singer 1994): a shaper is a sequence of impulses (A_i, t_i) with sum A_i = 1 and
t_0 = 0, and the shaped motion is the convolution of the motion with it. flexarm shapes the
trajectory's timing law lambda(t) (the blend from start to end, flexarm_trajectory.h):
    lambda_s(t) = sum_i A_i lambda(t - t_i),
and its rates the same way, so that a task quintic stays on its line (and a spatial one on its
rotation's geodesic), a joint quintic on its joint segment, and the shaped move ends t_N later.

A mode of natural frequency w (rad/s) and damping ratio zeta, driven by the shaped motion, keeps
the fraction
    V(w, zeta) = exp(-zeta w t_N) |sum_i A_i exp(zeta w t_i) exp(j w_d t_i)|,  w_d = w sqrt(1 - zeta^2)
of the residual vibration the unshaped motion leaves (the shaper's residual vibration).
* ZV: two impulses half a damped period apart, V = 0 at the design mode;
* ZVD: three impulses over one period, V = 0 and dV/dw = 0 there: robust to a few % in frequency;
* EI (extra-insensitive): three impulses over one period; undamped, V = tolerance at the design
  mode and 0 on either side: the widest band of frequencies with V <= tolerance of any three
  impulses. The damped form is the one printer firmware (Klipper's EI) uses: A = ((1 + V) / 4,
  (1 - V) K / 2, (1 + V) K^2 / 4) / their sum, K = exp(-zeta pi / sqrt(1 - zeta^2)), an
  approximation (at zeta = 0.02 its V at the design mode is 0.047 for a tolerance of 0.05, and
  its zeros become minima): the design (flexarm.tuning.shaping) takes the actual V over each band.
Several modes are shaped by the convolution of their shapers (impulse times added, amplitudes
multiplied), as many impulses as the product of their counts.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

KINDS = ("none", "zv", "zvd", "ei")
DEFAULT_TOLERANCE = 0.05       # EI: the residual vibration allowed at the design frequency
MAX_IMPULSES = 27              # FLEXARM_SHAPER_MAX_IMPULSES: three modes of three impulses
MAX_PERIOD = 1e4               # s: a mode slower than this is no arm's (and its impulses no run's)


class ShaperError(ValueError):
    """A shaper that cannot be built (in words)."""


@dataclass(frozen=True)
class Shaper:
    """Impulse amplitudes (summing to 1) and times (s, the first 0, increasing)."""
    amplitudes: tuple
    times: tuple

    @property
    def duration(self) -> float:
        """s: how much later the shaped move ends than the unshaped one."""
        return float(self.times[-1]) if self.times else 0.0

    def convolve(self, other: "Shaper") -> "Shaper":
        pairs = sorted((t + s, a * b) for a, t in zip(self.amplitudes, self.times)
                       for b, s in zip(other.amplitudes, other.times))
        merged = []
        for t, a in pairs:      # coincident impulses (two equal modes) are one impulse
            if merged and abs(t - merged[-1][0]) < 1e-12:
                merged[-1] = (merged[-1][0], merged[-1][1] + a)
            else:
                merged.append((t, a))
        return Shaper(tuple(a for _, a in merged), tuple(t for t, _ in merged))

    def residual(self, frequency_hz, damping_ratio=0.0) -> float:
        """V(w, zeta) of the module docstring at w = 2 pi frequency_hz."""
        import numpy as np
        w = 2.0 * math.pi * float(frequency_hz)
        zeta = float(damping_ratio)
        wd = w * math.sqrt(max(1.0 - zeta * zeta, 0.0))
        t = np.asarray(self.times, float)
        a = np.asarray(self.amplitudes, float)
        weight = a * np.exp(zeta * w * (t - self.duration))   # the overall factor folded in
        return float(math.hypot(float(np.sum(weight * np.cos(wd * t))), float(np.sum(weight * np.sin(wd * t)))))


UNSHAPED = Shaper((1.0,), (0.0,))


def _damped(frequency_hz, damping_ratio):
    """(K, damped period in s) of a mode."""
    if not (math.isfinite(frequency_hz) and frequency_hz > 0):
        raise ShaperError(f"a shaper's frequency must be a positive number of Hz, got {frequency_hz!r}")
    if not (math.isfinite(damping_ratio) and 0.0 <= damping_ratio < 1.0):
        raise ShaperError(f"a shaper's damping ratio must be in [0, 1), got {damping_ratio!r}")
    root = math.sqrt(1.0 - damping_ratio * damping_ratio)
    period = 1.0 / (frequency_hz * root)
    if not period <= MAX_PERIOD:
        raise ShaperError(f"a shaper's frequency of {frequency_hz!r} Hz is a damped period of "
                          f"{period:g} s, beyond {MAX_PERIOD:g} s")
    return math.exp(-damping_ratio * math.pi / root), period


def _normalised(amplitudes, times) -> Shaper:
    total = math.fsum(amplitudes)
    return Shaper(tuple(a / total for a in amplitudes), tuple(float(t) for t in times))


def zv(frequency_hz, damping_ratio=0.0) -> Shaper:
    K, period = _damped(frequency_hz, damping_ratio)
    return _normalised((1.0, K), (0.0, 0.5 * period))


def zvd(frequency_hz, damping_ratio=0.0) -> Shaper:
    K, period = _damped(frequency_hz, damping_ratio)
    return _normalised((1.0, 2.0 * K, K * K), (0.0, 0.5 * period, period))


def ei(frequency_hz, damping_ratio=0.0, tolerance=DEFAULT_TOLERANCE) -> Shaper:
    if not (math.isfinite(tolerance) and 0.0 < tolerance < 1.0):
        raise ShaperError(f"an EI shaper's tolerance must be in (0, 1), got {tolerance!r}")
    K, period = _damped(frequency_hz, damping_ratio)
    a1 = 0.25 * (1.0 + tolerance)
    return _normalised((a1, 0.5 * (1.0 - tolerance) * K, a1 * K * K), (0.0, 0.5 * period, period))


def shaper(kind, frequencies_hz, damping_ratios=None, tolerance=DEFAULT_TOLERANCE) -> Shaper:
    """The convolution of one `kind` shaper per mode (frequencies in Hz, damping ratios 0 where
    not given); UNSHAPED for kind "none"."""
    if kind not in KINDS:
        raise ShaperError(f"shaper kind {kind!r}: expected one of {', '.join(KINDS)}")
    if kind == "none":
        return UNSHAPED
    frequencies = [float(f) for f in frequencies_hz]
    ratios = [0.0] * len(frequencies) if damping_ratios is None or not len(damping_ratios) \
        else [float(z) for z in damping_ratios]
    if not frequencies:
        raise ShaperError(f"a {kind} shaper needs at least one frequency")
    if len(ratios) != len(frequencies):
        raise ShaperError(f"{len(frequencies)} frequencies but {len(ratios)} damping ratios")
    out = UNSHAPED
    for f, z in zip(frequencies, ratios):
        one = zv(f, z) if kind == "zv" else zvd(f, z) if kind == "zvd" else ei(f, z, tolerance)
        out = out.convolve(one)
    if len(out.times) > MAX_IMPULSES:
        raise ShaperError(f"{len(frequencies)} {kind} modes make {len(out.times)} impulses, more than "
                          f"the runtime's {MAX_IMPULSES}: shape fewer modes")
    return out


def shaper_of(spec) -> Shaper:
    """The Shaper of a scenario's trajectory.shaper (spec.scenario.ShaperSpec)."""
    if spec.kind != "none" and not spec.frequencies_hz:
        raise ShaperError(f"a {spec.kind} shaper needs frequencies_hz")
    if spec.kind == "none" and spec.frequencies_hz:
        raise ShaperError("frequencies_hz is given but kind is none")
    return shaper(spec.kind, spec.frequencies_hz, spec.damping_ratios, spec.tolerance)
