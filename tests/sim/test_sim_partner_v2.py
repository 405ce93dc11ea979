"""Partner v2 (issue 14, item 1): each behaviour on a kinematic box, against v1 where they differ.

The partner is driven tick by tick with the box placed by the test and the hand riding on the
box's +x face (no robot, no contact physics): what its arm commands follows from its plan alone.
Each test fails when its behaviour is removed from sim/human.py / sim/partner_plan.py or from
conf/human/v2.yaml.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest
from partner_rig import (
    DT,
    ONSET,
    ROOT,
    STILL,
    drive,
    force_along,
    human_v1,
    human_v2,
    make_partner,
    moving,
)

from sim.config import SimConfig, as_human_config
from sim.human import sample_human_params
from sim.partner_plan import WarpedPlan, minimum_jerk
from sim.task import DIRECTION_VECTORS


def test_the_hand_resists_a_box_driven_the_wrong_way(world):
    u = DIRECTION_VECTORS["left"]
    wrong = moving((ONSET + 1.0, 0.5, -0.05 * u))  # 5 cm against u
    patient = dict(escalation_delay_s=10.0)  # the arm's spring alone, no insisting yet
    v2 = drive(make_partner(world, "left", **patient), world, wrong, ONSET + 2.5)
    along = v2["force"][-1] @ u
    assert along > 400.0 * 0.05, along  # K_arm x (the 5 cm wrong way + the lead it had)
    # v1 follows the box: its intended point comes back with it, nothing resists
    v1 = drive(make_partner(world, "left", human_v1(), **patient), world, wrong, ONSET + 2.5)
    assert v1["force"][-1] @ u < 400.0 * 0.031


def test_the_hand_holds_its_line_sideways(world):
    # the robot pushes the box (and the hand on it) 3 cm off the partner's line
    u = DIRECTION_VECTORS["forward"]
    side = moving((ONSET + 0.5, 0.3, [0.0, 0.03, 0.0]))
    partner = make_partner(world, "forward", escalation_delay_s=10.0)
    run = drive(partner, world, side, ONSET + 1.5)
    assert run["force"][-1][1] == pytest.approx(-400.0 * 0.03, rel=0.02)
    assert abs(run["force"][-1] @ u) < 400.0 * 0.031  # still only the lead along u


def test_the_plan_waits_for_a_lagging_box_and_never_runs_away_or_back(world):
    partner = make_partner(world, "right")
    u = DIRECTION_VECTORS["right"]
    still, back = ONSET + 4.0, ONSET + 5.0

    # still for 4 s after the onset, then 3 cm the wrong way, then along u to 0.30 m
    box = moving((still, 1.0, -0.03 * u), (back, 2.0, 0.33 * u))

    run = drive(partner, world, box, ONSET + 9.0)
    t, progress = run["t"], run["progress"]
    waiting = (t > ONSET) & (t < still)
    assert progress[waiting].max() <= 0.03 + 1e-9  # never more than the lead ahead of the box
    assert np.all(np.diff(progress) >= -1e-12)  # never back with the box
    assert progress[-1] == pytest.approx(0.28)  # and it finishes once the box comes
    assert partner.timeline.transport_end > ONSET + 3.0 + 4.0  # later than its clock said


def test_the_arm_co_contracts_under_sustained_conflict_only(world):
    u = DIRECTION_VECTORS["left"]
    partner = make_partner(world, "left", cocontraction_gain=2.5)
    brief = moving((ONSET + 1.0, 0.02, -0.08 * u), (ONSET + 1.12, 0.02, 0.08 * u))
    run = drive(partner, world, brief, ONSET + 2.0)
    assert run["factor"].max() == 1.0  # 0.1 s off the plan: shorter than a reaction time
    sustained = moving((ONSET + 1.0, 0.2, -0.08 * u))
    run = drive(make_partner(world, "left", cocontraction_gain=2.5), world, sustained,
                ONSET + 3.0)
    assert run["factor"][-1] > 2.45  # K_eff -> 2.5 K_arm after the delay and rise
    along = run["force"][:, :] @ u
    assert along[-1] > 2.4 * 400.0 * 0.08  # resisting with the stiffened arm ...
    assert np.linalg.norm(run["force"], axis=1).max() <= 90.0 + 1e-9  # ... capped by the push cap


def test_backward_the_palm_never_eases_below_the_grip_floor(world):
    # a box that never comes: the partner waits, insists, and still keeps its palm on the box
    partner = make_partner(world, "backward", escalation_delay_s=1.0)
    run = drive(partner, world, STILL, ONSET + 8.0)
    pressing = run["t"] > 3.6  # after the squeeze ramp
    assert run["escalation"].max() > 50.0  # it did insist
    assert run["press"][pressing].min() >= partner.grip_floor - 1e-9
    v1 = make_partner(world, "backward", human_v1(), escalation_delay_s=1.0)
    assert drive(v1, world, STILL, ONSET + 8.0)["press"].min() < 0.0  # lets go


def test_escalation_stops_at_the_success_distance(world):
    u = DIRECTION_VECTORS["right"]
    to_goal = moving((ONSET, 1.5, 0.205 * u))  # past 0.20 m, short of the plan's 0.28 m
    run = drive(make_partner(world, "right"), world, to_goal, ONSET + 8.0)
    assert run["escalation"].max() == 0.0
    human = human_v2()
    human["hand"]["escalation_limits"] = "none"  # without the goal, it insists on its 0.28 m
    run = drive(make_partner(world, "right", human), world, to_goal, ONSET + 8.0)
    assert run["escalation"].max() > 10.0


def test_patience_covers_the_control_loops_latency(world):
    human = human_v2()
    assert human["distributions"]["escalation_delay_s"][0] >= 1.0  # > 0.3-0.4 s loop lag + slack
    patience = sample_human_params(human, "forward", 11).escalation_delay_s
    partner = make_partner(world, "forward", escalation_delay_s=patience)
    run = drive(partner, world, STILL, ONSET + patience + 1.0)
    first = run["t"][np.argmax(run["escalation"] > 0)]
    assert first >= ONSET + patience - 2 * DT and patience >= 1.0  # (counted from the onset)


def test_the_lead_builds_over_its_ramp(world):
    # a box that does not move yet: the lead force K_arm L(t) rises over the ramp
    slow = drive(make_partner(world, "left", lead_ramp_s=1.0, escalation_delay_s=10.0), world,
                 STILL, ONSET + 3.0)
    at_once = drive(make_partner(world, "left", escalation_delay_s=10.0), world,
                    STILL, ONSET + 3.0)
    u = DIRECTION_VECTORS["left"]
    full = 400.0 * 0.03  # K_arm x lead
    assert force_along(at_once, u, 0.01) == pytest.approx(full, rel=0.01)  # a step without it
    assert force_along(slow, u, 0.25) == pytest.approx(full * 0.1035, rel=0.05)  # s(0.25)
    assert force_along(slow, u, 0.5) == pytest.approx(full * 0.5, rel=0.05)  # s(0.5)
    assert force_along(slow, u, 1.5) == pytest.approx(full, rel=0.01)  # the whole lead, then


def ambiguity_window(params, follows_plan: bool, force: float = 2.0) -> float:
    """s from the lead onset until a box that has not moved yet feels `force` N of lead (what a
    follower can first detect): K_arm L(t) in v2, K_arm min(D s(t / T), lead) in v1."""
    plan = WarpedPlan(params.transport_distance, params.transport_duration_s,
                      params.lead_distance, params.lead_ramp_s)
    for i in range(1, 5000):
        t = i * DT
        plan.advance(t, DT, 0.0)
        planned = params.transport_distance * minimum_jerk(t / params.transport_duration_s)
        lead = plan.progress if follows_plan else min(planned, params.lead_distance)
        if params.arm_stiffness * lead >= force:
            return t
    return math.inf


def test_timing_ranges_vary_the_ambiguity_window():
    windows = {}
    for name, human in (("v1", human_v1()), ("v2", human_v2())):
        follows_plan = human["hand"]["intended_path"] == "plan"
        params = [sample_human_params(human, "left", 3000 + i) for i in range(200)]
        windows[name] = np.array([ambiguity_window(pr, follows_plan) for pr in params])
    spread = {k: np.percentile(w, 90) - np.percentile(w, 10) for k, w in windows.items()}
    # v2 (ramp x lead size): 10-90 % 0.13-0.45 s; v1 (plan speed x lead size): 0.33-0.50 s
    assert spread["v2"] > 0.25 > spread["v1"], spread


def test_v1_draws_and_records_are_untouched_by_v2():
    v1, v2 = (sample_human_params(h, "backward", 5) for h in (human_v1(), human_v2()))
    v1_dict = v1.as_dict()
    assert "lead_ramp_s" not in v1_dict and "cocontraction_gain" not in v1_dict
    for name in ("squeeze", "arm_stiffness", "push_cap", "tremor_phases", "pause_s"):
        assert getattr(v1, name) == getattr(v2, name)  # same stream, same draws
    assert 0.3 <= v2.lead_ramp_s <= 1.5 and 2.0 <= v2.cocontraction_gain <= 3.0


def test_hydra_composes_human_v2():
    from hydra import compose, initialize_config_dir

    import pact.config.registry  # noqa: F401  (registers the schema)

    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        cfg = compose("config", overrides=["human=v2"])
    human = as_human_config(cfg.human)
    assert human == as_human_config(human_v2())
    assert human.hand.intended_path == "plan"
    assert human.transport_distance.for_direction("backward") == [0.21, 0.225]


@pytest.mark.parametrize("direction", list(DIRECTION_VECTORS))
def test_every_v2_plan_stays_in_the_well_conditioned_workspace(direction):
    # Along the pad's path to the plan's farthest end, for a box placed anywhere in its +-1 cm
    # jitter, the expert's IK reaches the target and the translational Jacobian stays away from
    # its singularity (v1's backward plan, to 0.30 m: IK misses by 63 mm, sigma_min 0.031).
    from sim.expert import PAD_QUATERNION
    from sim.robot import FR3

    cfg = SimConfig()
    farthest = as_human_config(human_v2()).transport_distance.for_direction(direction)[1]
    rest = np.asarray(cfg.expert.rest_q, dtype=float)
    client = p.connect(p.DIRECT)
    try:
        robot = FR3(client, cfg.robot)
        for dx in (-0.01, 0.0, 0.01):
            for dy in (-0.01, 0.01):
                box = np.array([cfg.box.position_xy[0] + dx, dy,
                                cfg.desk_height + cfg.box.size[2] / 2])
                lifted = box + np.array([cfg.expert.press_depth - cfg.box.size[0] / 2, 0.0,
                                         cfg.task.lift_height])
                q = robot.inverse_kinematics(lifted, PAD_QUATERNION, rest)
                for s in np.linspace(0.0, farthest, 12):
                    target = lifted + s * DIRECTION_VECTORS[direction]
                    q = robot.inverse_kinematics(target, PAD_QUATERNION, rest, q_init=q)
                    error, _ = robot.pose_error(q, target, PAD_QUATERNION)
                    sigma = np.linalg.svd(robot.jacobian(q)[:3], compute_uv=False).min()
                    assert error < 1e-3 and sigma > 0.05, (direction, s, dx, dy, error, sigma)
    finally:
        p.disconnect(client)
