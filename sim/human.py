"""The simulated human partner: one hand on the box's far (+x) face, driven by an arm impedance.

The partner is a flat palm-sized plate (a free rigid body). Every 2 ms tick the partner's arm
applies a force and a wrist torque to it; the partner sees the robot only through physics (the
contact with the box). The force on the hand, world frame (N):

    F_spring = K_arm (p_int(t) - p_hand) - D_arm v_hand,  x part <= N(t) - N_floor   (arm)
    F_intent = clip_norm(F_spring + e(t) u, F_cap)
    N(t)     = min(N_max, max(N_0, SM r_slip |F_intent, tangential|))                   (grip)
    F_hand   = F_intent - N(t) e_x + m_hand g_up + f_tremor(t)

- p_int(t): the partner's intended hand path: hover 1 cm off the face, close in and press at the
  squeeze onset, rise with the lift, pause, then lead along the direction u. The lead follows a
  minimum-jerk plan of `transport_distance` over `transport_duration`, but the partner's hand
  never means to be more than `lead_distance` ahead of where it sees the box: people lead a
  shared object by a bounded offset and wait for it, they do not run away from it,
      p_int . u = anchor . u + min(d s(t), achieved + lead_distance).
- Arm impedance K_arm, D_arm: when the robot resists, the spring stretches and the push grows.
- A palm can only push (the plate has no adhesion). A partner who leads backward (toward itself)
  therefore signals by easing its pressure, but keeps at least `grip_floor` on the palm so the
  box does not fall: the spring's pull along +x is limited to N(t) - N_floor.
- Escalation e(t): people push harder when the object does not follow. Once the box has lagged
  the partner's plan by more than `escalation_tolerance` for longer than the partner's patience
  (`escalation_delay_s`), e grows at `escalation_rate` (N/s); it relaxes at the same rate when
  the box keeps up. Backward, insisting means pulling the palm away
  past the grip floor: a robot that does not push the box after the partner loses it (drop).
- F_cap: the most the partner's arm is willing to exert (spring + escalation together).
- Grip-load coupling (Johansson & Westling 1984): the squeeze N grows with the tangential load the
  palm must transmit (lateral push, the box's weight), with safety margin SM over the load ratio
  at which this grip gives way, up to N_max. A box of depth L squeezed between two flat patches
  of half-widths a_pad, a_hand gives way in one of two ways: it slips (load > mu N) or it yaws
  about the vertical, pivoting on the patches' edges, once the couple of the two lateral forces,
  F L, exceeds what the shifted pressure can hold, about N (a_pad + a_hand). So
      r_slip ~ max(1 / mu, L / (a_pad + a_hand))      (N of squeeze per N of tangential load)
  which a person learns within the first lift (they calibrate grip to the object); the value is
  `hand.slip_load_ratio`, measured in this world (tests/sim/test_sim_grip.py).
- f_tremor: physiological tremor, a sum of three 8-12 Hz sinusoids of total std `tremor_std`.

All per-trial values are drawn by `sample_human_params` from a human model (`HumanConfig`,
sim/human_config.py, which explains each range; conf/human/<model>.yaml holds what a model
changes), seeded per trial.

Partner v2 and v3 (conf/human/v2.yaml, v3.yaml; each behaviour off at the v1 defaults;
sim/partner_plan.py has the equations): v2's hand follows its own time-warped plan, not the box
(`hand.intended_path: plan`), its lead builds over `lead_ramp_s`, its arm co-contracts under
sustained conflict, and its escalation respects the grip floor and stops at the goal
(`hand.escalation_limits: grip_floor_and_goal`); v3's insists on where it means the box to be,
in any direction, during and after its plan (`hold_target`); its grip lags `grip_latency_s`.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pybullet as p

from sim.config import HandConfig, from_mapping
from sim.human_params import (  # noqa: F401 - re-exported
    PARAMETER_NAMES,
    V2_PARAMETER_NAMES,
    HumanParams,
    sample_human_params,
)
from sim.partner_plan import (
    CoContraction,
    WarpedPlan,
    clip_norm,
    conflict_stretch,
    limit_intent,
    minimum_jerk,
    off_target,
)
from sim.task import direction_name

__all__ = ["HumanParams", "Partner", "PartnerTimeline", "clip_norm", "minimum_jerk",
           "sample_human_params"]


@dataclass
class PartnerTimeline:
    """The partner's own timing in one trial (s from the trial start)."""

    squeeze_start: float
    squeeze_end: float
    lift_start: float
    lift_end: float
    push_onset: float
    transport_end: float


