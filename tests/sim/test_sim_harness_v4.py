"""Harness v4 (issue 41): the joint-torque stop from one documented set (and the robot bridge on
the same one), unintended motion after reaching, grip loss apart, the latency of the loop it
models, the hold window and the front camera."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from sim_test_utils import load_configs

from pact.config.registry import validate_config
from pact.control.runtime_config import LatencyModel, latency_settings
from pact.experiment.mechanism import parse_follower, run_condition_trial
from pact.experiment.pipeline import compose_stage
from pact.robot.config import RobotBridgeConfig
from sim.config import (
    FRANKA_ROS2_CARTESIAN_THRESHOLDS,
    FRANKA_ROS2_JOINT_THRESHOLDS,
    LIBFRANKA_EXAMPLE_COLLISION_THRESHOLDS,
)
from sim.task import OutcomeTracker, TaskConfig, failure_class

REST = np.array([0.6, 0.0, 0.525])
LIFTED = REST + np.array([0.0, 0.0, 0.15])  # sim.task.lift_height above the rest


def _bridge(cfg) -> RobotBridgeConfig:
    from omegaconf import OmegaConf

    bridge = OmegaConf.to_object(cfg.robot)  # as pact.robot.deployment builds it
    assert isinstance(bridge, RobotBridgeConfig)
    return bridge


def test_v4_stops_on_joint_torque_and_the_bridge_takes_the_same_set():
    cfg = compose_stage(["harness=v4"], None)
    assert cfg.harness_name == "v4" and cfg.human.name == "v3" and cfg.sim.name == "v4"
    assert tuple(cfg.sim.robot.reflex_thresholds) == LIBFRANKA_EXAMPLE_COLLISION_THRESHOLDS
    assert cfg.sim.robot.cartesian_reflex_thresholds is None  # the Cartesian reflex is off
    bridge = _bridge(cfg)
    assert tuple(bridge.torque_thresholds) == LIBFRANKA_EXAMPLE_COLLISION_THRESHOLDS
    assert min(bridge.force_thresholds) > 120.0  # above the partner's hardest push (push_cap)
    # the sensitivity settings move the harness and the bridge together
    cfg = compose_stage(["harness=v4", "+reflex=cartesian_franka_ros2"], None)
    assert tuple(cfg.sim.robot.cartesian_reflex_thresholds) == FRANKA_ROS2_CARTESIAN_THRESHOLDS
    assert tuple(_bridge(cfg).force_thresholds) == FRANKA_ROS2_CARTESIAN_THRESHOLDS
    cfg = compose_stage(["harness=v4", "+reflex=franka_ros2"], None)
    assert tuple(_bridge(cfg).torque_thresholds) == FRANKA_ROS2_JOINT_THRESHOLDS


def _v4_tracker(direction: str = "right") -> OutcomeTracker:
    sim_cfg, _ = load_configs("v4")
    tracker = OutcomeTracker(TaskConfig.from_config(sim_cfg["task"]), direction, REST)
    tracker.update(5.5, LIFTED, False)  # the lift's end: the reference
    return tracker


def _walk(tracker: OutcomeTracker, points: list[tuple[float, float]], t0: float = 6.0,
          reflex_at: int | None = None) -> None:
    """Box positions (x, y) at 30 Hz steps; the reflex trips at step `reflex_at`."""
    for i, (x, y) in enumerate(points):
        tracker.update(t0 + i / 30, LIFTED + np.array([x, y, 0.0]), reflex_at == i)
        if tracker.done:
            return


def _line(a: tuple[float, float], b: tuple[float, float], n: int = 20):
    return [tuple(np.add(a, np.multiply(np.subtract(b, a), (i + 1) / n))) for i in range(n)]


def test_moving_back_after_reaching_is_unintended_motion_at_3_cm_and_read_at_5_and_10():
    # right is +y: reach 0.26 m, then 4 cm back along the line; still beyond 0.20 m at the end
    tracker = _v4_tracker("right")
    _walk(tracker, _line((0, 0), (0, 0.26)) + _line((0, 0.26), (0, 0.22)))
    assert tracker.finish() == (False, "unintended_motion")
    assert tracker.outcomes_by_threshold() == {"0.03": "unintended_motion", "0.05": "success",
                                               "0.1": "success"}
    assert tracker.unintended_m == pytest.approx(0.04, abs=1e-6)


def test_sideways_after_reaching_counts_and_going_on_along_the_line_does_not():
    tracker = _v4_tracker("right")
    _walk(tracker, _line((0, 0), (0, 0.22)) + _line((0, 0.22), (0, 0.28))
          + _line((0, 0.28), (0.06, 0.28)))  # on along +y (fine), then 6 cm backward (+x)
    assert tracker.outcomes_by_threshold() == {"0.03": "unintended_motion",
                                               "0.05": "unintended_motion", "0.1": "success"}
    diagonal = _v4_tracker("right")  # on along the line and 6 cm backward at once
    _walk(diagonal, _line((0, 0), (0, 0.22)) + _line((0, 0.22), (0.06, 0.28)))
    assert diagonal.finish() == (False, "unintended_motion")
    on_along = _v4_tracker("right")
    _walk(on_along, _line((0, 0), (0, 0.22)) + _line((0, 0.22), (0, 0.29)))
    assert on_along.finish() == (True, None) and on_along.unintended_m < 1e-9


def test_the_earlier_of_unintended_motion_and_a_stop_is_the_outcome():
    tracker = _v4_tracker("right")
    # reach, 4 cm back (over 3 cm, under 5), then the reflex trips: the stop came second at 3 cm
    # and first at 5 and 10 cm
    _walk(tracker, _line((0, 0), (0, 0.26)) + _line((0, 0.26), (0, 0.22)) + [(0, 0.22)],
          reflex_at=40)
    assert tracker.finish() == (False, "unintended_motion")
    assert tracker.stop_reason == "torque_limit"
    assert tracker.outcomes_by_threshold() == {"0.03": "unintended_motion",
                                               "0.05": "torque_limit", "0.1": "torque_limit"}


def test_motion_before_the_reach_is_not_unintended_and_v3_has_no_such_rule():
    tracker = _v4_tracker("right")
    _walk(tracker, _line((0, 0), (0.05, 0.05)) + _line((0.05, 0.05), (0, 0.25)))
    assert tracker.finish() == (True, None)
    sim_cfg, _ = load_configs("v3")
    v3 = OutcomeTracker(TaskConfig.from_config(sim_cfg["task"]), "right", REST)
    v3.update(5.5, LIFTED, False)
    _walk(v3, _line((0, 0), (0, 0.26)) + _line((0, 0.26), (0, 0.22)))
    assert v3.finish() == (True, None) and v3.outcomes_by_threshold() == {}


def test_grip_loss_is_its_own_failure_class():
    assert failure_class("drop") == failure_class("partner_released") == "grip_loss"
    for reason in ("torque_limit", "unintended_motion", "wrong_direction", "left_target",
                   "timeout"):
        assert failure_class(reason) == "robot"
    assert failure_class(None) is None


def test_latency_is_the_loops_rounded_up_and_v3_keeps_its_rule():
    v4 = compose_stage(["harness=v4"], None).eval
    model = LatencyModel(True, v4.inference_latency_s, v4.camera_frame_age_s, v4.latency_rounding)
    assert model.delay_steps(0.0, 30) == 2  # ceil((0.029 + 0.033) x 30)
    period = compose_stage(["harness=v4", "+latency=inference_period"], None).eval
    assert dataclasses.replace(model, inference_latency_s=period.inference_latency_s
                               ).delay_steps(0.0, 30) == 5  # ceil((0.133 + 0.033) x 30)
    assert LatencyModel(True, 0.1, 0.0, "ceil").delay_steps(0.0, 30) == 3  # not 4 by float error
    v3 = compose_stage(["harness=v3"], None).eval
    assert latency_settings(v3) == {"delay_by_latency": True, "inference_latency_s": 0.047}
    assert LatencyModel(True, v3.inference_latency_s).delay_steps(0.0, 30) == 1  # floor
    with pytest.raises(ValueError, match="rounding='nearest'"):
        LatencyModel(True, 0.1, 0.0, "nearest")
    with pytest.raises(Exception, match="eval.latency_rounding='up'"):
        validate_config(compose_stage(["harness=v4", "eval.latency_rounding=up"], None))


def _expert_trial(harness: str) -> dict:
    sim_cfg, human_cfg = load_configs(harness)
    kind, plan = parse_follower("expert")
    return run_condition_trial({
        "condition": {"name": "expert@high", "follower": "expert", "kind": kind, "plan": plan,
                      "gains": "high"},
        "spec": {"index": 0, "direction": "right", "seed": 300004},
        "sim": sim_cfg, "human": human_cfg})


def test_v4_trial_holds_5_5_s_after_the_plan_and_the_camera_faces_across_the_desk():
    sim_cfg, _ = load_configs("v4")
    assert sim_cfg["camera"]["fov_deg"] == 42.0 and sim_cfg["camera"]["eye"][1] < -1.0
    v3_view = compose_stage(["+camera=three_quarter"], None).sim.camera  # v3's view by name
    assert list(v3_view.eye) == load_configs("v3")[0]["camera"]["eye"]
    v4, v3 = _expert_trial("v4"), _expert_trial("v3")
    assert v4["success"] and v3["success"], (v4["failure_reason"], v3["failure_reason"])
    details = v4["details"]
    assert details["failure_class"] is None and details["unintended_motion_m"] < 0.03
    assert set(details["outcome_by_unintended_m"].values()) == {"success"}
    guard = details["command_guard"]  # every tick guarded, and what it did counted
    assert guard["rejected"] == 0 and guard["ticks_acted"] >= max(
        guard[k] for k in ("gains_clamped", "position_clamped", "rate_limited", "error_bounded"))
    assert "command_guard" not in v3["details"]  # v1-v3 run as they were measured
    # the same partner and plan: v4's trial ends 5.5 s after the plan, v3's 3 s
    assert v4["duration_s"] - v3["duration_s"] == pytest.approx(2.5, abs=0.04)
    assert v4["steps"] < sim_cfg["episode_steps"]  # not the backstop
