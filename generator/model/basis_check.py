"""The basis check: how far the spec's assumed modes put the arm's natural frequencies from a
reference that does not depend on them.

The reference is the same arm with every deformation family in `clamped_mass` shapes and as many
modes as it takes for the band to converge (REFERENCE_MODES, raised until two sizes agree to
CONVERGED): a Rayleigh-Ritz basis that carries the tip load exactly converges fast (from 4 modes
a link within 0.001 % of a finite-element model on the paper's arm, docs/basis.md), so its
frequencies stand for the beam's. At each pose both models are linearised at q = (theta, 0), joints locked (K_ee, M_ee) and
free (K_ee on the Schur complement M_ee - M_et M_tt^-1 M_te), as analysis.arm_frequencies; the
k-th frequency of the spec's basis is compared with the reference's k-th. The band is what a
controller sees: up to the Nyquist frequency of its sample rate (DEFAULT_BAND_HZ without one).
A frequency of the band off by more than TOLERANCE, or missing (the basis has fewer modes than
the band holds), fails the check; the failing modes are charged to the families that carry most
of their kinetic energy, and a fix (clamped_mass shapes, then more modes, on those families or
on all) is searched and verified the same way.
"""
from __future__ import annotations

import dataclasses
import hashlib
import math

import numpy as np

from ..cache import read_entry, source_fingerprint, write_entry
from ..lazy import lazy_module
from ..spec import FlexibleBody
from ..spec.types import MAX_MODES

scipy_linalg = lazy_module("scipy.linalg")

TOLERANCE = 0.02            # relative error of a frequency in the band beyond which the check fails
DEFAULT_BAND_HZ = 100.0     # the Nyquist frequency of a 200 Hz controller, flexarm's default rate
REFERENCE_MODES = (8, 12, 16, 20)   # the reference's modes a family, raised until the band converges
CONVERGED = 1e-4            # relative change of the band's frequencies between two reference sizes
FIX_EXTRA_MODES = 6         # the fix search adds at most this many modes a failing family
FREQUENCY_FLOOR = 1e-6      # Hz: a relative error's denominator at least this (a mode at 0 Hz)
FAMILY_KEYS = {"y": "flexible", "z": "bending_z", "t": "torsion"}
FAMILY_WORDS = {"y": "bending y", "z": "bending z", "t": "torsion"}
CACHE_KIND = "basis-check"


def band_of(sample_rate):
    """The band (Hz) a controller at `sample_rate` (Hz, or None) sees: up to its Nyquist frequency."""
    return DEFAULT_BAND_HZ if sample_rate is None else sample_rate / 2.0


def basis_check(model, poses, band_hz=DEFAULT_BAND_HZ) -> dict:
    """The check of `model`'s basis at `poses` [(label, theta)], as the JSON `basis` object:
    ok, worst_relative_error, band_hz, tolerance, the reference, the per-frequency table, the
    failing families with their fix. Kept in the cache directory by content."""
    poses = [(str(label), [float(t) for t in theta]) for label, theta in poses]
    key = _key(model.spec, poses, band_hz)
    stored = read_entry(CACHE_KIND, key)
    if isinstance(stored, dict) and "ok" in stored:
        return stored
    result = _check(model, poses, float(band_hz))
    write_entry(CACHE_KIND, key, result)
    return result


def _key(spec, poses, band_hz) -> str:
    from importlib.metadata import version

    data = dataclasses.replace(spec, source="", sha256="", warnings=())
    libraries = ",".join(f"{name}={version(name)}" for name in ("numpy", "scipy", "casadi"))
    text = "\n".join((repr(data), repr(poses), repr(float(band_hz)), source_fingerprint(),
                      libraries))
    return hashlib.sha256(text.encode()).hexdigest()


def _check(model, poses, band_hz) -> dict:
    out = {"ok": True, "worst_relative_error": 0.0, "missing_modes": 0, "band_hz": band_hz,
           "tolerance": TOLERANCE,
           "poses": [{"label": label, "theta": theta} for label, theta in poses],
           "reference": None, "frequencies": [], "failing": [], "fix": None}
    if model.ne == 0:
        return out
    reference, change, modes = _converged_reference(model, poses, band_hz)
    out["reference"] = {"shape": "clamped_mass", "modes_per_family": modes,
                        "largest_change_from_fewer_modes": change, "converged": change <= CONVERGED}
    table = _compare(model, reference, poses, band_hz)
    out["frequencies"] = table
    out["worst_relative_error"], out["missing_modes"] = _worst(table)
    # a reference that has not converged cannot vouch for a basis
    out["ok"] = _passes(table) and out["reference"]["converged"]
    if not _passes(table):
        failing = sorted({row["family"] for row in table if row["in_band"] and _fails(row)})
        out["failing"] = [_family_entry(model.spec, name) for name in failing]
        out["fix"] = _find_fix(model.spec, reference, failing, poses, band_hz)
    return out


def _fails(row) -> bool:
    return row["relative_error"] is None or row["relative_error"] > TOLERANCE


