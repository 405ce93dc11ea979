"""Sweeps on SLURM (issue 46): a multirun through hydra/launcher=slurm gives the same trials as
through submitit's local executor (hydra/launcher=local), trial by trial.

Needs a reachable SLURM (``sinfo`` answers): ``jobs/test.sh`` starts the one-node rehearsal
cluster (``jobs/slurm_local.sh start``) where Debian's slurm-wlm is installed, and this test skips,
saying so, where none is.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
pytestmark = pytest.mark.slow

# the expert at fixed low and fixed high, one trial per direction: what the issue asks for
SWEEP = ["+exp=expert", "controller=fixed_low,fixed_high", "preset=smoke",
         "eval.trials_per_direction=1", "eval.render=false", "eval.num_workers=1", "logger=none"]


def _slurm_reachable() -> str | None:
    """None when SLURM answers, else why not."""
    if shutil.which("sinfo") is None:
        return "no SLURM client (sinfo) on this machine: install slurm-wlm, jobs/slurm_local.sh"
    try:
        answer = subprocess.run(["sinfo", "-h", "-o", "%t"], capture_output=True, text=True,
                                timeout=20)
    except subprocess.TimeoutExpired:
        return "sinfo did not answer in 20 s"
    if answer.returncode != 0 or not answer.stdout.strip():
        return f"no SLURM reachable (sinfo: {answer.stderr.strip()[:200] or 'no nodes'}); " \
               "jobs/slurm_local.sh start runs a one-node one"
    return None


def _multirun(tmp: Path, *launcher: str) -> dict[str, list[tuple]]:
    """{controller: [(direction, seed, success, failure_reason, box displacement)]}."""
    sweep = tmp / "sweep"
    done = subprocess.run(
        [sys.executable, "-m", "pact.eval", "-m", *SWEEP, *launcher,
         f"paths.output_dir={tmp}/out", f"hydra.sweep.dir={sweep}",
         "hydra.sweep.subdir=${controller.name}"],
        cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    runs = {}
    for results in sorted(sweep.glob("*/results.json")):
        data = json.loads(results.read_text())
        runs[results.parent.name] = [(t["direction"], t["seed"], t["success"],
                                      t["failure_reason"], round(t["box_displacement"], 9))
                                     for t in data["trials"]]
    return runs


def test_a_multirun_on_slurm_gives_the_local_launchers_trials(tmp_path):
    why = _slurm_reachable()
    if why:
        pytest.skip(why)
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher",
                        reason="the slurm extra is not installed: pip install -e '.[slurm]'")
    slurm = _multirun(tmp_path / "slurm", "hydra/launcher=slurm",
                      "hydra.launcher.cpus_per_task=1", "hydra.launcher.mem_gb=2")
    local = _multirun(tmp_path / "local", "hydra/launcher=local",
                      "hydra.launcher.cpus_per_task=1")
    assert set(slurm) == {"fixed_low", "fixed_high"}
    assert slurm == local
    assert all(len(trials) == 4 for trials in slurm.values())
    # submitit kept each SLURM job's own folder: the jobs really ran as SLURM tasks
    assert list((tmp_path / "slurm" / "sweep" / ".submitit").glob("*/*_submission.sh"))
