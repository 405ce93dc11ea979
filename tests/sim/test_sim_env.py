"""TransportEnv mechanics: tick schedule, per-tick gain hook, interpolated targets, API errors."""

from __future__ import annotations

import numpy as np
import pytest
from sim_test_utils import load_configs

from sim.env import TransportEnv, tick_boundaries
from sim.expert import ScriptedController


def test_tick_boundaries_cover_7000_ticks_in_16_or_17_tick_steps():
    boundaries = tick_boundaries(420, 500, 30)
    counts = np.diff(boundaries)
    assert boundaries[0] == 0 and boundaries[-1] == 7000
    assert set(counts.tolist()) == {16, 17}
    assert boundaries[3] == round(3 * 500 / 30)


def test_gain_source_is_called_every_tick_and_targets_are_interpolated():
    sim_cfg, human_cfg = load_configs()
    env = TransportEnv(sim_cfg, human_cfg, render=False)
    try:
        obs, info = env.reset(seed=0, options={"direction": "left", "gains": "low"})
        assert set(obs) == {"external_torque", "joint_position", "joint_velocity"}
        ticks: list[int] = []
        K = np.full(7, 150.0)
        D = np.full(7, 10.0)

        def source(tick: int):
            ticks.append(tick)
            return K, D

        env.set_gain_source(source)
        commanded: list[np.ndarray] = []
        world_tick = env.world.tick

        def spy(q_desired, K_, D_):
            commanded.append(np.array(q_desired))
            world_tick(q_desired, K_, D_)

        env.world.tick = spy
        start = env.previous_target.copy()
        target = start + 0.01
        env.step(target)
        env.step(target)
        assert ticks == list(range(len(ticks))) and len(ticks) == 17 + 16
        np.testing.assert_allclose(commanded[16], target)  # reaches the command at step end
        np.testing.assert_allclose(commanded[0], start + (target - start) / 17)
        np.testing.assert_array_equal(env.recorder.rows["stiffness"][0], K)
    finally:
        env.close()


def test_step_errors_are_clear():
    sim_cfg, human_cfg = load_configs()
    env = TransportEnv(sim_cfg, human_cfg, render=False)
    with pytest.raises(RuntimeError, match="before reset"):
        env.step(np.zeros(7))
    env.reset(seed=1, options={"direction": "forward"})
    with pytest.raises(ValueError, match="7 finite"):
        env.step(np.full(7, np.nan))
    env.close()


def test_config_errors_name_the_key():
    sim_cfg, human_cfg = load_configs()
    del sim_cfg["box"]["mass"]
    with pytest.raises(KeyError, match="sim.box.mass"):
        TransportEnv(sim_cfg, human_cfg, render=False).reset(seed=0)
    sim_cfg, human_cfg = load_configs()
    human_cfg["distributions"]["squeeze"] = [14.0, 8.0]
    env = TransportEnv(sim_cfg, human_cfg, render=False)
    with pytest.raises(ValueError, match="squeeze"):
        env.reset(seed=0, options={"direction": "left"})
    env.close()


def test_env_runs_a_policy_loop_like_a_learned_policy_would():
    sim_cfg, human_cfg = load_configs()
    env = TransportEnv(sim_cfg, human_cfg, render=False)
    try:
        obs, info = env.reset(seed=2, options={"direction": "right", "gains": "high"})
        policy = ScriptedController("expert", env.world.robot, sim_cfg, env.box_start)
        done = False
        while not done:
            action = policy.act(env.time, obs["joint_position"].astype(float),
                                obs["external_torque"].astype(float))
            obs, reward, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        assert truncated and info["success"] and reward == 1.0
        assert info["outcome"] is None and info["box_displacement"][0] >= 0.20
    finally:
        env.close()
