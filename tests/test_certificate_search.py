"""The certificate's region and its worst-case search (flexarm.tuning.search, plants):

* the plant at any payload scale (the affine PayloadFamily) is the variant derived on its own in
  the same basis (mass matrix, gravity, stiffness, damping, rigid parameters);
* the worst case the search reports is not below the spectral radius at any of 200 random poses
  and payloads of the region it names, drawn here with their own generator: in the box on the
  paper's arm and on the redundant five-joint arm, and along the path;
* the reports say the region and the method (text, JSON, the tuned scenario's header), a search
  cut short never certifies, and bad flags are errors in words;
* a given scenario whose settle_time is shorter than the certified decay needs is said in words.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

from helpers import ROOT, model_of
from flexarm import derive
from flexarm.cli import main
from flexarm.spec.variants import plant_variant
from flexarm.tuning import motion, search
from flexarm.tuning.certificate import Linearisation, spectral_radius
from flexarm.tuning.plants import PayloadFamily
from flexarm.tuning.synthesis import DEFAULT_PAYLOAD_RANGE
from flexarm.verify.controller import scenario_gains

DRAWS = 200


@pytest.mark.parametrize("arm", ["canterbury_arm", "two_link_flexible", "spatial_3dof"])
def test_the_payload_family_is_the_variant_derived_in_the_same_basis(arm):
    model = model_of(arm)
    family = PayloadFamily(model.spec, model)
    rng = np.random.default_rng(5)
    for scale in (0.5, 0.8, 1.7):
        variant = derive(plant_variant(model.spec, scale, name=model.spec.name), shapes_from=model.spec)
        plant, num = family.at(scale), variant.numeric()
        np.testing.assert_array_equal(plant.K, variant.K)
        np.testing.assert_array_equal(plant.D, variant.D)
        np.testing.assert_allclose(plant.parameter_values, variant.parameter_values, rtol=1e-13, atol=1e-13)
        for _ in range(3):
            q = np.concatenate([rng.uniform(-2, 2, model.nj), rng.uniform(-0.02, 0.02, model.ne)])
            M = num.mass_matrix(q)
            np.testing.assert_allclose(plant.mass_matrix(q), M, rtol=0, atol=1e-12 * np.abs(M).max())
            g = num.gravity(q)
            np.testing.assert_allclose(plant.gravity(q), g, rtol=0, atol=1e-12 * max(np.abs(g).max(), 1.0))


def _draws(region, rng):
    """DRAWS random (pose, payload scale) of the region: uniform in the box's joints (or the
    path's parameter) and in the payload's logarithm."""
    lo, hi = region.payload_range
    for _ in range(DRAWS):
        if region.kind == "box":
            theta = rng.uniform(region.lo, region.hi)
        else:
            x = rng.uniform(0, len(region.path) - 1)
            k = min(int(x), len(region.path) - 2)
            theta = region.path[k] + (x - k) * (region.path[k + 1] - region.path[k])
        yield theta, float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


@pytest.mark.parametrize("arm, kind", [("canterbury_arm", "box"), ("five_joint_arm", "box"),
                                       ("canterbury_arm", "path")])
def test_the_worst_case_is_not_below_any_random_point_of_its_region(arm, kind):
    """The emitted defaults' gains (what the generated code runs); the five-joint arm is redundant
    (5 joints, 3 task rows) and carries the self-motion damping."""
    model = model_of(arm)
    gains, trajectory, rate = scenario_gains(model, None)
    region = search.region_of(model, trajectory, DEFAULT_PAYLOAD_RANGE, kind)
    cert = search.worst_case(Linearisation(model.spec, model, rate, gains.mode), gains, region)
    assert cert.method["complete"] and cert.method["evaluations"] > 0
    independent = Linearisation(model.spec, model, rate, gains.mode)
    drawn = [(spectral_radius(independent.point(theta, s), gains), theta, s)
             for theta, s in _draws(region, np.random.default_rng(2026))
             if motion.regular(model, theta)]
    assert len(drawn) > DRAWS // 2
    best = max(drawn, key=lambda d: d[0])
    assert best[0] <= cert.max_spectral_radius, (best, cert.worst, cert.max_spectral_radius)
    if arm == "five_joint_arm":
        assert any(gains.Kn) and cert.marginal_modes == 2


def test_the_path_is_part_of_the_box():
    """The box contains the path: its worst case is at least the path's."""
    model = model_of("canterbury_arm")
    gains, trajectory, rate = scenario_gains(model, None)
    lin = Linearisation(model.spec, model, rate, gains.mode)
    path = search.worst_case(lin, gains, search.region_of(model, trajectory, DEFAULT_PAYLOAD_RANGE, "path"))
    box = search.worst_case(lin, gains, search.region_of(model, trajectory, DEFAULT_PAYLOAD_RANGE, "box"))
    assert box.max_spectral_radius >= path.max_spectral_radius
    assert path.region.kind == "path" and "joint box" not in path.region.words()
    assert "joint box widened by 0.2 rad" in box.region.words()


