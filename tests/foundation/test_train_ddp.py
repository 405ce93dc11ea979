"""Multi-process training works as on a GPU node: Lightning DDP over two CPU processes (gloo).

The real command, ``python -m pact.train ... trainer.devices=2 trainer.strategy=ddp``, runs as a
subprocess; Lightning's launcher re-runs it for rank 1, exactly as on a GPU node or under SLURM
(``trainer.num_nodes``), so ``trainer.devices=N`` needs no new code. Rank 0 alone exports the
policy. Demonstrations come from the data tests' fake trial function (no physics).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import fake_trials
import numpy as np

from pact.common.layout import POLICY_DIRNAME

DATA_TESTS = Path(__file__).resolve().parents[1] / "data"
REPO = Path(__file__).resolve().parents[2]


def test_two_process_ddp_trains_two_steps_and_rank_zero_exports(tmp_path):
    common = ["+exp=proposed", "preset=smoke", f"paths.output_dir={tmp_path}", "logger=none",
              "data.progress=false", "data.num_workers=0"]
    base = {**os.environ, "PYTHONPATH": str(REPO), "WANDB_MODE": "offline",
            "OMP_NUM_THREADS": "1"}
    env = fake_trials.environment(base)  # fake_trial.run_trial instead of the harness

    def run(module: str, *extra: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", module, *common, *extra], cwd=REPO, env=env,
                              capture_output=True, text=True, timeout=300)

    collected = run("pact.collect")
    assert collected.returncode == 0, collected.stderr[-2000:]
    trained = run("pact.train", "trainer.max_steps=2", "trainer.val_check_interval=2",
                  "trainer.checkpoint_every_n_steps=2", "trainer.limit_val_batches=1",
                  "trainer.accelerator=cpu", "trainer.devices=2", "trainer.strategy=ddp")
    output = trained.stdout + trained.stderr
    assert trained.returncode == 0, output[-3000:]
    assert "distributed_backend=gloo" in output and "Starting with 2 processes" in output
    assert output.count("trained 2 steps") == 1  # rank 0 alone reports and exports

    from pact.model import load_policy

    policy_dir = tmp_path / "runs" / "smoke" / "train_proposed" / POLICY_DIRNAME
    record = json.loads((policy_dir / "train.json").read_text())
    assert record["steps"] == 2 and record["world_size"] == 2
    policy = load_policy(policy_dir)
    image = np.full((48, 64, 3), 100, dtype=np.uint8)
    assert np.all(np.isfinite(policy.sample(image, np.zeros(7), num_samples=3)))
