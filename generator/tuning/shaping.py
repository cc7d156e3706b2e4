"""The design of an input shaper for a closed loop: the ringing modes of the certified loop over
the certificate's points, their bands, and per band the shapers (flexarm.shapers) that keep the
residual vibration within the tolerance.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..shapers import (DEFAULT_TOLERANCE, MAX_IMPULSES, UNSHAPED, Shaper, shaper)

# -- the modes a shaper is designed for ------------------------------------------------------------

LIGHT_DAMPING = 0.2        # closed-loop modes damped less than this ring after a move
RINGING_TIME = 1.0         # s: modes that take longer than this to shrink 1000-fold are shaped
MAX_SHAPED_MODES = 3
BAND_GAP = 1.5             # ringing frequencies closer than this ratio are one band
BAND_SAMPLES = 41          # frequencies of a band a design's worst residual is taken over


@dataclass(frozen=True)
class ModeBand:
    """One lightly damped mode of the closed loop over the region: its frequencies (Hz) from the
    lowest to the highest, and its lowest damping ratio."""
    low_hz: float
    high_hz: float
    damping_ratio: float


def loop_modes(A, dt) -> list:
    """(frequency in Hz, damping ratio) of the oscillatory modes of the sampled loop x' = A x that
    ring: damped less than LIGHT_DAMPING and slower than RINGING_TIME to shrink 1000-fold, below
    half the Nyquist frequency; by frequency."""
    out = []
    for z in np.linalg.eigvals(A):
        if abs(z) == 0.0 or z.imag <= 0.0:
            continue
        s = np.log(z) / dt
        w = abs(s)
        zeta = -s.real / w
        if 0.0 <= zeta < LIGHT_DAMPING and w / (2 * math.pi) < 0.25 / dt and \
                (zeta == 0.0 or math.log(1000.0) / (zeta * w) > RINGING_TIME):
            out.append((w / (2 * math.pi), zeta))
    return sorted(out)


def mode_bands(loops, dt) -> list:
    """The ModeBands of the ringing modes at every point of the region (`loops`: sampled loop
    matrices): their frequencies from every point, in clusters that no gap of more than
    BAND_GAP (a ratio) splits, each a band from its lowest to its highest with its lowest
    damping ratio; the MAX_SHAPED_MODES slowest to decay, by frequency. A mode's frequency moves
    with the pose and the payload, and two modes closer than BAND_GAP are one band: a shaper
    for the band covers both."""
    modes = sorted(m for A in loops for m in loop_modes(A, dt))
    clusters = []
    for f, zeta in modes:
        if clusters and f <= clusters[-1][-1][0] * BAND_GAP:
            clusters[-1].append((f, zeta))
        else:
            clusters.append([(f, zeta)])
    bands = [ModeBand(c[0][0], c[-1][0], min(z for _, z in c)) for c in clusters]
    bands.sort(key=lambda b: b.damping_ratio * b.low_hz)      # the slowest to decay first
    return sorted(bands[:MAX_SHAPED_MODES], key=lambda b: b.low_hz)


def worst_residual(s: Shaper, band: ModeBand) -> float:
    """The largest residual vibration of `s` over the band's frequencies at its damping."""
    return max(s.residual(f, band.damping_ratio)
               for f in np.geomspace(band.low_hz, band.high_hz, BAND_SAMPLES))


def _impulses(kind) -> int:
    return 2 if kind == "zv" else 3


def _band_design(kind, band, count, tolerance):
    """(design frequencies, worst residual): `count` shapers of `kind` whose frequencies minimise
    the worst residual over the band (the residual of a convolution is the product of its
    factors')."""
    from scipy.optimize import minimize
    lo, hi = math.log(band.low_hz), math.log(band.high_hz)

    def worst(x):
        f = np.exp(np.clip(x, lo, hi))
        return worst_residual(shaper(kind, f, [band.damping_ratio] * count, tolerance), band)

    x0 = np.array([lo + (k + 0.5) * (hi - lo) / count for k in range(count)])
    if hi - lo < 1e-9:
        return [band.low_hz] * count, worst(x0)
    if count == 1:
        from scipy.optimize import minimize_scalar
        best = minimize_scalar(lambda x: worst([x]), bounds=(lo, hi), method="bounded",
                               options={"xatol": 1e-5})
        x = np.array([best.x])
    else:
        x = minimize(worst, x0, method="Nelder-Mead", options={"xatol": 1e-5, "fatol": 1e-7,
                                                             "maxfev": 400}).x
    x = np.sort(np.clip(x, lo, hi))
    return [float(v) for v in np.exp(x)], worst(x)


