"""Sensing like an FR3 (issue 14, item 2): tau_ext noise and drift, the Cartesian reflex, drop vs
partner released, camera noise (sim/sensing.py, sim/robot.py, sim/task.py, sim/scene.py).

Each test fails when its behaviour is removed: the readings are checked against an independent
replay of the same seeded stream, the reflex against a force the joint reflex alone lets pass,
the outcome against a scripted set-up for each side, the frozen-frame detector against a still
scene with and without noise.
"""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest
from sim_test_utils import load_configs
from test_sim_robot import D_HIGH, K_HIGH, Q_HOLD, connect, tick

from pact.common.results import TrialSpec
from pact.control.config import SafetyConfig
from pact.control.input_checks import InputChecks
from pact.control.loop import run_episode
from pact.experiment.agents import ScriptedAgent
from sim.config import LIBFRANKA_EXAMPLE_CARTESIAN_THRESHOLDS, TaskConfig
from sim.env import TransportEnv
from sim.robot import FR3, RobotConfig, low_pass_coefficient
from sim.scene import World
from sim.sensing import TorqueSensorErrors
from sim.task import OutcomeTracker

DT = 0.002
V2_NOISE = [0.2] * 4 + [0.1] * 3  # conf/sim/v2.yaml
V2_BIAS = [1.0] * 4 + [0.5] * 3


def _robot(cfg: RobotConfig, seed: int = 0) -> tuple[int, FR3]:
    client = connect()
    robot = FR3(client, cfg)
    robot.reset(Q_HOLD, seed=seed)
    return client, robot


# ------------------------------------------------------------------ 1. tau_ext noise and drift


def test_gauss_markov_bias_starts_at_zero_and_has_its_stationary_std_and_correlation():
    tau = 0.05  # s: 25 ticks, so 100k ticks hold ~2000 correlation times
    errors = TorqueSensorErrors([0.0] * 7, [1.0] * 7, tau, DT)
    assert errors.active and not np.any(errors.bias)
    bias = np.array([errors.sample() for _ in range(100_000)])  # noise 0: the error is the bias
    assert not np.any(bias[0])  # zeroed at reset: the first tick carries no bias
    assert bias[20_000:].std(axis=0) == pytest.approx(np.ones(7), rel=0.08)
    lag = round(tau / DT)
    x = bias[20_000:, 0]
    assert np.corrcoef(x[:-lag], x[lag:])[0, 1] == pytest.approx(np.exp(-1.0), abs=0.06)
    assert not TorqueSensorErrors([0.0] * 7, [0.0] * 7, 30.0, DT).active


def test_model_error_depends_on_the_pose_is_zero_at_reset_and_has_its_std():
    errors = TorqueSensorErrors([0.0] * 7, [0.0] * 7, 300.0, DT, model_error_std=[1.0] * 7,
                                model_error_length_rad=1.0)
    q0 = np.asarray(Q_HOLD, dtype=float)
    errors.reset(3, q0)
    assert errors.active
    np.testing.assert_allclose(errors.sample(q0), np.zeros(7), atol=1e-12)  # zeroed at q0
    np.testing.assert_array_equal(errors.sample(q0 + 0.3), errors.sample(q0 + 0.3))  # no time
    near = errors.sample(q0 + 0.01)
    assert np.abs(near).max() < 0.1  # smooth in q: 0.01 rad moves it by ~0.01 N m
    rng = np.random.default_rng(0)
    far = np.array([errors.sample(q0 + rng.uniform(-3, 3, 7)) for _ in range(4000)])
    raw_std = (far + errors._e0).std(axis=0)  # the error before zeroing, over the workspace
    assert raw_std == pytest.approx(np.ones(7), rel=0.15)