def _worst(table) -> tuple:
    """(the largest relative error in the band, the number of its modes the basis misses)."""
    rows = [r for r in table if r["in_band"]]
    errors = [r["relative_error"] for r in rows if r["relative_error"] is not None]
    return max(errors, default=0.0), len(rows) - len(errors)


def _passes(table) -> bool:
    worst, missing = _worst(table)
    return worst <= TOLERANCE and missing == 0


# -- the models ----------------------------------------------------------------------------

def with_families(spec, changes, foreshortening=True) -> object:
    """The spec with each family {(beam name, family): (shape, modes)} replaced; a family not named
    keeps its own. foreshortening=False drops the term: the check's linearisation at q = (theta, 0)
    does not see it (M(theta, 0) and K are the same without it), and it costs most of a large
    basis's derivation."""
    chain = []
    for entry in spec.chain:
        if isinstance(entry, FlexibleBody):
            if not foreshortening:
                entry = dataclasses.replace(entry, foreshortening=False)
            for family, key in FAMILY_KEYS.items():
                value = getattr(entry, key)
                change = changes.get((entry.name, family))
                if value is not None and change is not None:
                    entry = dataclasses.replace(entry, **{key: dataclasses.replace(
                        value, shape=change[0], modes=change[1])})
        chain.append(entry)
    return dataclasses.replace(spec, chain=tuple(chain))


def _families(spec) -> list:
    """[(beam name, family)] of every deformation family of the spec, in coordinate order."""
    return [(beam.name, f[0]) for beam in spec.beams for f in beam.families]


def reference_spec(spec, modes: int):
    """The same arm with every family clamped_mass, `modes` modes each."""
    return with_families(spec, {family: ("clamped_mass", modes) for family in _families(spec)},
                         foreshortening=False)


def _converged_reference(model, poses, band_hz):
    """(the reference's modes at every pose, the largest relative change of its band's
    frequencies from the size before, its modes a family)."""
    from .derive import derive

    previous, change = None, math.inf
    for modes in REFERENCE_MODES:
        current = [_modes(derive(reference_spec(model.spec, modes)), theta) for _, theta in poses]
        if previous is not None:
            change = max(_band_change(a, b, band_hz) for a, b in zip(previous, current))
            if change <= CONVERGED:
                break
        previous = current
    return current, change, modes


def _band_change(before, after, band_hz) -> float:
    """The largest relative change of the frequencies in the band (and the first above it)."""
    worst = 0.0
    for joints in ("locked", "free"):
        old, new = before[joints][0], after[joints][0]
        count = min(int(np.sum(new <= band_hz)) + 1, len(old), len(new))
        if count:
            change = np.abs(old[:count] - new[:count]) / np.maximum(new[:count], FREQUENCY_FLOOR)
            worst = max(worst, float(np.max(change)))
    return worst


def _modes(model, theta) -> dict:
    """{'locked'|'free': (frequencies Hz ascending, the family (beam name, family) carrying most
    of each mode's kinetic energy)} at q = (theta, 0), in double precision (a check, not emitted)."""
    nj = model.nj
    q = np.concatenate([np.asarray(theta, dtype=float), np.zeros(model.ne)])
    M = model.numeric().mass_matrix(q)
    if not np.all(np.isfinite(M)):
        raise np.linalg.LinAlgError("basis check: the mass matrix is not finite")
    K = model.K[nj:, nj:]
    Mtt, Mte, Mee = M[:nj, :nj], M[:nj, nj:], M[nj:, nj:]
    schur = Mee - Mte.T @ np.linalg.solve(Mtt, Mte)
    owners = _owners(model)
    out = {}
    for joints, mass in (("locked", Mee), ("free", (schur + schur.T) / 2)):
        w2, vectors = scipy_linalg.eigh(K, mass)
        hz = np.sqrt(np.clip(w2, 0.0, None)) / (2 * math.pi)
        energy = np.abs(vectors * (mass @ vectors))        # each coordinate's share, per mode
        carriers = [max(owners, key=lambda f: energy[owners[f], k].sum()) for k in range(len(hz))]
        out[joints] = (hz, carriers)
    return out


def _owners(model) -> dict:
    """{(beam name, family): indices into q_e}."""
    out, nj = {}, model.nj
    for beam in model.spec.beams:
        coords, k = model.beam_coords[beam.name], 0
        for family, _, modes, _ in beam.families:
            out[(beam.name, family)] = [c - nj for c in coords[k:k + modes]]
            k += modes
    return out


def _compare(model, reference, poses, band_hz) -> list:
    rows = []
    for (label, theta), ref in zip(poses, reference):
        own = _modes(model, theta)
        for joints in ("locked", "free"):
            ref_hz, carriers = ref[joints]
            own_hz = own[joints][0]
            count = max(int(np.sum(ref_hz <= band_hz)), min(3, len(ref_hz)))
            for k in range(count):
                have = k < len(own_hz)
                error = abs(own_hz[k] - ref_hz[k]) / max(ref_hz[k], FREQUENCY_FLOOR) if have else None
                rows.append({"pose": label, "joints": joints, "mode": k + 1,
                             "hz": float(own_hz[k]) if have else None,
                             "reference_hz": float(ref_hz[k]),
                             "relative_error": None if error is None else float(error),
                             "in_band": bool(ref_hz[k] <= band_hz),
                             "family": family_name(model.spec, carriers[k])})
    return rows