def design(kind, bands, tolerance=DEFAULT_TOLERANCE):
    """(Shaper, design frequencies in Hz per band, worst residual per band): one `kind` shaper per
    band, then another on the band whose worst residual is largest while it is above `tolerance`
    and the runtime's MAX_IMPULSES allow (a band wider than one shaper covers gets several)."""
    if kind == "none" or not bands:
        return UNSHAPED, [], []
    counts = [1] * len(bands)
    designs = [_band_design(kind, b, 1, tolerance) for b in bands]
    while True:
        k = max(range(len(bands)), key=lambda i: designs[i][1])
        # (an undamped EI peaks at its tolerance to rounding: that is within it)
        if designs[k][1] <= tolerance * (1 + 1e-9) or _impulses(kind) ** (sum(counts) + 1) > MAX_IMPULSES:
            break
        counts[k] += 1
        designs[k] = _band_design(kind, bands[k], counts[k], tolerance)
    frequencies = [d[0] for d in designs]
    ratios = [b.damping_ratio for b, n in zip(bands, counts) for _ in range(n)]
    out = shaper(kind, [f for fs in frequencies for f in fs], ratios, tolerance)
    return out, frequencies, [worst_residual(out, b) for b in bands]


@dataclass(frozen=True)
class ShaperDesign:
    """A shaper designed for a closed loop: the bands of its ringing modes and the residual
    vibration the shaper leaves in each."""
    kind: str
    shaper: Shaper
    bands: tuple                 # ModeBand per shaped mode
    frequencies_hz: tuple        # design frequencies per band (one or more shapers a band)
    worst_residuals: tuple       # per band: the largest V over it
    tolerance: float

    def as_dict(self) -> dict:
        return {"kind": self.kind, "frequencies_hz": self.flat_frequencies,
                "damping_ratios": self.flat_damping_ratios, "tolerance": self.tolerance,
                "bands": [{"low_hz": b.low_hz, "high_hz": b.high_hz, "damping_ratio": b.damping_ratio,
                           "design_frequencies_hz": list(f), "worst_residual": v}
                          for b, f, v in zip(self.bands, self.frequencies_hz, self.worst_residuals)],
                "impulses": {"amplitudes": list(self.shaper.amplitudes), "times_s": list(self.shaper.times)},
                "duration_s": self.shaper.duration}

    @property
    def flat_frequencies(self) -> list:
        """The scenario's frequencies_hz: every shaper's, band by band."""
        return [float(f) for fs in self.frequencies_hz for f in fs]

    @property
    def flat_damping_ratios(self) -> list:
        return [b.damping_ratio for b, fs in zip(self.bands, self.frequencies_hz) for _ in fs]

    def words(self) -> str:
        if not self.bands:
            return (f"no mode of the closed loop rings at the certificate's points (every one damped at least "
                    f"{LIGHT_DAMPING:g} or shrinking 1000-fold within {RINGING_TIME:g} s): no shaper")
        modes = "; ".join(f"{', '.join(f'{x:.4g}' for x in f)} Hz for the mode at {b.low_hz:.4g}-"
                          f"{b.high_hz:.4g} Hz (damping ratio {b.damping_ratio:.3g} at least; worst "
                          f"residual vibration {_percent(v)} of the unshaped)"
                          for f, b, v in zip(self.frequencies_hz, self.bands, self.worst_residuals))
        return (f"{self.kind} at {modes}: {len(self.shaper.times)} impulses, every move ends "
                f"{self.shaper.duration:.3g} s later")


def _percent(v) -> str:
    return "< 0.01 %" if v < 1e-4 else f"{100 * v:.2g} %"


def design_for_loop(lin, gains, cert, kind, tolerance=DEFAULT_TOLERANCE) -> ShaperDesign:
    """The `kind` shaper for the ringing modes of `gains`' closed loop at every pose and payload of
    the certificate's table (certificate.closed_loop on the Linearisation `lin`)."""
    from .certificate import closed_loop
    loops = [closed_loop(lin.point(theta, s), gains) for theta in cert.poses for s in cert.payload_scales]
    bands = mode_bands(loops, 1.0 / lin.sample_rate) if kind != "none" else []
    out, frequencies, residuals = design(kind, bands, tolerance)
    return ShaperDesign(kind if bands else "none", out, tuple(bands), tuple(frequencies),
                        tuple(residuals), float(tolerance))
