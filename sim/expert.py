"""Scripted controllers of the harness: the expert demonstrator and the mechanism gate's probes.

All run the same fixed script for the approach and the lift, then differ:

- `expert` (the demonstrator): waits, and after a reaction delay infers the partner's direction
  from the measured force, then follows it. The force is what a real FR3 measures: the external
  joint torque estimate mapped to a pad wrench through the Jacobian pseudo-inverse transpose,
      F_ext = (J^T)^+ tau_ext        (tau_ext = J^T F_ext, statically)
  taken relative to a slow baseline (the squeeze it already feels while waiting). The lead is the
  direction u_k among the four with the largest Delta F . u_k once it exceeds `detect_force` for
  `reaction_time_s`. Forward and the lateral leads push or drag the pad; a backward lead unloads
  the squeeze, which shows as the same sign of Delta F . u (+x). Then the expert yields like an
  admittance along the committed direction,
      ds/dt = clip(k_adm (Delta F . u - F_dead), 0, v_max),   s <= max_travel
  and drives joint targets to the pad path p_lift + s u by inverse kinematics (joint limits, rest
  pose in the null space, warm-started from the last solution).
- `hold`: holds the lifted pose, never follows (meant with the high stiffness profile).
- `wrong`: detects the lead like the expert, then drives `wrong_distance` the opposite way
  (minimum jerk) without yielding: a confident policy that guessed the other branch.
- `wrong_then_correct`: like `wrong` for `wrong_for_s`, then follows the lead like the expert
  from where the wrong move ended: a plan that was wrong for a moment, then corrected.
- `lateness_s` (any kind): the plan acts that long after the lead was detected: a correct but
  late follower, like a policy whose loop trails the partner.
- `act_not_before_s` (any kind): the plan holds still until this time (s from the trial start;
  the mechanism gate sets it 1 s or 2 s after the partner's onset, privileged), then acts on
  the lead it detected: a follower that stays put while the direction is being conveyed.
- `terminal_misread`: the expert until its transport is over (its travel at the success
  distance and no lead for `MISREAD_AFTER_S`), then a plan that reads the end as a new start:
  it drives `misread_return_m` back toward the start (after a rightward transport, backward,
  +x: the paper's rightward failures) over `MISREAD_DURATION_S`, minimum jerk, without yielding.
- `follow_measured` (DAgger relabelling, pact.experiment.dagger): the expert labels states another
  agent drives, so its plan is re-anchored to the measured state each step. With d the pad's
  horizontal displacement since the end of the lift (measured, d_z = 0):
  the IK starts from the measured q (the label stays on the robot's own branch of the
  redundant arm); before committing, the expert holds the pad where it is, p_lift + d (it
  waits for evidence there, not back at the lift point); once committed, its travel is kept
  between the pad's measured travel and that plus the largest lead its own demonstrations show,
      s <- clip(s, d . u, d . u + RELABEL_MAX_LEAD),   target p_lift + s u:
  the admittance law only ever advances (ds/dt >= 0), so an expert that found its pad already
  carried further would follow from there, not pull the box back; and an expert whose robot
  trails (another agent drives it) does not let its integrator run on ahead (anti-windup;
  measured: without it its plan led the trailing pad by 15-20 cm). p_lift keeps the
  press depth, so the squeeze is kept. Where the pad stays at the plan (the demonstrations)
  these change little.

The controllers read only what a robot knows: its joint state, tau_ext, its own kinematics, the
box's initial pose (the demonstrator sees where the box is) and the task's fixed script. They
never read the partner's direction or parameters; the outcome comes from physics (sim.task).
"""

from __future__ import annotations

import numpy as np

from sim.config import as_sim_config
from sim.human import minimum_jerk
from sim.robot import quaternion_from_rotation
from sim.sensing import external_wrench
from sim.task import DIRECTION_VECTORS, DIRECTIONS

