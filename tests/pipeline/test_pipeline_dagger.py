"""The pipeline's DAgger rounds (``pipeline.dagger_rounds``, issue 15).

The plan is checked on the composed config (which stage reads which runs, stores and starting
weights); then the real CLI runs one round end to end on fake trials (no physics: the stages'
plumbing, not the policy's quality) and a second run skips every stage.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import fake_trials

from pact.experiment.pipeline import STAGES, plan

ROOT = Path(__file__).resolve().parents[2]
DATA_TESTS = ROOT / "tests" / "data"


def _by_name(planned):
    return {step.name: list(step.overrides) for step in planned}


def test_without_rounds_the_plan_is_the_papers_pipeline(tmp_path):
    planned = plan(["preset=smoke", f"paths.output_dir={tmp_path}"],
                   [s.name for s in STAGES if s.name != "eval_oracle"])
    assert [s.name for s in planned] == ["collect", "train_proposed", "train_factr", "calibrate",
                                         "eval_proposed", "eval_ablation", "eval_factr", "report"]
    assert all(not step.overrides for step in planned)


def test_each_round_reads_the_previous_rounds_policy_and_every_store_so_far(tmp_path):
    runs = (tmp_path / "runs").resolve()
    planned = plan(["preset=smoke", f"paths.output_dir={tmp_path}", "pipeline.dagger_rounds=2",
                    "pipeline.dagger_steps=7"], [s.name for s in STAGES])
    names = [s.name for s in planned]
    assert names == ["collect", "train_proposed", "collect_dagger1", "train_dagger1",
                     "collect_dagger2", "train_dagger2", "train_factr", "calibrate",
                     "eval_proposed", "eval_ablation", "eval_factr", "eval_oracle", "report"]
    steps = _by_name(planned)
    assert steps["collect"] == steps["train_proposed"] == []
    assert steps["collect_dagger1"] == ["data.name=smoke_dagger1", "data.dagger.policy=auto",
                                        "data.dagger.round=1", f"paths.runs_dir={runs}"]
    assert f"paths.runs_dir={runs}_dagger1" in steps["collect_dagger2"]
    assert steps["train_dagger1"] == [
        f"paths.runs_dir={runs}_dagger1", "data.aggregate=[smoke_dagger1]",
        f"trainer.init_from={runs}/smoke/train_proposed/policy", "trainer.max_steps=7"]
    assert steps["train_dagger2"][:3] == [
        f"paths.runs_dir={runs}_dagger2", "data.aggregate=[smoke_dagger1,smoke_dagger2]",
        f"trainer.init_from={runs}_dagger1/smoke/train_proposed/policy"]
    for name in ("train_factr", "calibrate", "eval_proposed", "eval_oracle", "report"):
        assert steps[name] == [f"paths.runs_dir={runs}_dagger2",
                               "data.aggregate=[smoke_dagger1,smoke_dagger2]"], name


def test_rounds_without_dagger_steps_train_from_scratch(tmp_path):
    steps = _by_name(plan(["preset=smoke", f"paths.output_dir={tmp_path}",
                           "pipeline.dagger_rounds=1"], ["train_dagger"]))
    assert not any(o.startswith(("trainer.init_from", "trainer.max_steps"))
                   for o in steps["train_dagger1"])


def test_first_steps_shortens_only_a_first_training_that_rounds_follow(tmp_path):
    """pipeline.first_steps: the driver of round 1 trains that many steps; FACTR and the
    rounds keep theirs; without rounds the first training is the evaluated one and keeps
    trainer.max_steps."""
    base = ["preset=smoke", f"paths.output_dir={tmp_path}", "pipeline.first_steps=5"]
    wanted = [s.name for s in STAGES]
    steps = _by_name(plan([*base, "pipeline.dagger_rounds=1", "pipeline.dagger_steps=7"], wanted))
    assert steps["train_proposed"] == ["trainer.max_steps=5"]
    assert "trainer.max_steps=7" in steps["train_dagger1"]
    assert not any(o.startswith("trainer.max_steps") for o in steps["train_factr"])
    assert _by_name(plan(base, wanted))["train_proposed"] == []


def _pipeline(out: Path) -> subprocess.CompletedProcess:
    env = fake_trials.environment({**os.environ, "WANDB_MODE": "offline", "MPLBACKEND": "Agg"})
    overrides = ["preset=smoke", f"paths.output_dir={out}", "logger=none", "data.num_workers=0",
                 "data.progress=false", "trainer.max_steps=2", "trainer.val_check_interval=2",
                 "trainer.limit_val_batches=1", "pipeline.dagger_rounds=1",
                 "pipeline.dagger_steps=3",
                 "pipeline.stages=[collect,train_proposed,collect_dagger,train_dagger]"]
    return subprocess.run([sys.executable, "-m", "pact.pipeline", *overrides], cwd=ROOT,
                          capture_output=True, text=True, env=env, timeout=600)


def test_one_round_runs_end_to_end_and_a_second_run_skips_it(tmp_path):
    first = _pipeline(tmp_path)
    assert first.returncode == 0, first.stderr[-3000:]
    first_policy = tmp_path / "runs" / "smoke" / "train_proposed" / "policy"
    tuned = tmp_path / "runs_dagger1" / "smoke" / "train_proposed"
    record = json.loads((tuned / "policy" / "train.json").read_text())
    assert record["steps"] == 3  # pipeline.dagger_steps, not the preset's trainer.max_steps
    config = json.loads((tuned / "run.json").read_text())["config"]
    assert Path(config["trainer"]["init_from"]) == first_policy.resolve()
    assert config["data"]["aggregate"] == ["smoke_dagger1"]
    manifest = json.loads((tmp_path / "data" / "smoke_dagger1" / "manifest.json").read_text())
    assert len(manifest["episodes"]) == 16  # the expert store's plan, re-run with the policy
    second = _pipeline(tmp_path)
    assert second.returncode == 0, second.stderr[-3000:]
    rows = dict(re.findall(r"│ (\w+)\s+│ ([^│]+?)\s+│", second.stdout))
    assert set(rows) == {"collect", "train_proposed", "collect_dagger1", "train_dagger1"}
    assert set(rows.values()) == {"skipped (up to date)"}, rows


def test_the_signal_sweep_reads_the_small_presets_last_round(tmp_path):
    """The sweep jobs (jobs/claim.sh, jobs/signals.sh) run after the quickstart on its final
    policies: the fixed overrides of jobs/sweep_lib.sh, which both source, name the runs and
    stores the pipeline's last DAgger round wrote."""
    from pact.experiment.pipeline import compose_stage, round_overrides

    script = (ROOT / "jobs" / "sweep_lib.sh").read_text()
    last_round = re.search(r"^last_round=\((.+)\)$", script, re.MULTILINE)
    assert last_round, "jobs/sweep_lib.sh no longer sets last_round"
    for job in ("claim.sh", "signals.sh"):
        assert 'source "$(dirname "$0")/sweep_lib.sh"' in (ROOT / "jobs" / job).read_text(), job
    base_overrides = ["preset=small", f"paths.output_dir={tmp_path}"]
    base = compose_stage(base_overrides, None)
    expected = compose_stage([*base_overrides, *round_overrides(
        base, int(base.pipeline.dagger_rounds))], None)
    script_cfg = compose_stage([*base_overrides, *re.findall(r"'([^']+)'", last_round.group(1))],
                               None)
    for cfg in (expected, script_cfg):
        assert Path(cfg.paths.runs_dir).resolve() == tmp_path.resolve() / "runs_dagger1"
    assert list(script_cfg.data.aggregate) == list(expected.data.aggregate) == ["small_dagger1"]