def test_tau_ext_gets_seeded_noise_and_drift_on_the_raw_residual_before_the_low_pass():
    cfg = RobotConfig(tau_ext_noise_std=V2_NOISE, tau_ext_bias_std=V2_BIAS)
    clean_client, clean = _robot(RobotConfig())
    noisy_client, noisy = _robot(cfg, seed=7)
    twin_client, twin = _robot(cfg, seed=7)
    other_client, other = _robot(cfg, seed=8)
    replay = TorqueSensorErrors(V2_NOISE, V2_BIAS, cfg.tau_ext_bias_time_constant_s, DT)
    replay.reset(7)
    alpha = low_pass_coefficient(cfg.estimator_cutoff_hz, DT)
    filtered = np.zeros(7)
    differences = []
    for _ in range(500):  # 1 s holding still; tau_ext never feeds the control law
        for client, robot in ((clean_client, clean), (noisy_client, noisy),
                              (twin_client, twin), (other_client, other)):
            tick(client, robot, Q_HOLD, K_HIGH, D_HIGH)
        error = replay.sample()
        np.testing.assert_allclose(noisy.raw_external_torque - clean.raw_external_torque, error,
                                   atol=1e-9)
        filtered += alpha * (error - filtered)
        np.testing.assert_allclose(noisy.external_torque - clean.external_torque, filtered,
                                   atol=1e-9)
        differences.append(noisy.external_torque - clean.external_torque)
    np.testing.assert_array_equal(noisy.external_torque, twin.external_torque)  # same seed
    assert not np.allclose(noisy.external_torque, other.external_torque)
    differences = np.array(differences)
    assert np.all(differences.std(axis=0) > 0.005)  # the readings move
    noisy.reset(Q_HOLD, seed=7)  # the lab zeroes tau_ext: the drift starts again from zero
    assert not np.any(noisy.sensor_errors.bias) and not np.any(noisy.external_torque)
    for client in (clean_client, noisy_client, twin_client, other_client):
        p.disconnect(client)


# ------------------------------------------------------------------ 2. the Cartesian reflex


def _hold_against(force_x: float, cartesian) -> tuple[FR3, list, np.ndarray, np.ndarray]:
    """Hold Q_HOLD at high gains for 0.5 s against a constant +x force on the pad face."""
    client, robot = _robot(RobotConfig(cartesian_reflex_thresholds=cartesian))
    causes, peak_torque = [], np.zeros(7)
    for _ in range(250):
        tick(client, robot, Q_HOLD, K_HIGH, D_HIGH, force=(force_x, 0.0, 0.0))
        causes.append(robot.reflex_cause())
        peak_torque = np.maximum(peak_torque, np.abs(robot.external_torque))
    wrench = robot.external_wrench()
    p.disconnect(client)
    return robot, causes, wrench, peak_torque


def test_cartesian_reflex_trips_on_a_pad_force_the_joint_reflex_lets_pass():
    thresholds = list(LIBFRANKA_EXAMPLE_CARTESIAN_THRESHOLDS)
    robot, causes, wrench, peak = _hold_against(25.0, thresholds)
    np.testing.assert_allclose(wrench, [25.0, 0, 0, 0, 0, 0], atol=0.5)  # w = (J^T)^+ tau_ext
    assert np.all(peak < robot.reflex_thresholds)  # the joint reflex alone would not trip
    assert causes[-1] == "cartesian" and set(causes) <= {None, "cartesian"}
    _, off, _, _ = _hold_against(25.0, None)  # v1: joint thresholds only
    assert set(off) == {None}
    _, below, _, _ = _hold_against(15.0, thresholds)  # under the 20 N threshold
    assert set(below) == {None}


def test_v2_cartesian_thresholds_are_franka_ros2s_and_trip_above_them_only():
    from sim.config import FRANKA_ROS2_CARTESIAN_THRESHOLDS

    sim, _ = load_configs("v2")
    thresholds = sim["robot"]["cartesian_reflex_thresholds"]
    assert tuple(thresholds) == FRANKA_ROS2_CARTESIAN_THRESHOLDS
    _, causes, _, _ = _hold_against(30.0, thresholds)  # tripped libfranka's example 20 N
    assert set(causes) == {None}
    _, causes, _, _ = _hold_against(45.0, thresholds)  # the joint reflex trips at ~58 N
    assert causes[-1] == "cartesian"