CONTROLLERS = ("expert", "hold", "wrong", "wrong_then_correct", "terminal_misread")
# terminal_misread: how long the lead must have been gone after the travel reached the success
# distance before the plan misreads the end (the transport has visibly stopped: a third of a
# second of stillness is the paper's phase-3 look), and how long its return takes (a 10-20 cm
# move at the partner's own transport pace, 0.1-0.2 m/s peak).
MISREAD_AFTER_S = 0.5
MISREAD_DURATION_S = 1.5
# the direction a misread return takes: back toward the start, except after a rightward
# transport, where the paper's failures turned backward
MISREAD_DIRECTION = {"forward": "backward", "backward": "forward", "left": "right",
                     "right": "backward"}
# follow_measured: how far the relabelling expert's plan may lead the measured pad along the
# committed direction. Measured on the small store's 48 demonstrations (harness v2): the
# demonstrator's target led its pad by at most 4.99 cm in transport (median 1.0, p99 3.8).
RELABEL_MAX_LEAD = 0.05  # m

# Pad face normal along world +x (presses the box's -x face), pad x axis up: the FR3 reaches
# this with joint 7 near 0.
PAD_ROTATION = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
PAD_QUATERNION = quaternion_from_rotation(PAD_ROTATION)


def pad_force_from_torque(jacobian: np.ndarray, external_torque: np.ndarray) -> np.ndarray:
    """F_ext (3,) N on the pad from tau_ext (7,): the force part of the least-squares wrench
    (``sim.sensing.external_wrench``, which the Cartesian reflex uses too)."""
    return external_wrench(jacobian, external_torque)[:3]


