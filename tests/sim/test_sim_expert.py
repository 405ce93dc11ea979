"""The scripted controllers in the world: the expert succeeds, hold and wrong fail for physical
reasons, runs are deterministic, and the recording has the episode table's shapes and dtypes.

Fast versions only (rendering off, one trial per direction); the 8-trials-per-direction check at
both Table I profiles is `python -m pact.eval +exp=expert controller=fixed_low|fixed_high
eval.trials_per_direction=8` (and policy=hold|wrong)."""

from __future__ import annotations

import numpy as np
import pytest
from sim_test_utils import load_configs

from pact.experiment.trials import run_scripted_trial as run_trial
from sim.expert import RELABEL_MAX_LEAD, ScriptedController, pad_force_from_torque
from sim.task import DIRECTIONS, Phase

PHYSICAL_FAILURES = {"torque_limit", "wrong_direction", "drop"}


def test_expert_succeeds_in_every_direction_at_high_stiffness():
    sim_cfg, human_cfg = load_configs()
    trials = [run_trial(sim_cfg, human_cfg, direction, "high", 11 + i, "expert", record=False,
                        render=False)[1] for i, direction in enumerate(DIRECTIONS)]
    failed = [t for t in trials if not t["success"]]
    assert not failed, failed
    for trial in trials:
        # a follower keeps the force conflict far below the reflex thresholds
        assert max(trial["peak_abs_external_torque"]) < 15.0


@pytest.mark.parametrize("controller", ["hold", "wrong"])
def test_hold_and_wrong_fail_for_physical_reasons(controller):
    sim_cfg, human_cfg = load_configs()
    for direction in DIRECTIONS:
        _, meta = run_trial(sim_cfg, human_cfg, direction, "high", 21, controller,
                            record=False, render=False)
        assert not meta["success"], (controller, direction)
        assert meta["failure_reason"] in PHYSICAL_FAILURES | {"timeout"}, meta["failure_reason"]
        if controller == "wrong":
            assert meta["failure_reason"] in PHYSICAL_FAILURES


def test_same_seed_same_record_and_episode_table_shapes():
    sim_cfg, human_cfg = load_configs()
    sim_cfg["camera"].update(width=32, height=24, renderer="tiny")
    first, meta = run_trial(sim_cfg, human_cfg, "right", "low", 7, "expert", render=True)
    second, _ = run_trial(sim_cfg, human_cfg, "right", "low", 7, "expert", render=True)
    assert set(first) == set(second)
    for key in first:
        np.testing.assert_array_equal(first[key], second[key], err_msg=key)
    other, _ = run_trial(sim_cfg, human_cfg, "right", "low", 8, "expert", render=False)
    assert not np.array_equal(first["external_torque"], other["external_torque"])

    T = meta["length"]
    assert T == sim_cfg["episode_steps"] == 420 and meta["success"]
    expected = {
        "image": ((T, 24, 32, 3), np.uint8),
        "external_torque": ((T, 7), np.float32),
        "joint_position": ((T, 7), np.float32),
        "joint_velocity": ((T, 7), np.float32),
        "joint_target": ((T, 7), np.float32),
        "stiffness": ((T, 7), np.float32),
        "damping": ((T, 7), np.float32),
        "box_pose": ((T, 7), np.float32),
        "human_force": ((T, 3), np.float32),
        "phase": ((T,), np.int8),
    }
    for key, (shape, dtype) in expected.items():
        assert first[key].shape == shape and first[key].dtype == dtype, key
    np.testing.assert_array_equal(first["stiffness"][0], [70, 70, 230, 90, 30, 20, 10])
    assert first["image"].std() > 5  # a real picture, not a blank frame
    assert int(first["phase"][0]) == Phase.APPROACH
    for key in ("direction", "stiffness_profile", "seed", "human_model", "success",
                "failure_reason", "box_displacement", "peak_abs_external_torque", "duration_s"):
        assert key in meta


def test_pad_force_from_torque_inverts_the_static_map():
    sim_cfg, _ = load_configs()
    import pybullet as p

    from sim.robot import FR3

    client = p.connect(p.DIRECT)
    try:
        robot = FR3(client)
        q = np.asarray(sim_cfg["expert"]["rest_q"], dtype=float)
        jacobian = robot.jacobian(q)
        force = np.array([-7.0, 3.0, -1.5])
        tau = jacobian.T @ np.concatenate([force, np.zeros(3)])
        np.testing.assert_allclose(pad_force_from_torque(jacobian, tau), force, atol=1e-9)
    finally:
        p.disconnect(client)


def test_controller_rejects_unknown_kind():
    sim_cfg, _ = load_configs()
    with pytest.raises(ValueError, match="controller="):
        ScriptedController("teleop", None, sim_cfg, np.zeros(3))


@pytest.mark.parametrize("follow_measured", [False, True])
def test_a_relabelling_expert_follows_from_where_the_pad_was_carried(follow_measured):
    """DAgger's labeller (follow_measured): before committing it holds the pad where it was
    carried; once committed, a pad already carried further along the lead than the expert's own
    travel moves the plan there, a plan run on ahead of the pad is held one lead ahead of it, and
    the IK starts from the measured q; the demonstrator's expert (False) holds the lift point and
    keeps its own travel."""
    from sim.env import TransportEnv
    from sim.task import DIRECTION_VECTORS

    sim_cfg, human_cfg = load_configs()
    env = TransportEnv(sim_cfg, human_cfg, render=False)
    try:
        env.reset(seed=3, options={"direction": "right"})
        robot = env.world.robot
        expert = ScriptedController("expert", robot, sim_cfg, env.box_start,
                                    follow_measured=follow_measured)
        t = expert.schedule.lift_end_s + 2.0
        u = DIRECTION_VECTORS["right"]
        carried = expert._ik(expert.lift_point + 0.08 * u, expert.rest_q)  # pad 8 cm along u
        at_lift = expert._ik(expert.lift_point, expert.rest_q)
        expert.act(expert.schedule.lift_end_s, at_lift, np.zeros(7))  # the pad after the lift
        waiting = robot.pad_pose(expert.act(t - 1.0, carried, np.zeros(7)))[0]  # no lead yet
        if follow_measured:  # it waits where the pad is, not back at the lift point
            np.testing.assert_allclose(waiting, expert.lift_point + 0.08 * u, atol=2e-3)
        else:
            np.testing.assert_allclose(waiting, expert.lift_point, atol=2e-3)
        expert.committed_direction, expert.committed_at = "right", t - 0.5
        expert._baseline, expert._detected = np.zeros(3), ("right", t - 0.5)
        expert.travel = 0.02  # the expert's own integrator lags 6 cm behind the pad
        target = expert.act(t, carried, np.zeros(7))
        pad = robot.pad_pose(target)[0]
        travel = float(np.dot(pad - expert.lift_point, u))
        if follow_measured:
            assert expert.travel >= 0.08 - 1e-3 and travel == pytest.approx(0.08, abs=2e-3)
            assert np.abs(target - carried).max() < 0.05  # the robot's own IK branch
            expert.travel = 0.25  # an integrator that ran on while the robot trailed ...
            expert.act(t + 0.1, carried, np.zeros(7))
            assert expert.travel == pytest.approx(0.08 + RELABEL_MAX_LEAD, abs=2e-3)  # ... held
        else:
            assert expert.travel < 0.03 and travel < 0.05  # its plan stays behind the pad
    finally:
        env.close()