def test_the_wrist_ft_reading_is_the_exact_contact_torque_without_the_tau_ext_errors():
    noisy_cfg = RobotConfig(tau_ext_noise_std=V2_NOISE, tau_ext_bias_std=V2_BIAS,
                            tau_ext_bias_time_constant_s=0.5)
    client, noisy = _robot(noisy_cfg, seed=3)
    clean_client, clean = _robot(RobotConfig(), seed=3)
    for _ in range(250):
        for c, robot in ((client, noisy), (clean_client, clean)):
            tick(c, robot, Q_HOLD, K_HIGH, D_HIGH, force=(10.0, 0.0, 0.0))
    np.testing.assert_array_equal(noisy.contact_torque, clean.external_torque)
    assert not np.allclose(noisy.external_torque, clean.external_torque, atol=0.05)
    force = noisy.external_wrench()  # tau_ext's wrench is off; the F/T reading's is exact
    from sim.sensing import external_wrench
    exact = external_wrench(noisy.jacobian(noisy.state()[0]), noisy.contact_torque)
    np.testing.assert_allclose(exact[:3], [10.0, 0.0, 0.0], atol=0.3)
    assert np.abs(force[:3] - exact[:3]).max() > 0.3
    for c in (client, clean_client):
        p.disconnect(c)


def test_a_wrist_ft_expert_reads_the_contact_torque_and_a_tau_ext_expert_reads_obs():
    sim, human = load_configs("v2")
    sim["episode_steps"] = 160
    seen = {}
    for sensor in ("tau_ext", "wrist_ft"):
        sim["expert"]["force_sensor"] = sensor
        env = TransportEnv(sim, human, render=False)
        agent = ScriptedAgent.at_fixed_gains("expert", env, "high")
        readings = seen[sensor] = []
        reset = agent.reset

        def spying_reset(obs, reset=reset, agent=agent, env=env, readings=readings):
            reset(obs)
            act = agent.controller.act

            def spy(t, q, torque):
                readings.append((np.array(torque), env.world.robot.contact_torque.copy()))
                return act(t, q, torque)
            agent.controller.act = spy

        agent.reset = spying_reset
        run_episode(env, agent, TrialSpec(0, "left", 5))
        env.close()
    torque, contact = seen["wrist_ft"][150]
    np.testing.assert_array_equal(torque, contact)
    torque, contact = seen["tau_ext"][150]
    assert not np.allclose(torque, contact, atol=0.05)  # the FR3 estimate, with its errors


def test_the_env_names_the_cartesian_reflex_and_keeps_the_failure_reason():
    sim, human = load_configs()
    sim["robot"]["cartesian_reflex_thresholds"] = [2.0, 2.0, 2.0, 25.0, 25.0, 25.0]
    sim["episode_steps"] = 150  # the pad presses the box by 3 s with more than 2 N
    env = TransportEnv(sim, human, render=False)
    result = run_episode(env, ScriptedAgent.at_fixed_gains("expert", env, "high"),
                         TrialSpec(0, "left", 3))
    env.close()
    assert result.failure_reason == "torque_limit" and result.details["reflex"] == "cartesian"


# ------------------------------------------------------------------ 3. drop vs partner released


def test_tracker_blames_the_partner_only_when_its_palm_lost_the_box_strictly_first():
    task = TaskConfig(attribute_drops=True)
    rest = np.array([0.6, 0.0, 0.525])
    fallen = rest + np.array([0.0, 0.0, task.lift_height * (1 - task.drop_fraction) - 0.01])
    lift_end = task.schedule.lift_end_s
    cases = {(6.0, 5.9): "partner_released", (5.9, 6.0): "drop", (6.0, 6.0): "drop",
             (6.0, None): "partner_released", (None, 6.0): "drop"}
    for (pad, palm), expected in cases.items():
        for attribute, want in ((True, expected), (False, "drop")):
            tracker = OutcomeTracker(TaskConfig(attribute_drops=attribute), "left", rest)
            tracker.update(lift_end, rest + [0, 0, task.lift_height], False)
            for t in (5.8, 5.9, 6.0):
                tracker.note_contacts(t, pad is not None and t <= pad,
                                      palm is not None and t <= palm)
            assert tracker.update(6.1, fallen, False) == want, (pad, palm, attribute)


INTERVENE = 185  # 30 Hz step (6.17 s): lifted, still, before any partner leads (>= 6.5 s)


