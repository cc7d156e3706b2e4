"""The basis check (flexarm.model.basis_check, `flexarm check`'s `basis`): it passes a basis that
has converged in the band, fails one that has not (and says which link, and a change that
passes), counts missing modes, follows the controller's band, and is printed by generate, tune
and simulate unless --quiet.

Where the expected values come from: the reference of a single tip-loaded beam on a locked joint
is checked against the roots of the beam's frequency equation solved here by scipy's brentq
(an analytic reference written independently of flexarm's shapes module); the arm-level
reference against Exudyn is in test_exudyn.py."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import flexarm
from flexarm.cli import main
from flexarm.model import basis_check as bc

from helpers import SPEC_DIR

PAPER = (SPEC_DIR / "canterbury_arm.yaml").read_text()
# the paper's arm in the clamped-free basis flexarm used to ship: 7-62 % off in its band
CLAMPED_FREE = PAPER.replace("shape: polynomial", "shape: clamped_free")
HOME = [("home pose", [0.0, math.pi / 4, math.pi / 4])]


def _check(text, poses=HOME, band=bc.DEFAULT_BAND_HZ, name="arm.yaml"):
    model = flexarm.derive(flexarm.spec.load_spec_text(text, name))
    return model, bc.basis_check(model, poses, band)


def test_bundled_arm_passes():
    _, basis = _check(PAPER)
    assert basis["ok"] and basis["missing_modes"] == 0
    assert basis["worst_relative_error"] < bc.TOLERANCE
    assert basis["reference"]["converged"]
    assert basis["fix"] is None and basis["failing"] == []


def test_clamped_free_basis_fails_names_the_links_and_a_verified_fix():
    model, basis = _check(CLAMPED_FREE)
    assert not basis["ok"]
    assert basis["worst_relative_error"] > 0.5      # its third frequency, joints locked
    assert {f["beam"] for f in basis["failing"]} == {"b2", "b5"}
    fix = basis["fix"]
    assert fix is not None and fix["worst_relative_error"] <= bc.TOLERANCE
    # the fix, applied, passes the check again from scratch
    changes = {}
    for change in fix["changes"]:
        beam, _ = change["key"].split(".")
        changes[(beam, "y")] = (change["shape"], change["modes"])
    fixed = flexarm.derive(bc.with_families(model.spec, changes))
    assert bc.basis_check(fixed, HOME)["ok"]
    lines = bc.basis_warnings("arm.yaml", basis)
    assert any(line.startswith("arm.yaml: warning: basis: b5 (clamped_free, 2 modes)") for line in lines)
    assert "fix: with b2.flexible: {shape: clamped_mass" in lines[-1]


def test_converged_basis_of_the_same_arm_passes():
    text = CLAMPED_FREE.replace("modes: 2, shape: clamped_free", "modes: 6, shape: clamped_mass")
    _, basis = _check(text)
    assert basis["ok"] and basis["worst_relative_error"] < 1e-3


def test_too_few_modes_for_the_band_is_missing_not_passed():
    """One mode a link: the paper's arm has four modes below 100 Hz with the joints locked."""
    _, basis = _check(PAPER.replace("modes: 2", "modes: 1"))
    assert not basis["ok"] and basis["missing_modes"] > 0
    assert any(r["relative_error"] is None and r["in_band"] for r in basis["frequencies"])
    # a strict JSON document: no NaN or Infinity for the missing modes
    json.loads(json.dumps(basis, allow_nan=False))


def test_band_follows_the_sample_rate():
    """At 20 Hz the band ends at 10 Hz: only the modes below it count, so the clamped-free
    basis's worst error there is the worst of the 100 Hz check's rows below 10 Hz, not its 60 %
    at 17 Hz."""
    _, narrow = _check(CLAMPED_FREE, band=bc.band_of(20.0))
    _, wide = _check(CLAMPED_FREE)
    assert narrow["band_hz"] == 10.0
    assert all(r["reference_hz"] <= 10.0 for r in narrow["frequencies"] if r["in_band"])
    below = [r["relative_error"] for r in wide["frequencies"] if r["reference_hz"] <= 10.0]
    assert narrow["worst_relative_error"] == max(below) < wide["worst_relative_error"]
    assert not narrow["ok"]


