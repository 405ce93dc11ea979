"""``python -m pact.eval +exp=expert``: the scripted expert, hold and wrong in the harness."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def eval_cli(out: Path, *overrides: str) -> dict:
    env = {**os.environ, "WANDB_MODE": "offline"}
    result = subprocess.run(
        [sys.executable, "-m", "pact.eval", "+exp=expert", "preset=smoke", "logger=none",
         "eval.trials_per_direction=1", "eval.render=false", *overrides,
         f"paths.output_dir={out}"],
        cwd=ROOT, capture_output=True, text=True, env=env, timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    (run,) = (out / "runs" / "smoke").glob("eval_*")  # named by the policy and its gains
    return {**json.loads((run / "results.json").read_text()), "dir": run.name}


def test_expert_succeeds_at_low_stiffness(tmp_path: Path) -> None:
    results = eval_cli(tmp_path, "controller=fixed_low")
    assert results["dir"] == "eval_expert_fixed_low"
    assert results["average"]["trials"] == 4
    assert results["average"]["successes"] == 4, results["failure_reasons"]
    assert set(results["by_direction"]) == {"right", "forward", "left", "backward"}


@pytest.mark.parametrize("policy", ["hold", "wrong"])
def test_hold_and_wrong_fail_for_physical_reasons(policy: str, tmp_path: Path) -> None:
    results = eval_cli(tmp_path, f"policy={policy}")
    assert results["dir"] == f"eval_{policy}_fixed_high"  # conf/exp/expert.yaml's gains
    assert results["average"]["successes"] == 0
    reasons = {t["failure_reason"] for t in results["trials"]}
    assert reasons <= {"torque_limit", "wrong_direction", "drop", "partner_released", "timeout"}
    assert reasons - {"timeout"}, "at least one failure must come from the physics"


def test_adaptive_controller_refused_for_scripted_policy(tmp_path: Path) -> None:
    env = {**os.environ, "WANDB_MODE": "offline"}
    result = subprocess.run(
        [sys.executable, "-m", "pact.eval", "+exp=expert", "preset=smoke", "controller=adaptive",
         f"paths.output_dir={tmp_path}"],
        cwd=ROOT, capture_output=True, text=True, env=env, timeout=120,
    )
    assert result.returncode == 1
    assert "controller=fixed_low|fixed_medium|fixed_high" in result.stderr
