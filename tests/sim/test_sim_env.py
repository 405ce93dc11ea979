"""TransportEnv as the loop's robot: tick schedule, per-tick gains, interpolated targets, errors.

The loop itself (pact.control.loop) owns the schedule and the interpolation; these tests drive the
simulated robot through it."""

from __future__ import annotations

import numpy as np
import pytest
from sim_test_utils import load_configs

from pact.common.results import TrialSpec
from pact.control.loop import TickSchedule, run_episode, run_step
from pact.control.recorder import EpisodeRecorder
from pact.experiment.agents import ScriptedAgent
from sim.env import TransportEnv, urdf_joint_limits


def test_tick_schedule_covers_7000_ticks_in_16_or_17_tick_steps():
    schedule = TickSchedule(500, 30)
    counts = [schedule.ticks_in_step(n) for n in range(420)]
    assert schedule.first_tick(0) == 0 and schedule.first_tick(420) == 7000
    assert sum(counts) == 7000 and set(counts) == {16, 17}
    assert schedule.first_tick(3) == round(3 * 500 / 30)


class _ConstantAgent:
    """Holds one target at constant gains and logs every gains(tick) call."""

    def __init__(self, target, K, D):  # noqa: N803
        self.target, self.K, self.D, self.ticks = target, K, D, []

    def reset(self, obs):
        pass

    def act(self, step, obs):
        return self.target

    def gains(self, tick):
        self.ticks.append(tick)
        return self.K, self.D


def test_gains_are_asked_every_tick_and_targets_are_interpolated():
    sim_cfg, human_cfg = load_configs()
    env = TransportEnv(sim_cfg, human_cfg, render=False)
    try:
        obs, info = env.reset(seed=0, options={"direction": "left"})
        assert set(obs) == {"external_torque", "joint_position", "joint_velocity"}
        commanded: list[np.ndarray] = []
        world_tick = env.world.tick

        def spy(q_desired, K_, D_):  # noqa: N803
            commanded.append(np.array(q_desired))
            world_tick(q_desired, K_, D_)

        env.world.tick = spy
        start = env.commanded_position
        target = start + 0.01
        agent = _ConstantAgent(target, np.full(7, 150.0), np.full(7, 10.0))
        schedule = TickSchedule(env.control_hz, env.obs_hz)
        command = run_step(env, agent, schedule, 0, start, target)
        env.end_step(target)
        run_step(env, agent, schedule, 1, target, target)
        assert agent.ticks == list(range(17 + 16))
        np.testing.assert_allclose(commanded[16], target)  # reaches the command at step end
        np.testing.assert_allclose(commanded[0], start + (target - start) / 17)
        np.testing.assert_array_equal(command.stiffness, agent.K)
        assert command.ticks == 17
        np.testing.assert_array_equal(env.commanded_position, target)
    finally:
        env.close()


def test_step_errors_are_clear():
    sim_cfg, human_cfg = load_configs()
    env = TransportEnv(sim_cfg, human_cfg, render=False)
    with pytest.raises(RuntimeError, match="before reset"):
        env.apply_tick(np.zeros(7), np.ones(7), np.ones(7))
    env.reset(seed=1, options={"direction": "forward"})
    with pytest.raises(ValueError, match="7 finite"):
        env.end_step(np.full(7, np.nan))
    env.close()


def test_urdf_joint_limits_match_what_pybullet_reports():
    sim_cfg, human_cfg = load_configs()
    env = TransportEnv(sim_cfg, human_cfg, render=False)
    env.reset(seed=0, options={"direction": "left"})
    lower, upper = urdf_joint_limits()
    np.testing.assert_array_equal(lower, env.world.robot.joint_lower)
    np.testing.assert_array_equal(upper, env.world.robot.joint_upper)
    env.close()


def test_config_errors_name_the_key():
    sim_cfg, human_cfg = load_configs()
    sim_cfg["box"]["mass"] = -1  # a missing key takes its default; a bad value is named
    with pytest.raises(ValueError, match=r"sim\.box\.mass=-1: must be > 0"):
        TransportEnv(sim_cfg, human_cfg, render=False).reset(seed=0)
    sim_cfg, human_cfg = load_configs()
    human_cfg["distributions"]["squeeze"] = [14.0, 8.0]
    with pytest.raises(ValueError, match="squeeze"):  # checked when the env is built
        TransportEnv(sim_cfg, human_cfg, render=False)


def test_expert_episode_through_the_runner_succeeds_and_rows_align():
    sim_cfg, human_cfg = load_configs()
    env = TransportEnv(sim_cfg, human_cfg, render=False)
    recorder = EpisodeRecorder(frames=False)
    try:
        agent = ScriptedAgent.at_fixed_gains("expert", env, "high")
        result = run_episode(env, agent, TrialSpec(0, "right", 2), recorder)
    finally:
        env.close()
    assert result.success and result.failure_reason is None and result.box_displacement >= 0.20
    arrays = recorder.episode_arrays()
    assert len(recorder) == result.steps == 420
    # row 0 is the observation at reset: the robot at home, no partner force measured yet
    np.testing.assert_array_equal(arrays["joint_position"][0],
                                  np.asarray(sim_cfg["robot"]["home_q"], np.float32))
    np.testing.assert_array_equal(arrays["human_force"][0], np.zeros(3, np.float32))
    trace = recorder.trace_arrays()
    assert np.all(trace["alpha"] == 1.0) and np.all(np.isnan(trace["sigma_norm"]))