def _frequency_equation_roots(n, mu, j):
    """The clamped beam with tip mass mu = m_t/(rhoA L) and inertia j = J_t/(rhoA L^3):
    1 + c ch + mu l (c sh - s ch) - j l^3 (s ch + c sh) + mu j l^4 (1 - c ch) = 0, divided by
    ch (same roots, finite for large l); roots by a scan and brentq."""
    def f(lam):
        c, s, th, sech = np.cos(lam), np.sin(lam), np.tanh(lam), 1 / np.cosh(lam)
        return sech + c + mu * lam * (c * th - s) - j * lam**3 * (s + c * th) + mu * j * lam**4 * (sech - c)
    grid = np.linspace(1e-6, 40, 40001)
    values = f(grid)
    roots = [brentq(f, a, b, xtol=1e-14) for a, b, fa, fb in
             zip(grid[:-1], grid[1:], values[:-1], values[1:]) if fa * fb < 0]
    return np.array(roots[:n])


def test_reference_of_a_tip_loaded_beam_is_the_frequency_equation():
    """A beam on a locked joint carrying a payload: the reference's locked frequencies are the
    exact ones of the tip-loaded clamped beam (the payload's inertia is about the tip)."""
    text = (SPEC_DIR / "clamped_beam.yaml").read_text()
    model, basis = _check(text, poses=[("home pose", [0.0])], band=1000.0)
    beam, payload = model.spec.beams[0], model.spec.payload
    rhoA = beam.mass / beam.length
    lam = _frequency_equation_roots(3, payload.mass / (rhoA * beam.length),
                                    payload.inertia / (rhoA * beam.length**3))
    exact = lam**2 * np.sqrt(beam.flexible.EI / (rhoA * beam.length**4)) / (2 * np.pi)
    locked = [r["reference_hz"] for r in basis["frequencies"] if r["joints"] == "locked"][:3]
    assert np.allclose(locked, exact, rtol=1e-6)