def test_a_search_stopped_at_an_unstable_point_never_certifies():
    model = model_of("canterbury_arm")
    gains, trajectory, rate = scenario_gains(model, None)
    lin = Linearisation(model.spec, model, rate, gains.mode)
    region = search.region_of(model, trajectory, DEFAULT_PAYLOAD_RANGE, "path")
    # a bar below the first radius: the search stops at once, and says so
    cert = search.worst_case(lin, gains, region, stop_at=0.5)
    assert not cert.method["complete"] and not cert.certified
    assert "stopped at the first unstable point" in cert.method["words"]


def test_tune_reports_the_region_and_the_method(tmp_path, capsys):
    out, js = tmp_path / "t.yaml", tmp_path / "t.json"
    spec = ROOT / "robot_specs" / "canterbury_arm.yaml"
    assert main(["tune", str(spec), "--margin", "0.3", "-o", str(out), "--json", str(js)]) == 0
    text = capsys.readouterr().out
    cert = json.loads(js.read_text())["certificate"]
    region, method = cert["region"], cert["method"]
    assert region["kind"] == "box" and region["joint_box"]["margin_rad"] == 0.3
    # every joint varies, the first too: the gains are matrices in the base frame, so turning
    # the whole arm changes the loop
    assert region["payload_range"] == [0.5, 2.0] and region["joint_box"]["free_joints"] == [0, 1, 2]
    counts = sum(method[k] for k in ("path_evaluations", "corner_evaluations", "random_evaluations",
                                     "local_evaluations"))
    assert method["complete"] and method["evaluations"] == counts
    assert method["corner_evaluations"] == 8 * 3 and method["random_evaluations"] == search.RANDOM_POINTS
    assert region["words"] in text and method["words"] in text
    header = out.read_text().splitlines()[1]
    assert region["words"] in header and method["words"] in header
    # the box the region names is the path's joint range widened by the margin
    lo, hi = np.array(region["joint_box"]["lo_rad"]), np.array(region["joint_box"]["hi_rad"])
    path = np.array(motion.joint_path(model_of("canterbury_arm"),
                                      motion.default_trajectory(model_of("canterbury_arm")), search.PATH_POSES))
    np.testing.assert_allclose(lo, path.min(axis=0) - 0.3)
    np.testing.assert_allclose(hi, path.max(axis=0) + 0.3)
    assert max(cert["spectral_radii"][0]) <= cert["max_spectral_radius"] < 1


@pytest.mark.parametrize("argv, words", [
    (["--margin", "nan"], "--margin: need"), (["--margin", "-0.1"], "--margin: need"),
    (["--margin", "x"], "--margin: expected"), (["--region", "grid"], "invalid choice"),
])
def test_bad_region_flags_are_errors_in_words(tmp_path, capsys, argv, words):
    spec = ROOT / "robot_specs" / "canterbury_arm.yaml"
    code = main(["tune", str(spec), *argv, "-o", str(tmp_path / "t.yaml")])
    err = capsys.readouterr().err
    assert code == 2 and words in err and "Traceback" not in err
    assert not (tmp_path / "t.yaml").exists()
    # verify takes the same flags, refused before any work
    code = main(["verify", str(spec), "--pose=-pi/8,pi/4,0", *argv])
    err = capsys.readouterr().err
    assert code == 2 and words in err and "Traceback" not in err


