"""Killed part way, re-run, same artefacts: collect, eval and train (SIGKILL to the subprocess).

The uninterrupted run and the killed + resumed run are separate processes, so the equality of
their artefacts is also the determinism check (same seed -> same dataset bytes, same results).
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
from collections.abc import Callable
from pathlib import Path

import pytest
from reliability_utils import FAST_SIM, PYTHON, REPO, SMOKE_STORE, run_pact, subprocess_env
from runtimes import on_reference_runtime
from waiting import wait_until

# A module-scoped fixture: under pytest-xdist its tests share one worker, so it is built
# once (jobs/test.sh: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("test_reliability_resume")


def kill_when(verb: str, overrides: list[str], ready: Callable[[], bool],
              timeout: float = 120) -> None:
    """Start ``python -m pact.<verb>``, SIGKILL it as soon as ``ready()``; it must not finish."""
    process = subprocess.Popen([PYTHON, "-m", f"pact.{verb}", *on_reference_runtime(overrides)],
                               cwd=REPO,
                               env=subprocess_env(), stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
    try:
        wait_until(ready, timeout, f"pact.{verb} to reach its kill point", process=process,
                   details=lambda: (process.stderr.read()[-2000:]
                                    if process.poll() is not None else ""))
        process.send_signal(signal.SIGKILL)
    finally:
        process.wait(timeout=30)
        process.stderr.close()
    assert process.returncode == -signal.SIGKILL


def store_files(store: Path) -> dict[str, bytes]:
    """Everything that must be byte-identical: manifest, stats and every episode file."""
    names = ["manifest.json", "stats.json", *sorted(p.name for p in store.glob("*.zip"))]
    return {name: (store / name).read_bytes() for name in names}


def test_killed_collect_resumes_to_the_uninterrupted_bytes(smoke_store: Path, tmp_path: Path):
    store = tmp_path / "data" / "smoke"
    overrides = [*SMOKE_STORE, f"paths.output_dir={tmp_path}"]
    kill_when("collect", overrides, lambda: any(store.glob("*.zip")))
    listed = json.loads((store / "manifest.json").read_text())
    assert not listed["complete"] and len(listed["episodes"]) < listed["planned_episodes"]

    result = run_pact("collect", *overrides)
    assert result.returncode == 0, result.stderr[-3000:]
    assert not list(store.glob(".*.tmp-*")), "a temporary file of the killed run survived"
    expected = store_files(smoke_store / "data" / "smoke")
    assert len(expected) == 2 + 4
    assert store_files(store) == expected


EVAL_TRIALS = ["eval.trials_per_direction=2", "sim.episode_steps=75", "eval.num_workers=1",
               "eval.render=false", "+eval.faults.torque_nan=0.05",
               "+eval.faults.dropped_frame=0.05", "+eval.faults.inference_error=0.1",
               "+eval.faults.torque_burst=0.03"]
OUTCOME_KEYS = ("index", "direction", "seed", "success", "failure_reason", "box_displacement",
                "box_displacement_xyz", "steps", "events", "faults_injected",
                "peak_abs_external_torque")


def outcomes(results_path: Path) -> list[dict]:
    results = json.loads(results_path.read_text())
    return [{k: t[k] for k in OUTCOME_KEYS} for t in results["trials"]]


def test_killed_eval_resumes_to_the_uninterrupted_results(tiny_policy_dir: Path, tmp_path: Path):
    """A faulted learned-policy smoke eval: kill after its first trial, re-run, compare."""
    common = ["preset=smoke", "+exp=proposed", f"policy={tiny_policy_dir}", "logger=none",
              *FAST_SIM, *EVAL_TRIALS]
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    result = run_pact("eval", *common, f"paths.output_dir={whole}")
    assert result.returncode == 0, result.stderr[-3000:]
    whole_results = whole / "runs" / "smoke" / "eval_proposed" / "results.json"

    trials = killed / "runs" / "smoke" / "eval_proposed" / "trials"
    kill_when("eval", [*common, f"paths.output_dir={killed}"],
              lambda: (trials / "trial_000.json").exists())
    finished = sorted(p.name for p in trials.glob("trial_*.json"))
    assert 1 <= len(finished) < 8 and not (trials.parent / "results.json").exists()

    result = run_pact("eval", *common, f"paths.output_dir={killed}")
    assert result.returncode == 0, result.stderr[-3000:]
    assert f"{len(finished)} already done" in result.stderr + result.stdout
    resumed = outcomes(trials.parent / "results.json")
    expected = outcomes(whole_results)
    assert len(expected) == 8 and sum(sum(t["faults_injected"].values()) for t in expected) > 0
    assert resumed == expected


TRAIN = ["preset=smoke", "+exp=proposed", "data.directions=[right]", "logger=none",
         "trainer.max_steps=30", "trainer.checkpoint_every_n_steps=10",
         "trainer.val_check_interval=30", "trainer.plot_samples=false",
         # Dropout on (smoke turns it off) so that its masks must replay too; crops are on.
         "model.dropout=0.1", "data.augment.enabled=true"]


@pytest.fixture(scope="module")
def train_runs(smoke_store: Path, tmp_path_factory) -> dict[str, Path]:
    """An uninterrupted 30-step smoke train, and one killed after its first checkpoint + re-run."""
    tmp_path = tmp_path_factory.mktemp("train")
    data = f"paths.data_dir={smoke_store / 'data'}"
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    result = run_pact("train", *TRAIN, data, f"paths.output_dir={whole}")
    assert result.returncode == 0, result.stderr[-3000:]

    run_dir = killed / "runs" / "smoke" / "train_proposed"
    kill_when("train", [*TRAIN, data, f"paths.output_dir={killed}"],
              lambda: (run_dir / "checkpoints" / "last.ckpt").exists())
    assert not (run_dir / "policy").exists()
    resumed = run_pact("train", *TRAIN, data, f"paths.output_dir={killed}")
    assert resumed.returncode == 0, resumed.stderr[-3000:]
    return {"whole": whole / "runs" / "smoke" / "train_proposed", "killed": run_dir,
            "data": data}


def test_killed_train_resumes_from_its_last_checkpoint(train_runs):
    run_dir = train_runs["killed"]
    info = json.loads((run_dir / "policy" / "train.json").read_text())
    assert info["resumed_from"] == str(run_dir / "checkpoints" / "last.ckpt")
    assert info["steps"] == 30
    reference = json.loads((train_runs["whole"] / "policy" / "train.json").read_text())
    assert info["config_hash"] == reference["config_hash"] and reference["resumed_from"] is None


def test_resumed_training_ends_on_the_uninterrupted_weights(train_runs):
    """Bit-exact: the stream sampler, per-draw crops and per-step dropout/eps all replay."""
    from safetensors.torch import load_file

    reference = load_file(str(train_runs["whole"] / "policy" / "model.safetensors"))
    resumed = load_file(str(train_runs["killed"] / "policy" / "model.safetensors"))
    assert reference.keys() == resumed.keys()
    differing = [k for k in reference if not (reference[k] == resumed[k]).all()]
    assert not differing, f"resumed weights differ from the uninterrupted run's in {differing}"


def test_a_checkpoint_half_written_by_a_kill_is_passed_over(train_runs, tmp_path: Path):
    """Killed while writing: the newest checkpoints are truncated; resume from an older one."""
    from safetensors.torch import load_file

    killed_root = train_runs["killed"].parents[2]
    root = tmp_path / "out"
    shutil.copytree(killed_root, root)
    run_dir = root / "runs" / "smoke" / "train_proposed"
    shutil.rmtree(run_dir / "policy")
    checkpoints = run_dir / "checkpoints"
    steps = sorted(checkpoints.glob("step*.ckpt"))
    assert [p.name for p in steps] == ["step0000010.ckpt", "step0000020.ckpt", "step0000030.ckpt"]
    for damaged in (checkpoints / "last.ckpt", steps[-1]):
        damaged.write_bytes(damaged.read_bytes()[: damaged.stat().st_size // 3])
    # Rewriting made the damaged files the newest; the readable one written last is step 20.

    result = run_pact("train", *TRAIN, train_runs["data"], f"paths.output_dir={root}")
    assert result.returncode == 0, result.stderr[-3000:]
    assert "skipping unreadable checkpoint" in result.stdout + result.stderr
    info = json.loads((run_dir / "policy" / "train.json").read_text())
    assert info["resumed_from"] == str(steps[1]) and info["steps"] == 30
    reference = load_file(str(train_runs["whole"] / "policy" / "model.safetensors"))
    resumed = load_file(str(run_dir / "policy" / "model.safetensors"))
    assert all((reference[k] == resumed[k]).all() for k in reference)