def test_check_json_and_text(capsys, tmp_path):
    path = tmp_path / "arm.yaml"
    path.write_text(CLAMPED_FREE)
    assert main(["check", str(path), "--json", "--sample-rate", "500"]) == 0
    out, err = capsys.readouterr()
    basis = json.loads(out)["basis"]
    assert basis["band_hz"] == 250.0 and basis["ok"] is False
    assert {"ok", "worst_relative_error", "band_hz", "frequencies"} <= set(basis)
    assert f"{path}: warning: basis: b2 (clamped_free, 2 modes)" in err
    assert main(["check", str(path), "-q", "--scenario",
                 str(SPEC_DIR / "scenarios" / "paper_fixed.yaml")]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert "motion's end" in out and "NOT ok: worst error in the band" in out


@pytest.mark.parametrize("quiet", [False, True])
def test_generate_warns_unless_quiet(capsys, tmp_path, quiet):
    path = tmp_path / "arm.yaml"
    path.write_text((SPEC_DIR / "clamped_beam.yaml").read_text().replace(
        "shape: clamped_mass", "shape: clamped_free"))
    args = ["generate", str(path), "-o", str(tmp_path / "out")] + (["-q"] if quiet else [])
    assert main(args) == 0
    err = capsys.readouterr().err
    assert ("warning: basis: beam (clamped_free, 3 modes)" in err) is not quiet


def test_simulate_and_tune_warn(capsys, tmp_path):
    """simulate and tune print the same check, in the band of their sample rate."""
    path = tmp_path / "arm.yaml"
    path.write_text(CLAMPED_FREE)
    scenario = SPEC_DIR / "scenarios" / "paper_fixed.yaml"
    assert main(["simulate", str(path), "--scenario", str(scenario), "--duration", "0.05",
                 "--backend", "python"]) == 0
    assert "warning: basis: b5 (clamped_free, 2 modes)" in capsys.readouterr().err
    beam = tmp_path / "beam.yaml"
    beam.write_text((SPEC_DIR / "clamped_beam.yaml").read_text().replace(
        "shape: clamped_mass", "shape: clamped_free"))
    assert main(["tune", str(beam), "--sample-rate", "100"]) == 0
    err = capsys.readouterr().err
    assert "warning: basis: beam (clamped_free, 3 modes)" in err and "band to 50 Hz" in err


@pytest.mark.parametrize("name", sorted(p.stem for p in SPEC_DIR.glob("*.yaml")))
def test_every_bundled_spec_passes_the_check(name):
    """The bundled specs were reviewed with the check and fixed where they failed: each passes at
    its home pose in the default band (its scenarios' poses are in test_basis_check's CLI runs
    for the paper's arm)."""
    model = flexarm.derive(flexarm.load_spec(SPEC_DIR / f"{name}.yaml"))
    from flexarm.cli.common import basis_poses
    basis = bc.basis_check(model, basis_poses(model))
    assert basis["ok"], bc.basis_warnings(name, basis)


def test_a_reference_that_does_not_converge_vouches_for_nothing(monkeypatch):
    """Where the reference's band still moves between its two largest sizes, `ok` is false and
    the warning says the check cannot vouch for the basis (here forced: no change counts as
    converged)."""
    monkeypatch.setattr(bc, "CONVERGED", -1.0)
    monkeypatch.setattr(bc, "REFERENCE_MODES", (6, 8))
    monkeypatch.setattr(bc, "read_entry", lambda kind, key: None)    # not the cached check
    monkeypatch.setattr(bc, "write_entry", lambda kind, key, data: None)
    model, basis = _check(PAPER, name="unconverged.yaml")
    assert not basis["reference"]["converged"] and not basis["ok"]
    assert basis["failing"] == [] and basis["worst_relative_error"] < bc.TOLERANCE
    lines = bc.basis_warnings("arm.yaml", basis)
    assert len(lines) == 1 and "did not converge" in lines[0] and "cannot vouch" in lines[0]


def test_the_fix_names_only_what_it_changes():
    """On the paper's arm with b5 alone in clamped-free shapes, the fix changes b5 (b2's
    polynomial basis passes as it is, so it is not listed even when the search changed every
    family)."""
    text = PAPER.replace("mass: 0.16\n      flexible: {EI: 37.8, modes: 2, shape: polynomial",
                         "mass: 0.16\n      flexible: {EI: 37.8, modes: 2, shape: clamped_free")
    _, basis = _check(text, name="one_link.yaml")
    assert not basis["ok"]
    keys = [c["key"] for c in basis["fix"]["changes"]]
    assert "b5.flexible" in keys
    spec = flexarm.spec.load_spec_text(text, "one_link.yaml")
    written = {b.name: (b.flexible.shape, b.flexible.modes) for b in spec.beams}
    for change in basis["fix"]["changes"]:
        assert (change["shape"], change["modes"]) != written[change["key"].split(".")[0]]


def test_extreme_values_are_words_not_a_traceback(tmp_path, capsys):
    """generate runs the check too, so an arm at the edge of double precision (the paper's arm
    with 1 mg links under a 1000 t payload) must end there as in `check`: the check's warning in
    words, no traceback (a numeric failure would be the same file-named error as `check`'s)."""
    path = tmp_path / "heavy.yaml"
    path.write_text(PAPER.replace("payload: {mass: 8.66", "payload: {mass: 1e6")
                    .replace("mass: 0.19", "mass: 1e-6").replace("mass: 0.16", "mass: 1e-6"))
    for argv in (["check", str(path)], ["generate", str(path), "-o", str(tmp_path / "out")]):
        assert main(argv) == 0
        err = capsys.readouterr().err
        assert "Traceback" not in err and f"{path}: warning: basis:" in err
