"""Closed-loop calibration (``calibrate.mode=closed_loop``) and the offline fit diagnosis.

Real stages on the session's smoke store and tiny policy: the closed-loop mode runs the policy's
own harness trials on seeds disjoint from the demonstrations' and the evaluation's, applies the
paper's rule and records per-phase statistics; a clashing seed range is refused naming the key;
``pact.diagnose`` writes train / validation L1 of the prior mean.
"""

from __future__ import annotations

import json
import shutil

import pytest
from reliability_utils import SMOKE_STORE, run_pact

# A module-scoped fixture: under pytest-xdist its tests share one worker, so it is built
# once (jobs/test.sh: --dist loadgroup)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("test_calibration_modes")]
SHORT = ["+exp=proposed", "sim.episode_steps=150", "calibrate.num_episodes=2"]
CLOSED_LOOP_FILE = "calibration_action_deviation_closed_loop.json"  # beside the paper's file


def _policy_copy(tiny_policy_dir, tmp_path):
    target = tmp_path / "policy"
    shutil.copytree(tiny_policy_dir, target)
    (target / "calibration.json").unlink()
    return target


def test_closed_loop_calibration_runs_the_policys_own_trials(smoke_store, tiny_policy_dir,
                                                               tmp_path):
    policy = _policy_copy(tiny_policy_dir, tmp_path)
    result = run_pact("calibrate", *SMOKE_STORE, *SHORT, f"paths.output_dir={smoke_store}",
                      f"policy={policy}", "calibrate.mode=closed_loop")
    assert result.returncode == 0, result.stderr[-3000:]
    assert not (policy / "calibration.json").exists()  # the paper's offline file: not this one
    calibration = json.loads((policy / CLOSED_LOOP_FILE).read_text())
    assert calibration["mode"] == "closed_loop"
    assert len(calibration["episodes"]) == 2
    seeds = [int(name.rsplit("_", 1)[1]) for name in calibration["episodes"]]
    assert seeds == [900_000, 900_001]  # calibrate.seed_offset + 1000 seed + i
    minima = [min(t) for t in calibration["traces"].values()]
    maxima = [max(t) for t in calibration["traces"].values()]
    # The paper's rule with the smoke preset's margins (0 / 0: a tiny policy barely varies).
    assert calibration["min_margin"] == 0.0 and calibration["max_margin"] == 0.0
    assert calibration["sigma_min"] == pytest.approx(sum(minima) / 2)
    assert calibration["sigma_max"] == pytest.approx(sum(maxima) / 2)
    phases = calibration["per_phase"]
    assert "approach" in phases and all(v["count"] > 0 for v in phases.values())
    assert sum(v["count"] for v in phases.values()) == sum(len(t) for t in
                                                           calibration["traces"].values())


def test_force_heuristic_calibrates_its_own_signal_on_the_same_seeds_and_evaluates(
        smoke_store, tiny_policy_dir, tmp_path):
    import numpy as np

    target = tmp_path / "policy"
    shutil.copytree(tiny_policy_dir, target)  # keeps the paper's calibration.json
    paper_file = (target / "calibration.json").read_text()
    force = ["+exp=force", "sim.episode_steps=150", "calibrate.num_episodes=2",
             "calibrate.mode=closed_loop", f"policy={target}"]
    result = run_pact("calibrate", *SMOKE_STORE, *force, f"paths.output_dir={smoke_store}")
    assert result.returncode == 0, result.stderr[-3000:]
    calibration = json.loads((target / "calibration_external_torque_closed_loop.json").read_text())
    assert (target / "calibration.json").read_text() == paper_file  # its own file
    seeds = [int(name.rsplit("_", 1)[1]) for name in calibration["episodes"]]
    assert seeds == [900_000, 900_001]  # the seeds Proposed's closed-loop calibration uses
    # The traces are the smoothed ||tau_ext|| in N m: zeroed at the start (the first event, the
    # EMA's start, is the minimum), rising once the box is held.
    assert calibration["sigma_min"] == pytest.approx(0.0, abs=0.05)
    assert calibration["sigma_max"] > 0.3
    result = run_pact("eval", *force, "preset=smoke", "logger=none", "eval.num_workers=1",
                      "eval.trials_per_direction=1", "eval.directions=[right]",
                      "sim.episode_steps=150", f"paths.output_dir={tmp_path}")
    assert result.returncode == 0, result.stderr[-3000:]
    (run,) = (tmp_path / "runs").glob("*/eval_force")
    results = json.loads((run / "results.json").read_text())
    assert results["calibration"]["sigma_max"] == pytest.approx(calibration["sigma_max"])
    trace = np.load(run / "traces" / "trial_000.npz")
    alpha = trace["alpha"]
    # <= 17 ticks a step, slew-limited; the trace stores alpha as float32 (about 1e-8 at 0.1)
    assert np.abs(np.diff(alpha)).max() <= 17 * 0.005 + 1e-6


