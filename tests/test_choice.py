"""`flexarm tune --law lqg` and `--law auto`.

Expected values come from the runs themselves and from independent re-runs: the kept scenario
simulated again here (its verdict and settling, not the table's word for it), each row's
certificate searched again from its own scenario (flexarm verify's controller_certificate), and
the rule of flexarm.tuning.choice (settled within the torque limits first, then the settle time,
the residual, the largest torque, then the candidates' order) on hand-made rows."""
from __future__ import annotations

import json

import pytest

from helpers import ROOT, model_of
from flexarm.cli import main
from flexarm.sim.run import simulate
from flexarm.sim.setup import last_move_end
from flexarm.spec.scenario import load_scenario, load_scenario_text
from flexarm.tuning import choice
from flexarm.verify.controller import controller_certificate


def test_the_rule_prefers_settled_within_limits_then_time_error_torque():
    def row(settled=True, t=0.5, e=1e-3, tau=1.0, limits=True, error=None):
        return {"settled": settled, "settle_time_s": t, "residual_position_error_m": e,
                "max_torque_nm": tau, "within_torque_limits": limits, "error": error}
    assert choice.choose([row(t=0.8), row(t=0.4)]) == 1
    assert choice.choose([row(e=2e-3), row(e=1e-3)]) == 1
    assert choice.choose([row(tau=3.0), row(tau=2.0)]) == 1
    assert choice.choose([row(), row()]) == 0                      # a tie: the first
    assert choice.choose([row(limits=False, t=0.1), row(t=0.9)]) == 1
    assert choice.choose([row(error="stopped", t=0.1), row(t=0.9)]) == 1
    assert choice.choose([row(settled=False), row(settled=False)]) is None
    assert choice.choose([row(t=1.5), row(t=1.2)]) is None                # both too late
    assert choice.choose([row(t=1.5), row(t=1.2)], settle_limit=2.0) == 1


def test_tune_law_lqg_writes_a_scenario_that_runs_its_certified_schedule(tmp_path, capsys):
    spec = ROOT / "robot_specs" / "two_link_flexible.yaml"
    out, js = tmp_path / "lqg.yaml", tmp_path / "lqg.json"
    assert main(["tune", str(spec), "--law", "lqg", "-o", str(out), "--json", str(js), "-q"]) == 0
    text = capsys.readouterr().out
    assert "elastic-state feedback" in text and "no passivity argument" in text
    report = json.loads(js.read_text())
    assert report["mode"] == "lqg" and report["certificate"]["certified"]
    scenario = load_scenario(out)
    assert scenario.controller.mode == "lqg"
    assert scenario.controller.lqg.bandwidth == report["lqg"]["bandwidth"]
    model = model_of("two_link_flexible")
    # the certificate again, from the written scenario, by verify's search
    again = controller_certificate(model.spec, model, scenario)
    assert again["passed"]
    assert again["certificate"]["max_spectral_radius"] == report["certificate"]["max_spectral_radius"]
    run = simulate(model, scenario, "c")
    assert run.verdict.kind == "settled", run.verdict.line()


@pytest.fixture(scope="module")
def auto_two_link(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("auto")
    out, js = tmp / "kept.yaml", tmp / "auto.json"
    code = main(["tune", str(ROOT / "robot_specs" / "two_link_flexible.yaml"), "--law", "auto",
                 "--workers", "1", "-o", str(out), "--json", str(js), "-q"])
    return code, out, json.loads(js.read_text())


def test_auto_tries_every_law_and_shaper_and_keeps_the_rule_s_choice(auto_two_link):
    code, out, report = auto_two_link
    assert code == 0
    rows = report["candidates"]
    assert [(r["law"], r["shaper"]) for r in rows] == list(choice.CANDIDATES)
    assert report["chosen"] == choice.choose(rows)
    kept = rows[report["chosen"]]
    assert kept["certified"] and kept["settled"] and kept["within_torque_limits"]
    # the kept scenario, simulated again: it settles, within 1 s of the motion's end
    model = model_of("two_link_flexible")
    run = simulate(model, load_scenario(out), "c")
    assert run.verdict.kind == "settled", run.verdict.line()
    assert max(0.0, run.verdict.t - last_move_end(run.setup)) <= 1.0
    assert load_scenario(out).controller.mode == kept["law"]


def test_auto_refuses_a_shaper_of_its_own_in_words(tmp_path, capsys):
    spec = ROOT / "robot_specs" / "two_link_flexible.yaml"
    assert main(["tune", str(spec), "--law", "auto", "--shaper", "ei"]) == 2
    assert "--law auto tries every law unshaped and with an EI shaper" in capsys.readouterr().err


def test_workers_without_auto_is_refused(capsys):
    spec = ROOT / "robot_specs" / "two_link_flexible.yaml"
    assert main(["tune", str(spec), "--law", "fixed", "--workers", "2"]) == 2
    assert "--workers and --dask run the candidates of --law auto" in capsys.readouterr().err


def test_auto_says_in_words_when_no_law_settles_and_keeps_none(tmp_path, capsys):
    """A tolerance no run can meet (1e-12 m): every candidate is out, the exit code is 1, the
    message gives each one's reason and the rates it tried, and no scenario is written."""
    from flexarm.tuning.report import default_scenario_text
    model = model_of("two_link_flexible")
    base = tmp_path / "strict.yaml"
    base.write_text(default_scenario_text(model) + "settle_tolerance: [1.0e-12, 1.0e-12]\n")
    out, js = tmp_path / "kept.yaml", tmp_path / "auto.json"
    code = main(["tune", str(ROOT / "robot_specs" / "two_link_flexible.yaml"), "--law", "auto",
                 "--scenario", str(base), "--workers", "1", "-o", str(out), "--json", str(js), "-q"])
    err = capsys.readouterr().err
    assert code == 1 and not out.exists()
    assert "no law settles on two_link_flexible at 200 Hz" in err and "Traceback" not in err
    assert all(f"{law}/{shaper}:" in err for law, shaper in choice.CANDIDATES)
    assert "(nor at 400 or 1000 Hz)" in err
    report = json.loads(js.read_text())
    assert report["chosen"] is None and "no law settles" in report["error"]