class Partner:
    """The partner's hand body and its arm, in `world` (a sim.scene.World); attaches itself.

    direction_vector: unit (3,) world vector of the instructed direction (sim.task).
    schedule: the task's nominal times (sim.config.ScheduleConfig); the partner adds its delays.
    hand_cfg: the `human.hand` section (a HandConfig or a mapping).
    success_distance: m along u the partner knows it must carry the box (its goal; v2's
        escalation stops there); None: `world.cfg.task`'s for this direction.
    """

    def __init__(self, world, params: HumanParams, direction_vector: np.ndarray, schedule,
                 hand_cfg: HandConfig | Mapping, lift_height: float,
                 success_distance: float | None = None) -> None:
        self.world = world
        self.client = world.client
        self.params = params
        self.direction = np.asarray(direction_vector, dtype=float)
        hand = from_mapping(HandConfig, hand_cfg, "human.hand")
        self.hand_size = np.asarray(hand.size, dtype=float)
        self.hand_mass = hand.mass
        self.hover_gap = hand.hover_gap
        self.squeeze_ramp_s = hand.squeeze_ramp_s
        self.grip_time_constant = hand.grip_time_constant_s
        self.wrist_stiffness = hand.wrist_stiffness
        self.wrist_damping = hand.wrist_damping
        self.skin_friction = hand.lateral_friction
        self.escalation_tolerance = hand.escalation_tolerance
        self.grip_floor = hand.grip_floor
        self.lift_height = float(lift_height)
        self.slip_load_ratio = hand.slip_load_ratio
        self.follows_plan = hand.intended_path == "plan"  # v2; "box": v1
        self.limited_escalation = hand.escalation_limits != "none"  # v2, v3: the grip floor
        self.holds_target = hand.escalation_limits == "hold_target"  # v3
        self.hold_tolerance = hand.hold_tolerance
        # v3: the grip answers its load this many ticks late (a delay line of grip targets)
        self._grip_delay = collections.deque(maxlen=round(hand.grip_latency_s / world.dt) + 1)
        self.stall_slack = hand.stall_slack
        self.success_distance = (world.cfg.task.success_distance_for(direction_name(
            self.direction)) if success_distance is None else float(success_distance))
        self.cocontraction = CoContraction(params.cocontraction_gain,
                                           hand.cocontraction_threshold,
                                           hand.cocontraction_delay_s,
                                           hand.cocontraction_rise_s, hand.cocontraction_relax_s)

        pr = params
        squeeze_start = schedule.squeeze_start_s + pr.squeeze_start_delay_s
        lift_start = schedule.lift_start_s + pr.lift_delay_s
        lift_end = lift_start + pr.lift_duration_s
        push_onset = schedule.lift_end_s + pr.pause_s
        self.timeline = PartnerTimeline(
            squeeze_start=squeeze_start,
            squeeze_end=squeeze_start + self.squeeze_ramp_s,
            lift_start=lift_start,
            lift_end=lift_end,
            push_onset=max(push_onset, lift_end),
            # v2: when the time-warped plan completes (set then; sim.task labels HOLD from it)
            transport_end=(math.inf if self.follows_plan
                           else max(push_onset, lift_end) + pr.transport_duration_s),
        )
        self.plan = WarpedPlan(pr.transport_distance, pr.transport_duration_s,
                               pr.lead_distance, pr.lead_ramp_s)

        half = (self.hand_size / 2).tolist()
        collision = p.createCollisionShape(p.GEOM_BOX, halfExtents=half,
                                           physicsClientId=self.client)
        visual = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.93, 0.75, 0.62, 1],
                                     physicsClientId=self.client)
        self.hand_id = p.createMultiBody(self.hand_mass, collision, visual, [2.0, 0.0, 1.0],
                                         physicsClientId=self.client)
        p.changeDynamics(self.hand_id, -1, lateralFriction=self.skin_friction, linearDamping=0.0,
                         angularDamping=0.0, physicsClientId=self.client)
        # the forearm, for the camera only (no collision, no mass)
        arm_visual = p.createVisualShape(p.GEOM_CAPSULE, radius=0.04, length=0.35,
                                         rgbaColor=[0.25, 0.35, 0.6, 1],
                                         physicsClientId=self.client)
        self.forearm_id = p.createMultiBody(0.0, -1, arm_visual, [2.0, 0.0, 1.5],
                                            physicsClientId=self.client)
        p.setCollisionFilterGroupMask(self.forearm_id, -1, 0, 0, physicsClientId=self.client)

        self._frequencies = 2.0 * math.pi * np.asarray(pr.tremor_frequencies_hz)
        self._phases = np.asarray(pr.tremor_phases)
        # three sinusoids of equal amplitude a have std a sqrt(3/2): scale to tremor_std per axis
        self._tremor_amplitude = pr.tremor_std / math.sqrt(1.5)
        self.anchor = np.zeros(3)
        self.escalation = 0.0
        self.escalation_direction = self.direction.copy()  # unit (3,): where e(t) pushes
        self.squeeze_command = 0.0
        self.last_arm_force = np.zeros(3)
        self.applied_force = np.zeros(3)  # the force the hand exerts on the box, last tick
        self._tick_arm_force = np.zeros(3)
        self._tick_velocity = np.zeros(3)
        self._box_at_onset: np.ndarray | None = None
        self._achieved = 0.0  # box progress along u since the partner started to lead (m)
        self._lagging_for = 0.0  # s the box has lagged the plan beyond the tolerance
        world.partner = self

    # ------------------------------------------------------------------ trial start

    def reset(self, box_position: np.ndarray) -> None:
        """Place the hand hovering `hover_gap` off the box's +x face (the partner sees the box)."""
        box_half = self.world.box_size / 2
        self.anchor = np.array([
            box_position[0] + box_half[0] + self.hand_size[0] / 2,
            box_position[1],
            box_position[2],
        ])
        start = self.anchor + np.array([self.hover_gap, 0.0, 0.0])
        p.resetBasePositionAndOrientation(self.hand_id, start.tolist(), [0, 0, 0, 1],
                                          physicsClientId=self.client)
        p.resetBaseVelocity(self.hand_id, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        self.escalation = 0.0
        self.escalation_direction = self.direction.copy()
        self.squeeze_command = 0.0
        self._grip_delay.clear()
        self._box_at_onset = None
        self._achieved = 0.0
        self._lagging_for = 0.0
        self.applied_force = np.zeros(3)
        pr = self.params
        self.plan = WarpedPlan(pr.transport_distance, pr.transport_duration_s,
                               pr.lead_distance, pr.lead_ramp_s)
        self.cocontraction.activation, self.cocontraction.conflict_for = 0.0, 0.0
        self.update_visuals()

    # ------------------------------------------------------------------ the partner's plan

    def transport_progress(self, t: float) -> float:
        """Planned fraction (0..1) of the transport distance at time t (minimum jerk)."""
        tl = self.timeline
        return minimum_jerk((t - tl.push_onset) / self.params.transport_duration_s)

    def intended_position(self, t: float) -> np.ndarray:
        """p_int(t) (3,): where the partner means its hand to be at time t."""
        tl = self.timeline
        closing = min(max((t - tl.squeeze_start) / self.squeeze_ramp_s, 0.0), 1.0)
        target = self.anchor + np.array([self.hover_gap * (1.0 - closing), 0.0, 0.0])
        lift = minimum_jerk((t - tl.lift_start) / self.params.lift_duration_s)
        target[2] += self.lift_height * lift
        if self.follows_plan:  # v2: the partner's own (time-warped) plan, not the box
            return target + self.plan.progress * self.direction
        planned = self.params.transport_distance * self.transport_progress(t)
        target += min(planned, self._achieved + self._lead_allowance(t)) * self.direction
        return target

    def _lead_allowance(self, t: float) -> float:
        """L(t) (m): lead_distance, built over lead_ramp_s from the onset (v2; v1: at once)."""
        if self.params.lead_ramp_s <= 0.0:
            return self.params.lead_distance
        return self.plan.lead_allowance(t - self.timeline.push_onset)

    def _lead_now(self, t: float) -> float:
        """The lead the partner means at t (m): 0 before its onset."""
        if t < self.timeline.push_onset:
            return 0.0
        if self.follows_plan:
            return self.plan.lead_allowance(t - self.timeline.push_onset)
        return self._lead_allowance(t)

    def squeeze_ramp(self, t: float) -> float:
        tl = self.timeline
        return min(max((t - tl.squeeze_start) / self.squeeze_ramp_s, 0.0), 1.0)

    def tremor(self, t: float) -> np.ndarray:
        """f_tremor(t) (3,) N: three 8-12 Hz sinusoids per axis."""
        return self._tremor_amplitude * np.sin(self._frequencies * t + self._phases).sum(axis=1)

    # ------------------------------------------------------------------ per tick

    def _update_escalation(self, t: float, dt: float) -> None:
        """e(t): grows while the box lags the partner's plan, relaxes otherwise (0..F_cap)."""
        tl = self.timeline
        if t < tl.push_onset:
            return
        box_position = self.world.box_state().position
        if self._box_at_onset is None:
            self._box_at_onset = box_position.copy()
        planned = self.params.transport_distance * self.transport_progress(t)
        achieved = float(np.dot(box_position - self._box_at_onset, self.direction))
        self._achieved = achieved
        rate = self.params.escalation_rate
        if self.follows_plan:  # v2: the plan waits for the box; lagging = the partner waits
            since_onset = t - tl.push_onset
            self.plan.advance(since_onset, dt, achieved)
            if self.plan.complete and math.isinf(tl.transport_end):
                tl.transport_end = t
            lagging = self.plan.waiting(since_onset, achieved, self.stall_slack)
        else:
            lagging = planned - achieved > self.escalation_tolerance
        if self.holds_target:  # v3: insist on where the box should be, read from where it is
            lagging = self._off_target(box_position, lagging)
        elif self.limited_escalation and self.goal_reached:
            lagging = False  # v2: nothing left to insist on
        if lagging:
            self._lagging_for += dt
        else:
            self._lagging_for = 0.0
        if self._lagging_for > self.params.escalation_delay_s:
            self.escalation = min(self.escalation + rate * dt, self.params.push_cap)
        else:
            self.escalation = max(self.escalation - rate * dt, 0.0)

    def _off_target(self, box_position: np.ndarray, lagging_plan: bool) -> bool:
        """v3: whether the box is off where the partner means it (sim.partner_plan.off_target);
        if so the escalation pushes toward that point."""
        offset = box_position - self._box_at_onset
        offset[2] = 0.0
        toward = off_target(offset, self.direction, self.plan, lagging_plan,
                            self.success_distance, self.hold_tolerance)
        if toward is not None:
            self.escalation_direction = toward
        return toward is not None

    @property
    def goal_reached(self) -> bool:
        """The plan is complete (its intended point reached D) or the box reached the success
        distance along u: what v2's escalation stops at."""
        if self._achieved >= self.success_distance:
            return True
        if self.follows_plan:
            return self.plan.complete
        return self._achieved + self.params.lead_distance >= self.params.transport_distance

    def arm_force(self, t: float, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """F_hand (3,) N (without the hand's own weight support) at time t."""
        pr = self.params
        deviation = self.intended_position(t) - position  # the hand off its plan (v2) / p_int
        if self.cocontraction.active:  # v2: K_eff, D_eff under sustained conflict
            stretch = conflict_stretch(deviation, self.direction, self._lead_now(t))
            factor = self.cocontraction.update(stretch, self.world.dt)
            spring = (pr.arm_stiffness * factor) * deviation
            spring -= (pr.arm_damping * math.sqrt(factor)) * velocity
        else:
            spring = pr.arm_stiffness * deviation
            spring -= pr.arm_damping * velocity
        squeeze = self.squeeze_ramp(t) * self.squeeze_command
        if squeeze > self.grip_floor:  # never ease the palm below the grip floor by leading
            spring[0] = min(spring[0], squeeze - self.grip_floor)
        intent = spring + self.escalation * self.escalation_direction
        if self.limited_escalation:  # v2: insisting never eases the palm below the floor either
            intent = limit_intent(intent, squeeze, self.grip_floor)
        intent = clip_norm(intent, pr.push_cap)
        tangential = math.hypot(intent[1], intent[2])
        coupled = pr.grip_safety_margin * self.slip_load_ratio * tangential
        self._grip_delay.append(min(pr.squeeze_max, max(pr.squeeze, coupled)))
        grip_target = self._grip_delay[0]  # v3: the load as it was grip_latency_s ago
        dt = self.world.dt
        self.squeeze_command += (dt / (self.grip_time_constant + dt)) * (
            grip_target - self.squeeze_command
        )
        self.last_arm_force = intent
        return intent + np.array([-squeeze, 0.0, 0.0]) + self.tremor(t)

    def apply(self, t: float) -> None:
        """Apply the arm's force and wrist torque for the coming tick (before stepSimulation)."""
        position, orientation = p.getBasePositionAndOrientation(self.hand_id,
                                                                physicsClientId=self.client)
        velocity, angular_velocity = p.getBaseVelocity(self.hand_id, physicsClientId=self.client)
        position = np.asarray(position)
        self._update_escalation(t, self.world.dt)
        force = self.arm_force(t, position, np.asarray(velocity))
        self._tick_arm_force = force.copy()
        self._tick_velocity = np.asarray(velocity)
        force[2] += self.hand_mass * 9.81  # the partner carries its own hand
        p.applyExternalForce(self.hand_id, -1, force.tolist(), position.tolist(), p.WORLD_FRAME,
                             physicsClientId=self.client)
        # wrist: keep the palm upright and facing -x (rotation-vector error of the orientation)
        axis_angle = p.getAxisAngleFromQuaternion(orientation)
        rotation_vector = np.asarray(axis_angle[0]) * axis_angle[1]
        torque = -self.wrist_stiffness * rotation_vector
        torque -= self.wrist_damping * np.asarray(angular_velocity)
        p.applyExternalTorque(self.hand_id, -1, torque.tolist(), p.WORLD_FRAME,
                              physicsClientId=self.client)

    def after_step(self) -> None:
        """The force the hand exerted on the box during the tick (recorded as `human_force`).

        From the hand's own momentum balance, exact for Bullet's semi-implicit Euler step:
        m (v_k+1 - v_k) / dt = F_arm + F_box_on_hand  =>  F_hand_on_box = F_arm - m a.
        """
        velocity, _ = p.getBaseVelocity(self.hand_id, physicsClientId=self.client)
        acceleration = (np.asarray(velocity) - self._tick_velocity) / self.world.dt
        self.applied_force = self._tick_arm_force - self.hand_mass * acceleration

    @property
    def stiffness_factor(self) -> float:
        """K_eff / K_arm now (1 without co-contraction)."""
        return self.cocontraction.factor

    # ------------------------------------------------------------------ looks

    def update_visuals(self) -> None:
        """Place the forearm between the hand and the partner's elbow (camera only)."""
        position, _ = p.getBasePositionAndOrientation(self.hand_id, physicsClientId=self.client)
        hand = np.asarray(position)
        elbow = hand + np.array([0.28, 0.04, 0.06])  # forearm about level, toward the partner
        axis = elbow - hand
        axis /= np.linalg.norm(axis)
        # capsule axis is local z: rotate z onto `axis`
        z = np.array([0.0, 0.0, 1.0])
        cross = np.cross(z, axis)
        quat = [*cross, 1.0 + float(np.dot(z, axis))]
        quat = (np.asarray(quat) / np.linalg.norm(quat)).tolist()
        middle = (hand + elbow) / 2 + axis * 0.02
        p.resetBasePositionAndOrientation(self.forearm_id, middle.tolist(), quat,
                                          physicsClientId=self.client)