class ScriptedController:
    """One of `CONTROLLERS` for one trial; `act(t, q, external_torque) -> q_target (7,)`.

    robot: sim.robot.FR3 (kinematics only: jacobian, inverse_kinematics, pad_transform).
    sim_cfg: the sim config dict; box_position (3,): the box's centre at the trial start.
    """

    def __init__(self, kind: str, robot, sim_cfg: dict, box_position: np.ndarray,
                 lateness_s: float = 0.0, wrong_for_s: float = 0.5,
                 follow_measured: bool = False, act_not_before_s: float = 0.0,
                 misread_return_m: float = 0.15) -> None:
        """lateness_s: extra delay between detecting the lead and acting on it (a late plan).
        wrong_for_s: how long `wrong_then_correct` drives the wrong way before correcting.
        follow_measured: re-anchor the plan to the measured state (module docstring).
        act_not_before_s: hold still until this time (s), then act (module docstring).
        misread_return_m: how far `terminal_misread` drives back (m)."""
        if kind not in CONTROLLERS:
            raise ValueError(f"controller={kind!r}: expected one of {CONTROLLERS}")
        if lateness_s < 0 or wrong_for_s <= 0 or misread_return_m <= 0:
            raise ValueError(f"lateness_s={lateness_s} must be >= 0, wrong_for_s="
                             f"{wrong_for_s} and misread_return_m={misread_return_m} > 0")
        self.kind = kind
        self.robot = robot
        self.lateness = float(lateness_s)
        self.wrong_for = float(wrong_for_s)
        self.act_not_before = float(act_not_before_s)
        self.misread_return = float(misread_return_m)
        self._still_since: float | None = None  # terminal_misread: the lead gone since
        self._misread: tuple[float, np.ndarray] | None = None  # (start time, pad point then)
        self.follow_measured = bool(follow_measured)
        self._pad_at_lift: np.ndarray | None = None  # follow_measured: the pad after the lift
        cfg = as_sim_config(sim_cfg)
        self.success_distance = {d: cfg.task.success_distance_for(d) for d in DIRECTIONS}
        expert = cfg.expert
        self.pre_contact_gap = expert.pre_contact_gap
        self.press_depth = expert.press_depth
        self.reaction_time = expert.reaction_time_s
        self.settle_time = expert.settle_s
        self.detect_force = expert.detect_force
        self.baseline_time_constant = expert.baseline_time_constant_s
        self.follow_deadband = expert.follow_deadband
        self.follow_admittance = expert.follow_admittance
        self.force_sensor = expert.force_sensor  # the agent passes tau_ext or the F/T reading
        self.max_speed = expert.max_speed
        self.max_travel = {d: float(getattr(expert.max_travel, d)) for d in DIRECTIONS}
        self.wrong_distance = expert.wrong_distance
        self.wrong_duration = expert.wrong_duration_s
        self.rest_q = np.asarray(expert.rest_q, dtype=float)
        self.home_q = np.asarray(cfg.robot.home_q, dtype=float)
        self.schedule = cfg.task.schedule
        self.lift_height = cfg.task.lift_height
        self.obs_dt = 1.0 / cfg.obs_hz
        box_size = np.asarray(cfg.box.size, dtype=float)

        face = np.asarray(box_position, dtype=float) - np.array([box_size[0] / 2, 0.0, 0.0])
        self.contact_point = face + np.array([self.press_depth, 0.0, 0.0])
        self.pre_contact_point = face - np.array([self.pre_contact_gap, 0.0, 0.0])
        self.lift_point = self.contact_point + np.array([0.0, 0.0, self.lift_height])
        self.q_pre_contact = self._ik(self.pre_contact_point, self.rest_q)
        self.approach_move_end = self.schedule.approach_end_s - 0.8  # then 0.8 s to close in

        self._q_last = self.q_pre_contact.copy()
        self._baseline: np.ndarray | None = None
        self._candidate: int | None = None
        self._candidate_since = 0.0
        self.committed_direction: str | None = None
        self.committed_at: float | None = None
        self._detected: tuple[str, float] | None = None  # (direction, time) before acting
        self._corrected_from: float | None = None  # wrong_then_correct: travel when it turned
        self.travel = 0.0
        self.last_force = np.zeros(3)

    # ------------------------------------------------------------------ kinematics

    def _ik(self, target: np.ndarray, q_init: np.ndarray) -> np.ndarray:
        return self.robot.inverse_kinematics(target, PAD_QUATERNION, self.rest_q, q_init=q_init)

    def _pad_target(self, point: np.ndarray) -> np.ndarray:
        self._q_last = self._ik(point, self._q_last)
        return self._q_last.copy()

    # ------------------------------------------------------------------ the script

    def _scripted_point(self, t: float) -> np.ndarray:
        """Pad target (3,) of the fixed approach-press-lift script at t >= approach_move_end."""
        s = self.schedule
        close = minimum_jerk((t - self.approach_move_end) / 0.8)
        point = self.pre_contact_point + close * (self.contact_point - self.pre_contact_point)
        lift = minimum_jerk((t - s.lift_start_s) / (s.lift_end_s - s.lift_start_s))
        return point + np.array([0.0, 0.0, self.lift_height * lift])

    def act(self, t: float, q: np.ndarray, external_torque: np.ndarray) -> np.ndarray:
        """Joint target (7,) for the 30 Hz step starting at time t (s)."""
        if t < self.approach_move_end:  # joint-space move from home to the pre-contact pose
            blend = minimum_jerk(t / self.approach_move_end)
            return self.home_q + blend * (self.q_pre_contact - self.home_q)
        if self.follow_measured:  # label from the measured state: IK on the robot's branch
            self._q_last = np.asarray(q, dtype=float).copy()
        if t < self.schedule.lift_end_s or self.kind == "hold":
            return self._pad_target(self._scripted_point(t))
        force = pad_force_from_torque(self.robot.jacobian(q), np.asarray(external_torque))
        self.last_force = force
        if self._detected is None:
            self._watch_for_lead(t, force)
        if self._detected is not None and self.committed_direction is None:
            direction, detected_at = self._detected
            if t - detected_at >= self.lateness and t >= self.act_not_before:  # late plans
                self.committed_direction, self.committed_at = direction, t
        carried = self._carried(q)  # (3,) horizontal, zeros unless follow_measured
        if self.committed_direction is None:
            return self._pad_target(self.lift_point + carried)
        u = DIRECTION_VECTORS[self.committed_direction]
        since = t - self.committed_at
        if self.kind == "wrong_then_correct" and self._corrected_from is None:
            if since < self.wrong_for:
                return self._pad_target(self.lift_point - self._wrong_travel(since) * u)
            self._corrected_from = -self._wrong_travel(self.wrong_for)
            self.travel = self._corrected_from  # then follow from where the wrong move ended
        if self._misread is not None or self._misreads_now(t):
            start, point = self._misread
            away = DIRECTION_VECTORS[MISREAD_DIRECTION[self.committed_direction]]
            back = self.misread_return * minimum_jerk((t - start) / MISREAD_DURATION_S)
            return self._pad_target(point + back * away)
        if self.kind in ("expert", "wrong_then_correct", "terminal_misread"):
            lead = float(np.dot(force - self._baseline, u))
            speed = np.clip(self.follow_admittance * (lead - self.follow_deadband), 0.0,
                            self.max_speed)
            if self.kind == "terminal_misread":
                self._watch_for_end(t, speed)
            self.travel = self.travel + speed * self.obs_dt
            if self.follow_measured:  # between the pad's travel and one lead ahead of it
                measured = float(np.dot(carried, u))
                self.travel = float(np.clip(self.travel, measured, measured + RELABEL_MAX_LEAD))
            self.travel = min(self.travel, self.max_travel[self.committed_direction])
            return self._pad_target(self.lift_point + self.travel * u)
        # wrong: drive the opposite way, without yielding
        self.travel = self._wrong_travel(since)
        return self._pad_target(self.lift_point - self.travel * u)

    def _watch_for_end(self, t: float, speed: float) -> None:
        """terminal_misread: note since when the transport has stood still at the target."""
        arrived = self.travel >= self.success_distance[self.committed_direction]
        if not arrived or speed > 0.0:
            self._still_since = None
        elif self._still_since is None:
            self._still_since = t

    def _misreads_now(self, t: float) -> bool:
        """terminal_misread: start the return once the transport stood still long enough."""
        if (self.kind != "terminal_misread" or self._still_since is None
                or t - self._still_since < MISREAD_AFTER_S):
            return False
        u = DIRECTION_VECTORS[self.committed_direction]
        self._misread = (t, self.lift_point + self.travel * u)
        return True

    def _carried(self, q: np.ndarray) -> np.ndarray:
        """follow_measured: the pad's horizontal displacement (3,) since the first step after
        the lift; zeros for the demonstrator."""
        if not self.follow_measured:
            return np.zeros(3)
        pad = np.asarray(self.robot.pad_pose(q)[0], dtype=float)
        if self._pad_at_lift is None:
            self._pad_at_lift = pad
        carried = pad - self._pad_at_lift
        carried[2] = 0.0
        return carried

    def _wrong_travel(self, since: float) -> float:
        """m driven opposite to the committed direction, `since` s after committing."""
        opposite = {"forward": "backward", "backward": "forward", "left": "right",
                    "right": "left"}[self.committed_direction]
        distance = min(self.wrong_distance, self.max_travel[opposite])
        return distance * minimum_jerk(since / self.wrong_duration)

    def _watch_for_lead(self, t: float, force: np.ndarray) -> None:
        """Track the baseline force; commit to a direction once a lead holds for the delay."""
        if self._baseline is None:
            self._baseline = force.copy()
        change = force - self._baseline
        if t < self.schedule.lift_end_s + self.settle_time:  # the lift's transient dies out
            self._baseline = force.copy()
            return
        projections = [float(np.dot(change, DIRECTION_VECTORS[d])) for d in DIRECTIONS]
        best = int(np.argmax(projections))
        if projections[best] > self.detect_force:
            if self._candidate != best:
                self._candidate, self._candidate_since = best, t
            elif t - self._candidate_since >= self.reaction_time:
                self._detected = (DIRECTIONS[best], t)
            return
        self._candidate = None
        # no lead: the baseline follows slowly (squeeze settling, drift, tremor averaged out)
        alpha = self.obs_dt / (self.baseline_time_constant + self.obs_dt)
        self._baseline = self._baseline + alpha * change
