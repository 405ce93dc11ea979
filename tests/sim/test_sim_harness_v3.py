"""Harness v3 (issue 29): the paper's scoring, the trial's end, a partner who holds its target,
a grip with a human latency, patience from the partner's side and one coherent reflex set.

Each rule is checked on synthetic states or the kinematic partner rig where it can be, and once
in the physics where only the physics shows it; each test fails when its rule is removed.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from partner_rig import ONSET, STILL, drive, make_partner, moving
from sim_test_utils import group_file, load_configs

from pact.experiment.mechanism import parse_follower, run_condition_trial
from sim.config import (
    FRANKA_ROS2_CARTESIAN_THRESHOLDS,
    FRANKA_ROS2_JOINT_THRESHOLDS,
    LIBFRANKA_EXAMPLE_CARTESIAN_THRESHOLDS,
    LIBFRANKA_EXAMPLE_COLLISION_THRESHOLDS,
    ConfigError,
    TaskConfig,
    as_human_config,
)
from sim.task import DIRECTION_VECTORS, OutcomeTracker

REST = np.array([0.6, 0.0, 0.525])  # the box at rest (the tracker's start)


def _tracker(direction: str, harness: str = "v3") -> tuple[OutcomeTracker, TaskConfig]:
    sim_cfg, _ = load_configs(harness)
    task = TaskConfig.from_config(sim_cfg["task"])
    return OutcomeTracker(task, direction, REST), task


def _lifted(task: TaskConfig, offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    return REST + np.array([0.0, 0.0, task.lift_height]) + np.asarray(offset)


def _run(direction: str, path: list, harness: str = "v3") -> tuple[str | None, OutcomeTracker]:
    """Feed box offsets (one per second after the lift) and finish: the failure reason."""
    tracker, task = _tracker(direction, harness)
    t0 = task.schedule.lift_end_s
    tracker.update(t0, _lifted(task), False)
    for i, offset in enumerate(path, start=1):
        if tracker.update(t0 + i, _lifted(task, offset), False) is not None:
            return tracker.failure_reason, tracker
    return tracker.finish()[1], tracker


def test_v3_scores_where_the_box_is_at_the_end():
    right = DIRECTION_VECTORS["right"]
    assert _run("right", [0.21 * right])[0] is None  # there at the end: success
    # reached, then carried 10 cm back (the paper's right-then-backward failures)
    reason, tracker = _run("right", [0.21 * right, 0.11 * right])
    assert reason == "left_target" and tracker.reached and tracker.first_reach_at_s is not None
    assert tracker.max_along == pytest.approx(0.21)  # the measures stay
    # v2 counted the same path a success: first reach, never cleared
    assert _run("right", [0.21 * right, 0.11 * right], "v2")[0] is None
    # at the target but 11 cm off the line at the end: not success
    assert _run("right", [0.21 * right + [0.11, 0, 0]])[0] == "left_target"


def test_v3_has_no_early_stop_only_a_clear_excursion():
    forward = DIRECTION_VECTORS["forward"]
    # 6 cm against the direction ends a v2 trial at once; on v3 the trial goes on ...
    assert _run("forward", [-0.06 * forward], "v2")[0] == "wrong_direction"
    reason, tracker = _run("forward", [-0.06 * forward, 0.16 * forward])
    assert reason is None  # ... and the partner got its box there after all
    # ... unless the box reaches another direction's success distance (backward: 0.20 m)
    reason, tracker = _run("forward", [-0.10 * forward, -0.20 * forward, 0.16 * forward])
    assert reason == "wrong_direction" and len(tracker.last_displacement) == 2
    # never at the target and 12 cm sideways at the end: unintended motion judged at the end
    assert _run("forward", [[0.0, 0.12, 0.0]])[0] == "wrong_direction"
    # never at the target, on the line: the target was never reached
    assert _run("forward", [0.10 * forward])[0] == "timeout"


def test_v3_rules_are_checked_options():
    with pytest.raises(ConfigError, match="TaskConfig.scoring"):
        TaskConfig(scoring="first_touch")
    with pytest.raises(ConfigError, match="TaskConfig.trial_end"):
        TaskConfig(trial_end="never")


def test_v3_partner_holds_the_box_at_its_target(world):
    u = DIRECTION_VECTORS["right"]
    # the box follows the plan to its end (0.28 m), then is pulled 8 cm back toward the start
    path = moving((ONSET, 3.0, 0.28 * u), (ONSET + 5.0, 0.5, -0.08 * u))
    human = _human("v3")
    run = drive(make_partner(world, "right", human), world, path, ONSET + 8.0)
    late = run["t"] > ONSET + 5.5 + 1.0 + 0.1  # past the pull and the 1 s patience
    assert run["escalation"][late].max() > 10.0  # it insists ...
    # ... toward its target: the arm's force along u grows beyond the spring alone
    assert (run["force"][late] @ u).max() > 400.0 * 0.08 + 10.0
    # v2's partner never insists once the box had reached the success distance
    v2 = drive(make_partner(world, "right"), world, path, ONSET + 8.0)
    assert v2["escalation"].max() == 0.0


def test_v3_partner_pushes_a_drifting_box_back_to_its_line(world):
    u = DIRECTION_VECTORS["forward"]
    side = np.array([0.0, 0.06, 0.0])  # 6 cm off the line while being carried
    path = moving((ONSET, 3.0, 0.20 * u), (ONSET + 1.0, 0.3, side))
    run = drive(make_partner(world, "forward", _human("v3")), world, path, ONSET + 4.0)
    assert run["escalation"].max() > 10.0
    assert run["force"][-1][1] < -400.0 * 0.06 - 10.0  # spring and insisting both push back


def test_v3_grip_answers_an_unexpected_load_late(world):
    # a sudden sideways pull on the hand: the grip target jumps; v3's grip starts 75 ms later
    side = moving((ONSET, 0.002, [0.0, 0.05, 0.0]))
    rise = {}
    for name in ("v2", "v3"):
        human = _human(name)
        human["hand"]["escalation_limits"] = "grip_floor_and_goal"  # the grip alone differs
        run = drive(make_partner(world, "left", human, squeeze_max=45.0), world, side,
                    ONSET + 0.3)
        t, squeeze = run["t"], run["squeeze"]
        before = squeeze[np.searchsorted(t, ONSET) - 1]
        rise[name] = t[np.argmax(squeeze > before + 0.5)]
    assert rise["v2"] - ONSET < 0.02
    assert 0.07 <= rise["v3"] - ONSET <= 0.1


def test_v3_patience_is_a_partner_population_axis():
    ranges = {name: _human(name)["distributions"]["escalation_delay_s"]
              for name in ("v3", "v3_impatient", "v3_patient")}
    assert ranges["v3"][0] <= 0.3  # includes a partner who insists at its own reaction time
    assert ranges["v3_impatient"][1] < ranges["v3_patient"][0]
    assert _human("v2")["distributions"]["escalation_delay_s"][0] >= 1.0  # v2 kept as it was


def test_v3_still_partner_insists_soon(world):
    # an impatient partner on a box that never moves insists within a second of its onset
    run = drive(make_partner(world, "forward", _human("v3"), escalation_delay_s=0.3),
                world, STILL, ONSET + 1.5)
    first = run["t"][np.argmax(run["escalation"] > 0)]
    assert ONSET + 0.3 - 0.004 <= first < ONSET + 0.4  # (counted from the onset tick)


def test_v3_reflexes_are_one_documented_set():
    from pact.experiment.pipeline import compose_stage

    cfg = compose_stage(["harness=v3"], None)
    assert tuple(cfg.sim.robot.reflex_thresholds) == FRANKA_ROS2_JOINT_THRESHOLDS
    assert tuple(cfg.sim.robot.cartesian_reflex_thresholds) == FRANKA_ROS2_CARTESIAN_THRESHOLDS
    cfg = compose_stage(["harness=v3", "+reflex=libfranka_example"], None)
    assert tuple(cfg.sim.robot.reflex_thresholds) == LIBFRANKA_EXAMPLE_COLLISION_THRESHOLDS
    assert (tuple(cfg.sim.robot.cartesian_reflex_thresholds)
            == LIBFRANKA_EXAMPLE_CARTESIAN_THRESHOLDS)
    assert cfg.harness_name == "v3" and cfg.human.name == "v3"


def test_v3_trial_ends_a_hold_window_after_the_plan_and_misreads_show():
    sim_cfg, human_cfg = load_configs("v3")
    rows = {}
    for follower in ("expert", "misread_10cm"):
        kind, plan = parse_follower(follower)
        rows[follower] = run_condition_trial({
            "condition": {"name": f"{follower}@high", "follower": follower, "kind": kind,
                          "plan": plan, "gains": "high"},
            "spec": {"index": 0, "direction": "right", "seed": 300004},
            "sim": sim_cfg, "human": human_cfg})
    expert = rows["expert"]
    assert expert["success"] and expert["steps"] < sim_cfg["episode_steps"]
    measures = expert["details"]["measures"]
    assert measures["rms_tau_ext_hold_nm"] is not None  # it held, and the hold was measured
    assert measures["final_position_error_m"] < 0.01
    # the same partner, a follower that misreads the end: it leaves the target (or the partner's
    # insisting trips a reflex); a v2 trial would have scored it a success at first reach
    misread = rows["misread_10cm"]
    assert misread["failure_reason"] in ("left_target", "torque_limit")
    assert misread["details"]["measures"]["resisted_work_j"] > measures["resisted_work_j"]


def _human(name: str) -> dict:
    """conf/human/<name>.yaml over the typed defaults, as a plain dict."""
    return dataclasses.asdict(as_human_config(group_file("human", name)))
