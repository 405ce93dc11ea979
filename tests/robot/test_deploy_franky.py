"""End to end over 127.0.0.1: ``python -m pact.deploy`` drives franky-sim's FR3 with a policy.

Each test starts a franky-sim server, runs the real command with a random tiny policy and the
synthetic camera, and checks what the issue asks of the bridge: the gains the robot holds follow
alpha, every target is finite and inside the joint limits, a black or frozen frame and a killed
policy process send the low profile (and the robot holds), a stop signal ends the trial cleanly,
the episode loads with the dataset reader, a dry run moves nothing and a start away from the
policy's start pose is refused.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time

import numpy as np
import pytest
from robot_test_utils import (
    HIGH_ALPHA_CALIBRATION,
    HOME_Q,
    ROOT,
    deploy_command,
    make_tiny_policy,
    outputs,
    policy_pid,
    require_franky,
    run_deploy,
    sim_server,
)

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def tiny_policy(tmp_path_factory):
    require_franky()
    return make_tiny_policy(tmp_path_factory.mktemp("tiny") / "policy",
                            calibration=HIGH_ALPHA_CALIBRATION)


@pytest.fixture(scope="module")
def profiles():
    from pact.control.profiles import HIGH_K, LOW_K
    from pact.robot.config import fr3_joint_limits

    lower, upper = fr3_joint_limits()
    return {"low": LOW_K, "high": HIGH_K,
            "lower": np.asarray(lower), "upper": np.asarray(upper)}


def _blend(alpha: np.ndarray, profiles: dict) -> np.ndarray:
    return alpha[:, None] * profiles["high"] + (1 - alpha[:, None]) * profiles["low"]


def _camera_fault_trial(tmp_path, policy, fault: str, after_s: float, duration_s: float):
    """A trial whose synthetic camera turns ``fault`` after ``after_s``: (record, meta, timing),
    checked to have run and counted the fault."""
    with sim_server():
        done = run_deploy(tmp_path, policy, f"robot.duration_s={duration_s}",
                          f"robot.camera.synthetic_fault={fault}",
                          f"robot.camera.synthetic_fault_after_s={after_s}")
    assert done.returncode == 0, done.stderr[-3000:]
    record, meta, timing, _ = outputs(tmp_path)
    assert timing["result"]["events"][f"{fault}_image"] > 0
    return record, meta, timing


def test_black_camera_sends_low_and_gains_follow_alpha(tiny_policy, profiles, tmp_path):
    record, meta, timing = _camera_fault_trial(tmp_path, tiny_policy, "black", 3.0, 6)
    steps = len(record["joint_target"])
    assert steps == 180 and meta["length"] == 180  # 6 s at 30 Hz: the bridge ran >= 5 s
    targets = record["joint_target"]
    assert np.all(np.isfinite(targets))
    assert np.all(targets >= profiles["lower"] - 1e-6)
    assert np.all(targets <= profiles["upper"] + 1e-6)
    # What the robot holds at each step's end follows alpha (one 2 ms slew step apart at most).
    readback = np.asarray(timing["gains_readback"])[:-1]
    alpha_next = np.asarray(meta["alpha"], dtype=float)[1:len(readback) + 1]
    span = profiles["high"] - profiles["low"]
    assert np.all(np.abs(readback - _blend(alpha_next, profiles)) <= 0.0051 * span + 1e-6)
    # High before the fault (a late answer on a loaded machine may dip it: the maximum), low after
    # it (slew: 200 ticks = 12 steps).
    assert np.allclose(record["stiffness"][:90].max(axis=0), profiles["high"])
    assert np.allclose(record["stiffness"][-1], profiles["low"])
    assert timing["inference"]["median_ms"] == pytest.approx(133.3, abs=2.0)
    assert timing["dispatch"]["median_ms"] == pytest.approx(400.0, abs=2.0)


def test_frozen_camera_sends_low(tiny_policy, profiles, tmp_path):
    record, _, _ = _camera_fault_trial(tmp_path, tiny_policy, "frozen", 1.5, 4)
    assert np.allclose(record["stiffness"][:45].max(axis=0), profiles["high"])
    assert np.allclose(record["stiffness"][-1], profiles["low"])


def test_killed_policy_holds_compliantly_and_stop_signal_ends_cleanly(tiny_policy, profiles,
                                                                       tmp_path):
    with sim_server():
        bridge = subprocess.Popen(deploy_command(tmp_path, tiny_policy, "robot.duration_s=20"),
                                  cwd=ROOT, stderr=subprocess.PIPE, text=True)
        pid = None
        while pid is None:
            line = bridge.stderr.readline()
            assert line or bridge.poll() is None, "pact.deploy ended before the trial started"
            pid = policy_pid(line)
        time.sleep(2.5)
        killed_at = time.monotonic()
        os.kill(pid, signal.SIGKILL)  # the policy process dies mid-trial
        time.sleep(4.0)
        bridge.send_signal(signal.SIGTERM)  # the stop key
        _, stderr = bridge.communicate(timeout=60)
    assert bridge.returncode == 0, stderr[-3000:]
    assert time.monotonic() - killed_at < 30
    record, _, timing, _ = outputs(tmp_path)
    assert timing["result"]["events"]["inference_error"] > 0
    assert len(record["joint_target"]) < 20 * 30  # the stop ended the trial early
    assert np.allclose(record["stiffness"][-1], profiles["low"])
    # Holding: after the fault the target is the last valid one and the arm stays near it
    # (franky-sim may run slower than real time on a loaded machine: count steps, not seconds).
    targets = record["joint_target"]
    moving = np.flatnonzero(np.any(np.abs(targets - targets[-1]) > 1e-6, axis=1))
    held_from = int(moving[-1]) + 1 if moving.size else 0
    assert len(targets) - held_from >= 10, "the target was not held after the kill"
    assert np.max(np.abs(record["joint_position"][held_from + 5:] - targets[-1])) < 0.03


def test_dry_run_moves_nothing(tiny_policy, tmp_path):
    with sim_server():
        done = run_deploy(tmp_path, tiny_policy, "--dry-run", "robot.duration_s=3")
    assert done.returncode == 0, done.stderr[-3000:]
    record, meta, timing, _ = outputs(tmp_path)
    assert meta["dry_run"] is True and timing["gains_readback"] == []
    q = record["joint_position"]
    assert np.max(np.ptp(q, axis=0)) < 1e-3  # within noise: nothing was commanded
    assert timing["result"]["events"]["inference"] > 0  # yet the policy ran


def test_start_away_from_start_pose_is_refused(tiny_policy, tmp_path):
    away = list(HOME_Q)
    away[0] += 0.2
    with sim_server(q0=away):
        done = run_deploy(tmp_path, tiny_policy, "robot.duration_s=2")
    assert done.returncode == 1
    assert "refusing to start: joint 1" in done.stderr
    assert not (tmp_path / "runs" / "deploy").exists() or not list(
        (tmp_path / "runs" / "deploy").glob("episode_*.zip"))