def test_verify_certifies_over_the_region_it_is_given():
    """The controller part of verify (its certificate) over the path alone and over a wider box:
    the wider region's worst case is at least the path's, and each report names its region."""
    from flexarm.verify.controller import controller_certificate
    model = model_of("canterbury_arm")
    path = controller_certificate(model.spec, model, region="path")
    wide = controller_certificate(model.spec, model, region="box", margin=0.4)
    assert path["certificate"]["region"]["kind"] == "path"
    assert wide["certificate"]["region"]["joint_box"]["margin_rad"] == 0.4
    assert wide["certificate"]["max_spectral_radius"] >= path["certificate"]["max_spectral_radius"]
    assert "joint box widened by 0.4 rad" in wide["certificate"]["region_words"]


def test_a_settle_time_shorter_than_the_certified_decay_is_said(tmp_path, capsys):
    """The paper's fixed scenario judges the settling 3 s after the move; on the five-joint arm
    what certifies decays far slower than 7 / 3 s^-1."""
    scenario = tmp_path / "s.yaml"
    scenario.write_text("name: short_settle\nduration: 4\nsettle_time: 0.5\nsample_rate: 200\n"
                        "trajectory: {kind: joint_quintic, start: [-0.39, 0.78, 0.78, 0.78, 0], "
                        "end: [0.39, 1.37, 1.37, 1.37, 1.05], move_time: 3}\n"
                        "controller: {mode: fixed, mu: 0.5, Kp: [1, 1, 1], Kd: [1, 1, 1]}\n")
    js = tmp_path / "t.json"
    spec = ROOT / "robot_specs" / "five_joint_arm.yaml"
    assert main(["tune", str(spec), "--scenario", str(scenario), "-o", str(tmp_path / "t.yaml"),
                 "--json", str(js)]) == 0
    err = capsys.readouterr().err
    report = json.loads(js.read_text())
    needed = 7.0 / report["certificate"]["decay_rate_per_s"]
    assert needed > 0.5
    assert "warning: settle_time: the scenario judges the settling 0.5 s after the move" in err
    assert report["settle_warning"] and f"{needed:.3g} s" in report["settle_warning"]


def test_a_first_joint_turn_changes_the_loop():
    """Why the box varies the first joint even without gravity: the same gains at the same pose
    turned by theta_1 have another spectral radius (K_p, K_d are base-frame matrices)."""
    model = model_of("canterbury_arm")
    gains, trajectory, rate = scenario_gains(model, None)
    lin = Linearisation(model.spec, model, rate, gains.mode)
    start = np.array(trajectory.start)
    radii = {spectral_radius(lin.point(start + [turn, 0, 0], 1.0), gains) for turn in (0.0, 0.5, 1.0)}
    assert len(radii) == 3


def test_when_every_choice_fails_the_search_tune_says_so_in_words(tmp_path, capsys, monkeypatch):
    """The search finding each chosen gain unstable (forced here: it stops at a radius of 0.5)
    ends in words with exit 1, not a traceback, and the same gains are never searched twice."""
    from flexarm.tuning import synthesis
    real, searched = search.worst_case, []

    def failing(lin, gains, region, stop_at=None, seed=0):
        searched.append(gains)
        return real(lin, gains, region, stop_at=0.5, seed=seed)

    monkeypatch.setattr(synthesis.search, "worst_case", failing)
    spec = ROOT / "robot_specs" / "canterbury_arm.yaml"
    assert main(["tune", str(spec), "-o", str(tmp_path / "t.yaml")]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and "the search found each of" in err and "unstable somewhere in" in err
    assert not (tmp_path / "t.yaml").exists()
    assert 1 <= len(searched) <= synthesis.SEARCH_ROUNDS


def test_an_empty_certificate_is_an_error_not_a_pass():
    from flexarm.tuning.certificate import Certificate, CertificateError
    empty = Certificate([], [], [1.0], 200.0)
    with pytest.raises(CertificateError):
        empty.certified
    with pytest.raises(CertificateError):
        empty.worst
