"""The bridge's parts without a robot: cameras, the config's checks, the policy process, limits."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest
from robot_test_utils import HOME_Q, make_tiny_policy
from waiting import WAIT_S, wait_until


def test_synthetic_camera_moves_then_turns_black_or_freezes():
    from pact.control.config import SafetyConfig
    from pact.control.input_checks import InputChecks
    from pact.robot.camera import SyntheticCamera

    now = [0.0]
    checks = InputChecks(SafetyConfig(frozen_image_steps=3, external_torque_limit=None))
    torque = np.zeros(7)
    black = SyntheticCamera(64, 48, "black", 1.0, clock=lambda: now[0])
    frozen = SyntheticCamera(64, 48, "frozen", 1.0, clock=lambda: now[0])
    for t in (0.0, 0.1, 0.2, 0.3):
        now[0] = t
        frame = black.read()
        frozen.read()  # both cameras start their clocks at t = 0
        assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
        assert checks.faults(frame, torque) == []  # a moving pattern is a valid frame
    now[0] = 1.5
    assert checks.faults(black.read(), torque) == ["black_image"]
    checks.reset()
    faults = []
    for t in (1.1, 1.2, 1.3, 1.4, 1.5):
        now[0] = t
        faults = checks.faults(frozen.read(), torque)
    assert faults == ["frozen_image"]


def test_bad_robot_config_names_the_key():
    from pact.robot.config import RobotBridgeConfig

    with pytest.raises(ValueError, match="robot.torque_thresholds"):
        RobotBridgeConfig(torque_thresholds=[20.0] * 6)
    with pytest.raises(ValueError, match="robot.camera.kind"):
        from pact.robot.config import CameraSourceConfig

        RobotBridgeConfig(camera=CameraSourceConfig(kind="webcam"))


def test_joint_limits_are_the_fr3s():
    from pact.robot.config import fr3_joint_limits

    lower, upper = fr3_joint_limits()
    assert lower[0] == -2.7437 and upper[3] == -0.1518 and lower[5] == 0.5445  # FR3 datasheet
    assert all(lo < q < hi for lo, q, hi in zip(lower, HOME_Q, upper))


def test_pose_error_reads_millimetres_and_radians():
    from pact.robot.connect import pose_error

    pose = np.eye(4)
    moved = np.eye(4)
    moved[:3, 3] = [0.0006, 0.0, 0.0008]  # 1 mm
    angle = 0.02
    moved[:3, :3] = [[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0],
                     [0, 0, 1]]
    position, rotation = pose_error(pose, moved)
    assert position == pytest.approx(0.001) and rotation == pytest.approx(angle)


def test_policy_answers_are_polled_never_awaited(tmp_path):
    from pact.robot.policy_process import RemotePolicy

    policy_dir = make_tiny_policy(tmp_path / "policy")
    image, torque = np.full((48, 64, 3), 128, np.uint8), np.zeros(7)
    remote = RemotePolicy(policy_dir, num_samples=4, seed=0, timeout_s=5.0,
                          extra_latency_s=0.3)
    try:
        pending = remote.submit(image, torque)
        assert pending.poll() is None and not pending.overdue()  # returned at once: in flight
        answers = []  # poll() hands an answer over once

        def answered() -> bool:
            if (chunks := pending.poll()) is not None:
                answers.append(chunks)
            return bool(answers)

        wait_until(answered, WAIT_S, "the policy process's answer", interval_s=0.01,
                   process=remote.process)
        chunks = answers[0]
        assert chunks.shape[0] == 4 and pending.latency_s >= 0.3
        late = remote.submit(image, torque)
        late.deadline = time.monotonic()  # as if its deadline had passed: the watchdog's view
        time.sleep(0.01)
        assert late.overdue() and late.poll() is None
    finally:
        remote.close()


def test_policy_process_runs_the_graph_runtime_it_is_given(tmp_path):
    import torch

    from pact.model import load_policy
    from pact.robot.policy_process import RemotePolicy

    policy_dir = make_tiny_policy(tmp_path / "policy")
    image, torque = np.full((48, 64, 3), 128, np.uint8), np.zeros(7)
    # compiled before "ready" (controller.inference_runtime): the first answer is not an export
    remote = RemotePolicy(policy_dir, num_samples=4, seed=0, timeout_s=5.0, runtime="openvino")
    try:
        chunks = remote.sample(image, torque)
    finally:
        remote.close()
    expected = load_policy(policy_dir).sample(image, torque, 4,
                                              generator=torch.Generator().manual_seed(0))
    np.testing.assert_allclose(chunks, expected, rtol=0, atol=1e-5)


def test_dead_or_slow_policy_process_is_a_fault_not_a_hang(tmp_path):
    from pact.robot.policy_process import PolicyUnavailable, RemotePolicy

    policy_dir = make_tiny_policy(tmp_path / "policy")
    image, torque = np.full((48, 64, 3), 128, np.uint8), np.zeros(7)
    remote = RemotePolicy(policy_dir, num_samples=4, seed=0, timeout_s=5.0)
    try:
        chunks = remote.sample(image, torque)
        assert chunks.shape[0] == 4 and np.all(np.isfinite(chunks))
        assert np.allclose(remote.denormalize(chunks[0])[:, 0], HOME_Q[0], atol=1.0)
        remote.timeout_s = 1e-6  # far below any inference: a late answer
        with pytest.raises(PolicyUnavailable, match="no answer"):
            remote.sample(image, torque)
        remote.timeout_s = 5.0
        assert remote.sample(image, torque).shape == chunks.shape  # the late answer is dropped
        os.kill(remote.pid, signal.SIGKILL)
        remote.process.wait()
        with pytest.raises(PolicyUnavailable, match="gone"):
            remote.sample(image, torque)
    finally:
        remote.close()
