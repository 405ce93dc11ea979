"""The mechanism gate's parts: probe followers, the phase oracle, metrics, premise rules, stage."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pact.common.errors import PactError
from pact.common.results import TrialResult, TrialSpec
from pact.control.loop import run_episode
from pact.control.recorder import EpisodeRecorder
from pact.experiment.agents import PhaseOracleGains, ScriptedAgent
from pact.experiment.mechanism import parse_follower
from pact.reporting.mechanism import premise_checks
from sim.config import HumanConfig, SimConfig
from sim.env import TransportEnv
from sim.task import DIRECTION_VECTORS

ROOT = Path(__file__).resolve().parents[2]


def _episode(kind: str, direction: str = "left", seed: int = 5, oracle: bool = False, **plan):
    env = TransportEnv(dataclasses.asdict(SimConfig()), dataclasses.asdict(HumanConfig()),
                       render=False)
    recorder = EpisodeRecorder(frames=False)
    try:
        agent = ScriptedAgent.at_fixed_gains(kind, env, "high", **plan)
        if oracle:
            agent = PhaseOracleGains(agent, env)
        result = run_episode(env, agent, TrialSpec(0, direction, seed), recorder)
        controller = agent.inner.controller if oracle else agent.controller
        onset = env.partner.timeline.push_onset
    finally:
        env.close()
    return result, recorder.trace_arrays(), controller, onset


def test_follower_names_parse_and_bad_ones_are_named():
    assert parse_follower("expert") == ("expert", {})
    assert parse_follower("late_0.5s") == ("expert", {"lateness_s": 0.5})
    assert parse_follower("wrong_1s") == ("wrong_then_correct", {"wrong_for_s": 1.0})
    assert parse_follower("hold_2s") == ("expert", {"still_after_onset_s": 2.0})
    assert parse_follower("misread_15cm") == ("terminal_misread", {"misread_return_m": 0.15})
    with pytest.raises(PactError, match="'slow'"):
        parse_follower("slow")
    with pytest.raises(PactError, match="'misread_1.5cm'"):
        parse_follower("misread_1.5cm")


def test_a_follower_held_after_the_onset_commits_no_earlier_than_it():
    _, _, held, onset = _episode("expert", still_after_onset_s=2.0)
    _, _, on_time, _ = _episode("expert")
    assert on_time.committed_at < onset + 2.0 <= held.committed_at < onset + 2.0 + 0.05
    assert held.committed_direction == on_time.committed_direction == "left"


def test_a_late_follower_commits_lateness_after_the_on_time_one():
    _, _, on_time, _ = _episode("expert")
    _, _, late, _ = _episode("expert", lateness_s=0.5)
    assert late.committed_direction == on_time.committed_direction == "left"
    assert late.committed_at - on_time.committed_at == pytest.approx(0.5, abs=1.5 / 30)


def test_wrong_then_correct_goes_the_wrong_way_first_then_follows():
    result, trace, controller, _ = _episode("wrong_then_correct", wrong_for_s=0.5)
    assert controller._corrected_from < 0  # it had driven against the lead when it turned
    u = DIRECTION_VECTORS["left"]
    along = (trace["box_position"] - trace["box_position"][0]) @ u
    committed = round(controller.committed_at * 30)
    wrong_phase = along[committed:committed + 15]  # 0.5 s: the partner had moved the box ...
    peak = int(wrong_phase.argmax())
    assert wrong_phase[peak:].min() < wrong_phase[peak] - 3e-3  # ... the robot pulls it back
    assert result.box_displacement > 0.1  # then it followed the partner


def test_the_phase_oracle_is_compliant_exactly_while_the_direction_is_open():
    from sim.task import Phase

    _, trace, _, _ = _episode("expert", oracle=True)
    alpha, phase = trace["alpha"], trace["phase"]
    determination = np.flatnonzero(phase == int(Phase.DETERMINATION))
    assert alpha[: determination[0]].min() == 1.0  # stiff until the partner leads
    assert alpha[determination[-1]] < alpha[determination[0]]  # heading to low while open
    assert np.max(np.abs(np.diff(alpha))) <= 17 * 0.005 + 1e-6  # slew-limited (float32 rows)
    transport = np.flatnonzero(phase == int(Phase.TRANSPORT))
    assert alpha[transport[-1]] > alpha[transport[0]]  # stiff again once the box moves


def _rows(name: str, outcomes: list[tuple[bool, str | None]], sag: float = 0.0):
    return [{"condition": name, "seed": i, "metrics": {"pause_sag_mm": sag + 0.1 * (i % 3),
                                                       "carry_deflection_mm": 1.0,
                                                       "time_to_target_s": 2.0},
             **TrialResult(i, ("right", "forward", "left", "backward")[i % 4], i, ok,
                           reason).to_json()} for i, (ok, reason) in enumerate(outcomes)]


def test_premise_rules_decide_from_the_rows():
    n = 16
    rows = {
        "late_0.5s@high": _rows("late_0.5s@high",
                                [(False, "torque_limit")] * 12 + [(True, None)] * 4),
        "late_0.5s@low": _rows("late_0.5s@low", [(True, None)] * n),
        "late_0.5s@oracle": _rows("late_0.5s@oracle", [(True, None)] * n),
        "expert@low": _rows("expert@low", [(True, None)] * n, sag=3.0),
        "expert@high": _rows("expert@high", [(True, None)] * n, sag=0.0),
        "expert@oracle": _rows("expert@oracle", [(True, None)] * (n - 1) + [(False, "drop")]),
    }
    trials = {k: [TrialResult.from_json({a: b for a, b in r.items()
                                         if a not in ("condition", "metrics")}, k) for r in v]
              for k, v in rows.items()}
    conditions = [{"name": k, "follower": k.split("@")[0], "gains": k.split("@")[1]}
                  for k in rows]
    checks = premise_checks(conditions, trials, rows)
    assert checks["stiff_plan_error_fails_more"]["passed"]
    assert checks["compliance_costs"]["measurable"] == ["pause_sag_mm"]
    oracle = {i["follower"]: i["passed"] for i in checks["oracle_at_least_best_fixed"]["items"]}
    assert oracle == {"late_0.5s": True, "expert": False}  # 15 < 16: the rule is strict
    late = checks["late_follower_backward_like_others"]["items"]
    assert {i["condition"]: i["passed"] for i in late} == {
        "late_0.5s@high": True, "late_0.5s@low": True, "late_0.5s@oracle": True}


def test_the_command_writes_the_table_the_checks_and_the_plot(tmp_path):
    env = {**os.environ, "WANDB_MODE": "offline", "MPLBACKEND": "Agg"}
    out = subprocess.run(
        [sys.executable, "-m", "pact.mechanism", "+exp=mechanism", "preset=smoke",
         f"paths.output_dir={tmp_path}", "mechanism.trials_per_direction=1",
         "mechanism.followers=[expert,wrong_0.5s]", "mechanism.gains=[low,oracle]",
         "mechanism.directions=[left,backward]", "mechanism.num_workers=1"],
        cwd=ROOT, capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    run_dir = next((tmp_path / "runs" / "smoke").glob("mechanism_*"))
    result = json.loads((run_dir / "mechanism.json").read_text())
    assert len(result["rows"]) == 2 * 2 * 2
    assert set(result["checks"]) == {"stiff_plan_error_fails_more", "compliance_costs",
                                     "oracle_at_least_best_fixed",
                                     "late_follower_backward_like_others",
                                     # harness v4's (issue 41)
                                     "plan_error_can_end_trial",
                                     "compliant_holds_after_misread"}
    assert "| wrong_0.5s@oracle |" in (run_dir / "mechanism.md").read_text()
    assert (run_dir / "mechanism.png").stat().st_size > 10_000

    report = subprocess.run(  # the report picks the gate up (nothing else exists: all "missing")
        [sys.executable, "-m", "pact.report", "preset=smoke", f"paths.output_dir={tmp_path}",
         "report.video=false"], cwd=ROOT, capture_output=True, text=True, env=env, timeout=600)
    assert report.returncode == 0, report.stderr[-3000:]
    text = (tmp_path / "report" / "smoke" / "report.md").read_text()
    assert "## Mechanism gate" in text and "| expert@low |" in text
    assert (tmp_path / "report" / "smoke" / "mechanism.png").is_file()
