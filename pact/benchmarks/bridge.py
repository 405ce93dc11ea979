"""The robot bridge's 500 Hz reference against franky-sim, quiet and beside two trainings.

A random-init policy of the run's model size is exported to a temporary folder (its weights do
not change what an inference costs), franky-sim (``python -m pact.robot.sim_server``) serves an
FR3 on 127.0.0.1, and ``python -m pact.deploy`` runs one ``bench.bridge_seconds`` trial with the
synthetic camera: once on a quiet machine and once beside ``bench.bridge_trainings`` training
processes (``pact.benchmarks.training``'s loop at the run's size, on synthetic batches), as a
robot PC that also trains. Each trial's ``timing_<stamp>.json`` gives the figures: tick lateness
against the robot's clock (1 ms resolution), the wall-clock gaps between reference updates, the
robot clock's rate against the wall (franky-sim, itself a Python process, slows below real time
on a loaded CPU; it runs at a real-time priority where permitted, as a robot's own controller
would) and the policy's answer latency. Needs the robot extra (franky-control,
franky-sim); without it the section says so.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

SERVER_START_S = 60.0
SIM_FIFO_PRIORITY = 20  # franky-sim as a robot's own controller would run (sim_server --help)


def _random_policy(model: dict[str, Any], out: Path) -> Path:
    import numpy as np
    import torch

    from pact.benchmarks.sizes import unit_stats
    from pact.model import PolicyNet, save_policy
    from pact.model.config import ModelConfig
    from pact.robot.sim_server import HOME_Q

    torch.manual_seed(0)
    config = ModelConfig.from_dict(model)
    # actions 0.05 rad around the start pose: the arm stays where franky-sim starts it
    stats = unit_stats(config, np.asarray(HOME_Q)[: config.action_dim], action_std=0.05)
    save_policy(PolicyNet(config), stats, out)
    (out / "calibration.json").write_text(json.dumps({"sigma_min": 50.0, "sigma_max": 100.0}))
    return out


def _trial(policy: Path, out: Path, preset: str, seconds: float) -> dict[str, Any]:
    from pact.robot.sim_server import REHEARSAL_THRESHOLDS, serving

    try:
        with serving("--fifo-priority", str(SIM_FIFO_PRIORITY), timeout_s=SERVER_START_S):
            done = subprocess.run(
                [sys.executable, "-m", "pact.deploy", "robot.host=127.0.0.1",
                 "robot.realtime=ignore", "robot.camera.kind=synthetic", f"policy={policy}",
                 f"preset={preset}", "logger=none", f"paths.output_dir={out}",
                 f"hydra.run.dir={out}/hydra", f"robot.duration_s={seconds}",
                 REHEARSAL_THRESHOLDS],
                capture_output=True, text=True, timeout=seconds + 300)
    except RuntimeError as err:  # franky-sim did not start
        return {"error": str(err)[-500:]}
    if done.returncode != 0:
        return {"error": done.stderr[-500:]}
    (timing_file,) = sorted((out / "runs" / "deploy").glob("timing_*.json"))
    (result_file,) = sorted((out / "runs" / "deploy").glob("result_*.json"))
    timing = json.loads(timing_file.read_text())
    events = json.loads(result_file.read_text())["events"]
    return {key: timing.get(key) for key in ("tick_late_ms", "reference_gap_wall_ms",
                                             "robot_clock_per_wall", "inference_latency_ms")
            } | {"events": events}


def _training_load(model: dict[str, Any], trainer: dict[str, Any], count: int
                   ) -> list[subprocess.Popen]:
    code = ("import json, sys\nfrom pact.benchmarks.training import bench_training\n"
            "model, trainer = json.loads(sys.argv[1]), json.loads(sys.argv[2])\n"
            "bench_training(model, trainer, steps=100000, warmup=0, max_cpu_batch=None)\n")
    return [subprocess.Popen([sys.executable, "-c", code, json.dumps(model), json.dumps(trainer)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            for _ in range(count)]


def bench_bridge(model: dict[str, Any], trainer: dict[str, Any], preset: str, seconds: float,
                 trainings: int, settle_s: float = 30.0) -> dict[str, Any]:
    try:
        import franky  # noqa: F401
        import franky_sim  # noqa: F401
    except ImportError as err:
        return {"skipped": f"needs the robot extra (pip install -e '.[robot]'): {err}"}
    with tempfile.TemporaryDirectory(prefix="pact-bench-bridge-") as tmp:
        policy = _random_policy(model, Path(tmp) / "policy")
        result = {"seconds": seconds, "quiet": _trial(policy, Path(tmp) / "quiet", preset,
                                                      seconds)}
        if trainings:
            load = _training_load(model, trainer, trainings)
            try:
                time.sleep(settle_s)  # past the trainings' start-up, into their steps
                result[f"beside_{trainings}_trainings"] = _trial(
                    policy, Path(tmp) / "loaded", preset, seconds)
            finally:
                for process in load:
                    process.kill()
                    process.wait()
    return result