def family_name(spec, family) -> str:
    """'b2' on a planar arm, 'b2 bending y' on a spatial one."""
    beam, kind = family
    return beam if spec.is_planar else f"{beam} {FAMILY_WORDS[kind]}"


def _family_of_name(spec, name):
    return next(f for f in _families(spec) if family_name(spec, f) == name)


def _family_entry(spec, name) -> dict:
    beam_name, kind = _family_of_name(spec, name)
    beam = next(b for b in spec.beams if b.name == beam_name)
    family = getattr(beam, FAMILY_KEYS[kind])
    return {"family": name, "beam": beam_name, "key": f"{beam_name}.{FAMILY_KEYS[kind]}",
            "shape": family.shape, "modes": family.modes}


def _find_fix(spec, reference, failing, poses, band_hz):
    """The first change that passes the check: clamped_mass shapes at their modes on the failing
    families, then on every family (a mode the energy charges to one link may need the others'
    modes too), then the same with one more mode at a time (at most FIX_EXTRA_MODES); None if
    none does."""
    from .derive import derive

    named = [_family_of_name(spec, name) for name in failing]
    entries = {f: _family_entry(spec, family_name(spec, f)) for f in _families(spec)}
    groups = [named] + ([list(entries)] if len(named) < len(entries) else [])
    for extra in range(FIX_EXTRA_MODES + 1):
        for group in groups:
            changes = {f: ("clamped_mass", min(entries[f]["modes"] + extra, MAX_MODES))
                       for f in group}
            if all(changes[f] == (entries[f]["shape"], entries[f]["modes"]) for f in group):
                continue                                  # the spec itself
            table = _compare(derive(with_families(spec, changes, foreshortening=False)),
                             reference, poses, band_hz)
            if _passes(table):
                return {"changes": [{"key": entries[f]["key"], "shape": shape, "modes": modes}
                                    for f, (shape, modes) in changes.items()
                                    if (shape, modes) != (entries[f]["shape"], entries[f]["modes"])],
                        "worst_relative_error": _worst(table)[0]}
    return None


# -- words ---------------------------------------------------------------------------------

def basis_warnings(source, basis) -> list:
    """The check's warnings, 'FILE: warning: basis: ...': one per failing family, then the fix
    (none if the check passed); a reference that did not converge says so."""
    if basis["ok"]:
        return []
    band = f"{basis['band_hz']:.4g} Hz"
    lines = []
    reference = basis["reference"]
    if reference is not None and not reference["converged"]:
        lines.append(
            f"{source}: warning: basis: the reference ({reference['shape']}, "
            f"{reference['modes_per_family']} modes a family) did not converge in the band to {band} "
            f"(its frequencies still moved by {100 * reference['largest_change_from_fewer_modes']:.2g} % "
            "from the size before): the check cannot vouch for this basis")
        if not basis["failing"]:
            return lines
    for entry in basis["failing"]:
        rows = [r for r in basis["frequencies"] if r["in_band"] and r["family"] == entry["family"]
                and _fails(r)]
        missing = sum(r["relative_error"] is None for r in rows)
        worst = max((r for r in rows if r["relative_error"] is not None),
                    key=lambda r: r["relative_error"], default=None)
        parts = []
        if worst is not None:
            parts.append(f"off by up to {100 * worst['relative_error']:.3g} % ({worst['hz']:.4g} Hz "
                         f"with the joints {worst['joints']} at the {worst['pose']}, "
                         f"{worst['reference_hz']:.4g} Hz with a converged basis)")
        if missing:
            parts.append(f"without {missing} of the arm's modes below {band} (too few modes)")
        lines.append(f"{source}: warning: basis: {entry['family']} ({entry['shape']}, "
                     f"{_modes_words(entry['modes'])}) puts the arm's natural frequencies in the "
                     f"band to {band} " + " and ".join(parts))
    lines.append(f"{source}: warning: basis: {_fix_words(basis['fix'])}")
    return lines


def _modes_words(count) -> str:
    return f"{count} mode" if count == 1 else f"{count} modes"


def _percent(fraction) -> str:
    return "< 0.001 %" if fraction < 1e-5 else f"{100 * fraction:.2g} %"


def _fix_words(fix) -> str:
    if fix is None:
        return (f"no clamped_mass basis of up to {FIX_EXTRA_MODES} more modes on these links, or "
                "on all of them, passes the check: raise the modes further (every family a mode "
                "of the band couples into), or check the band (--sample-rate)")
    changes = ", ".join(f"{c['key']}: {{shape: {c['shape']}, modes: {c['modes']}}}"
                        for c in fix["changes"])
    return (f"fix: with {changes} every frequency of the band is within "
            f"{_percent(fix['worst_relative_error'])} of the converged basis's (the check allows "
            f"{100 * TOLERANCE:g} %)")