class _Intervening:
    """The scripted `hold` controller at high gains, until one side lets go at INTERVENE."""

    def __init__(self, env: TransportEnv, side: str) -> None:
        self.inner = ScriptedAgent.at_fixed_gains("hold", env, "high")
        self.env, self.side, self.back = env, side, None

    def reset(self, obs):
        self.inner.reset(obs)

    def gains(self, tick_index):
        return self.inner.gains(tick_index)

    def act(self, step, obs):
        env = self.env
        if step == INTERVENE and self.side == "partner":  # the hand goes away and stays away
            client, hand = env.world.client, env.partner.hand_id
            env.partner.apply = lambda t: None
            position, orientation = p.getBasePositionAndOrientation(hand, physicsClientId=client)
            p.resetBasePositionAndOrientation(hand, np.add(position, (0.3, 0.0, 0.2)).tolist(),
                                              orientation, physicsClientId=client)
            p.resetBaseVelocity(hand, [0, 0, 0], [0, 0, 0], physicsClientId=client)
        if step >= INTERVENE and self.side == "robot":  # the pad pulls back 12 cm
            if self.back is None:
                robot, q = env.world.robot, np.asarray(obs["joint_position"], dtype=float)
                position, quaternion = robot.pad_pose(q)
                self.back = robot.inverse_kinematics(position - [0.12, 0.0, 0.0], quaternion,
                                                     q_rest=q, q_init=q)
            return self.back
        return self.inner.act(step, obs)


@pytest.mark.parametrize(("side", "direction", "reason"), [
    ("partner", "left", "partner_released"), ("robot", "forward", "drop")])
def test_a_fall_is_blamed_on_the_side_that_let_go_first(side, direction, reason):
    sim, human = load_configs()
    sim["task"]["attribute_drops"] = True
    sim["episode_steps"] = 260
    env = TransportEnv(sim, human, render=False)
    result = run_episode(env, _Intervening(env, side), TrialSpec(0, direction, 3))
    env.close()
    seen = result.details["box_contact_last_seen_s"]
    assert result.failure_reason == reason, seen
    assert INTERVENE / 30 - 0.05 < min(seen.values())  # both held the box until the intervention
    assert (seen["palm"] < seen["pad"]) == (side == "partner")
    sim["task"]["attribute_drops"] = False  # v1: the same fall is a `drop`
    env = TransportEnv(sim, human, render=False)
    assert run_episode(env, _Intervening(env, side),
                       TrialSpec(0, direction, 3)).failure_reason == "drop"
    env.close()


# ------------------------------------------------------------------ 4. camera noise


def _still_frames(noise_std: float, seed: int, count: int) -> list[np.ndarray]:
    sim, _ = load_configs()
    sim["camera"].update(width=32, height=24, renderer="tiny", noise_std=noise_std)
    world = World(sim, render=True, seed=seed)
    world.robot.reset(np.asarray(world.cfg.robot.home_q))
    frames = [world.render() for _ in range(count)]  # no physics step between: a still scene
    world.close()
    return frames


def _frozen_flags(frames: list[np.ndarray]) -> list[bool]:
    checks = InputChecks(SafetyConfig(frozen_image_steps=5, external_torque_limit=None))
    return ["frozen_image" in checks.faults(frame, np.zeros(7)) for frame in frames]


def test_camera_noise_keeps_a_still_scene_from_looking_frozen_but_not_a_repeated_frame():
    clean = _still_frames(0.0, 3, 12)
    assert all(np.array_equal(clean[0], frame) for frame in clean)  # v1: identical renders
    assert any(_frozen_flags(clean))  # so the detector must stay off in v1
    noisy = _still_frames(2.0, 3, 40)
    assert not any(_frozen_flags(noisy))  # a still scene never trips it
    assert _frozen_flags([noisy[0]] * 7) == [False] * 5 + [True] * 2  # a repeated frame does
    diff = noisy[0].astype(float) - clean[0]
    mid = (clean[0] > 10) & (clean[0] < 245)  # away from the clip at 0 and 255
    assert diff[mid].std() == pytest.approx(2.0, rel=0.1) and abs(diff[mid].mean()) < 0.2
    twin = _still_frames(2.0, 3, 3)  # same seed, same frames; another seed, other frames
    assert all(np.array_equal(a, b) for a, b in zip(twin, noisy[:3], strict=True))
    assert not np.array_equal(_still_frames(2.0, 4, 1)[0], noisy[0])
