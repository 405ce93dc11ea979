"""Outcome classification of the transport task: the rules on synthetic states, each failure
reason reached by physics in the world, and the first reach that every table times."""

from __future__ import annotations

import numpy as np
import pytest
from sim_test_utils import load_configs

from pact.common.results import TrialSpec
from pact.control.recorder import EpisodeRecorder
from pact.experiment.agents import ScriptedAgent, resolve_gains
from pact.experiment.mechanism import trial_metrics
from pact.experiment.trials import harness_episode
from pact.experiment.trials import run_scripted_trial as run_trial
from sim.task import (
    DIRECTION_VECTORS,
    DIRECTIONS,
    OutcomeTracker,
    Phase,
    TaskConfig,
    first_reach_row,
    partner_onset_row,
)


def _tracker(direction: str = "right") -> tuple[OutcomeTracker, TaskConfig, np.ndarray]:
    sim_cfg, _ = load_configs()
    task = TaskConfig.from_config(sim_cfg["task"])
    rest = np.array([0.6, 0.0, 0.525])
    return OutcomeTracker(task, direction, rest), task, rest


def _lifted(rest: np.ndarray, task: TaskConfig, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    return rest + np.array([0.0, 0.0, task.lift_height]) + np.asarray(offset)


def test_direction_vectors_are_the_partners_view():
    assert set(DIRECTION_VECTORS) == set(DIRECTIONS)
    for vector in DIRECTION_VECTORS.values():
        assert np.isclose(np.linalg.norm(vector), 1.0) and vector[2] == 0.0
    # the partner stands at +x facing -x: forward is toward the robot, its left is -y
    np.testing.assert_array_equal(DIRECTION_VECTORS["forward"], [-1, 0, 0])
    np.testing.assert_array_equal(DIRECTION_VECTORS["backward"], [1, 0, 0])
    facing = DIRECTION_VECTORS["forward"]
    np.testing.assert_allclose(np.cross([0, 0, 1], facing), DIRECTION_VECTORS["left"])
    np.testing.assert_array_equal(DIRECTION_VECTORS["right"], -DIRECTION_VECTORS["left"])


def test_rules_success_needs_reach_and_no_later_failure():
    tracker, task, rest = _tracker("right")
    t0 = task.schedule.lift_end_s
    assert tracker.update(t0, _lifted(rest, task), False) is None
    assert tracker.update(t0 + 1, _lifted(rest, task, (0.0, 0.21, 0.0)), False) is None
    assert tracker.reached
    assert tracker.finish() == (True, None)

    tracker, task, rest = _tracker("right")
    tracker.update(t0, _lifted(rest, task), False)
    tracker.update(t0 + 1, _lifted(rest, task, (0.0, 0.21, 0.0)), False)
    # reached, then carried off backward (the paper's right-then-backward failures)
    reason = tracker.update(t0 + 2, _lifted(rest, task, (0.11, 0.21, 0.0)), False)
    assert reason == "wrong_direction"
    assert tracker.finish() == (False, "wrong_direction")


def test_the_tracker_times_the_first_reach_not_the_one_that_held():
    tracker, task, rest = _tracker("right")
    t0 = task.schedule.lift_end_s
    for dt, along in ((0, 0.0), (1, 0.21), (2, 0.15), (3, 0.21)):  # there, off, back
        assert tracker.update(t0 + dt, _lifted(rest, task, (0.0, along, 0.0)), False) is None
    assert tracker.first_reach_at_s == t0 + 1
    assert tracker.finish() == (True, None)


def test_rules_each_failure_reason():
    t0 = _tracker()[1].schedule.lift_end_s
    tracker, task, rest = _tracker("forward")
    tracker.update(t0, _lifted(rest, task), False)
    assert tracker.update(t0 + 1, _lifted(rest, task, (0.051, 0, 0)), False) == "wrong_direction"

    tracker, task, rest = _tracker("forward")
    tracker.update(t0, _lifted(rest, task), False)
    fall = -task.drop_fraction * task.lift_height - 0.001
    assert tracker.update(t0 + 1, _lifted(rest, task, (0, 0, fall)), False) == "drop"

    tracker, task, rest = _tracker("left")
    assert tracker.update(1.0, rest, True) == "torque_limit"  # the reflex counts at any time
    assert tracker.done

    tracker, task, rest = _tracker("left")
    tracker.update(t0, _lifted(rest, task), False)
    tracker.update(t0 + 1, _lifted(rest, task, (0.0, -0.1, 0.0)), False)  # 0.10 < 0.20 m
    assert tracker.finish() == (False, "timeout")
    # forward succeeds at 0.15 m
    tracker, task, rest = _tracker("forward")
    tracker.update(t0, _lifted(rest, task), False)
    tracker.update(t0 + 1, _lifted(rest, task, (-0.151, 0.0, 0.0)), False)
    assert tracker.finish() == (True, None)


def test_resolve_gains_accepts_profiles_and_rejects_bad_input():
    name, K, D = resolve_gains("fixed_low")
    assert name == "low" and K[0] == 70 and D[2] == 12
    name, K, _ = resolve_gains({"K": [1] * 7, "D": [0] * 7})
    assert name == "custom" and K.shape == (7,)
    with pytest.raises(ValueError, match="expected one of"):
        resolve_gains("stiff")
    with pytest.raises(ValueError, match="7 non-negative"):
        resolve_gains({"K": [1] * 6, "D": [0] * 7})


# --------------------------------------------------------------------------- physics


def _trial(direction, gains, controller, sim_cfg=None, seed=3):
    default_sim, human_cfg = load_configs()
    _, meta = run_trial(sim_cfg or default_sim, human_cfg, direction, gains, seed, controller,
                        record=False, render=False)
    return meta


def test_physics_drop_when_nobody_pushes_after_a_backward_lead():
    # the partner leads toward itself; a robot that holds does not push the box after the palm
    meta = _trial("backward", "high", "hold")
    assert meta["failure_reason"] == "drop"


def test_physics_wrong_direction_when_a_stiff_robot_drives_the_other_way():
    meta = _trial("forward", "high", "wrong")
    assert meta["failure_reason"] == "wrong_direction"
    assert meta["box_displacement"] < 0  # the box went the robot's way, not the partner's


def test_physics_torque_limit_and_timeout_depend_on_the_reflex_threshold():
    # A stiff robot that holds against a forward push: tau_ext grows with the partner's
    # escalating push. With low thresholds the reflex trips; with unreachable ones nothing moves
    # the box far enough and the recording ends (timeout).
    sim_cfg, _ = load_configs()
    sim_cfg["robot"]["reflex_thresholds"] = [8.0] * 7
    meta = _trial("forward", "high", "hold", sim_cfg)
    assert meta["failure_reason"] == "torque_limit"
    assert max(meta["peak_abs_external_torque"]) > 8.0

    sim_cfg, _ = load_configs()
    sim_cfg["robot"]["reflex_thresholds"] = [80.0] * 7
    meta = _trial("forward", "high", "hold", sim_cfg)
    assert meta["failure_reason"] == "timeout"
    assert meta["box_displacement"] < 0.15
    assert max(meta["peak_abs_external_torque"]) > 10.0  # the fight shows in tau_ext


def test_phase_labels_follow_the_task_sequence():
    sim_cfg, human_cfg = load_configs()
    record, meta = run_trial(sim_cfg, human_cfg, "left", "low", 5, "expert", render=False)
    assert meta["success"]
    phases = record["phase"].astype(int)
    assert np.all(np.diff(phases) >= 0), "phases only move forward"
    assert set(phases) == {int(p) for p in Phase}


def test_the_first_reach_is_one_time_in_the_tracker_the_trace_and_every_table():
    """The tracker's first_reach_at_s (s after the start), the trace's first reach row, and the
    time to target (from the partner's onset) that results, claim, sweep and mechanism gate show,
    on one harness v3 trial."""
    sim_cfg, human_cfg = load_configs("v3")
    recorder = EpisodeRecorder(frames=False)

    def inspect(env):
        robot = env.world.robot
        trace = recorder.trace_arrays()
        metrics = trial_metrics(trace, env.tracker.success_distance, env.obs_hz,
                                lambda q: robot.pad_pose(np.asarray(q, dtype=float))[0])
        return trace, metrics, env.tracker.success_distance, env.partner.timeline.push_onset

    result, (trace, metrics, distance, push_onset) = harness_episode(
        sim_cfg, human_cfg, TrialSpec(0, "left", 300_004),
        lambda env: ScriptedAgent.at_fixed_gains("expert", env, "high"), recorder,
        inspect=inspect)
    hz = float(sim_cfg["obs_hz"])
    assert result.success
    reach = first_reach_row(trace["box_displacement"], trace["phase"], distance)
    onset = partner_onset_row(trace["phase"])
    assert reach / hz == pytest.approx(result.details["first_reach_at_s"], abs=1e-9)
    assert (onset - 1) / hz < push_onset <= onset / hz  # the first row at or after the onset
    measured = result.details["measures"]["time_to_target_s"]  # results.json, claim, sweep
    assert measured == metrics["time_to_target_s"] == (reach - onset) / hz  # the gate
    assert measured == pytest.approx(result.details["first_reach_at_s"] - onset / hz)
    assert metrics["peak_partner_force_n"] == result.details["measures"]["peak_partner_force_n"]