@pytest.mark.parametrize(("exp", "written"), [
    ("proposed", CLOSED_LOOP_FILE),
    ("force", "calibration_external_torque_closed_loop.json"),  # the heuristic: same guard
])
def test_closed_loop_seeds_that_clash_with_the_evaluation_are_refused(smoke_store,
                                                                      tiny_policy_dir, tmp_path,
                                                                      exp, written):
    policy = _policy_copy(tiny_policy_dir, tmp_path)
    result = run_pact("calibrate", *SMOKE_STORE, *SHORT[1:], f"+exp={exp}",
                      f"paths.output_dir={smoke_store}", f"policy={policy}",
                      "calibrate.mode=closed_loop", "calibrate.seed_offset=100000")
    assert result.returncode == 1
    assert "calibrate.seed_offset=100000" in result.stderr and "eval seeds" in result.stderr
    assert not (policy / written).exists()


def test_diagnose_writes_train_and_validation_fit(smoke_store, tiny_policy_dir, tmp_path):
    policy = _policy_copy(tiny_policy_dir, tmp_path)
    result = run_pact("diagnose", *SMOKE_STORE, f"paths.output_dir={smoke_store}",
                      f"policy={policy}", "diagnose.stride=25")
    assert result.returncode == 0, result.stderr[-3000:]
    report = json.loads((policy / "diagnose.json").read_text())
    for split in ("train", "val"):
        assert report[split]["windows"] > 0
        assert report[split]["l1_rad@0"] > 0 and report[split]["sigma_median_rad"] > 0
    assert "| train |" in result.stdout


def test_phase_oracle_eval_drives_the_policy_at_gains_from_the_true_phase(tiny_policy_dir,
                                                                          tmp_path):
    import numpy as np

    policy = _policy_copy(tiny_policy_dir, tmp_path)
    # Thresholds that put any spread at sigma_norm 1: the adaptive gains go to the low profile
    # at the first inference; the oracle's are high until the partner leads (and its fixed
    # medium controller, whose gains it replaces, is never at alpha 1 either).
    (policy / "calibration.json").write_text(json.dumps({"sigma_min": 0.0, "sigma_max": 1e-9}))
    runs = {}
    for exp in ("oracle", "proposed"):
        result = run_pact("eval", f"+exp={exp}", "preset=smoke", "logger=none",
                          f"policy={policy}", "eval.trials_per_direction=1",
                          "eval.directions=[right]", "eval.num_workers=1",
                          f"paths.output_dir={tmp_path}")
        assert result.returncode == 0, result.stderr[-3000:]
        (run,) = (tmp_path / "runs").glob(f"*/eval_{exp}")
        runs[exp] = np.load(run / "traces" / "trial_000.npz")
    approach = runs["oracle"]["phase"] == 0  # before the partner leads: not ambiguous
    assert np.all(runs["oracle"]["alpha"][approach] == 1.0)
    assert runs["proposed"]["alpha"][approach][-1] == 0.0  # the sampled spread's gains differ
