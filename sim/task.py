"""The collaborative-transport task: directions, phases, schedule, and the physical outcome.

Directions are named from the PARTNER's point of view (the paper's human faced the robot); the
partner stands at +x looking toward the robot (-x), so its left is -y:

    forward  = away from the partner, toward the robot   (-x)
    backward = toward the partner                         (+x)
    left     = the partner's left                         (-y)
    right    = the partner's right                        (+y)

`DIRECTION_VECTORS` is the single source of truth (unit vectors, world frame).

Outcome, decided from the physical state only (box pose, the robot's torque reflex), never from
which controller runs. Displacements are horizontal, measured from the box's position at the
scheduled end of the lift (`sim.task.schedule.lift_end_s`); before then only the reflex can end a
trial.

- `torque_limit`: the robot's reflex tripped: the joint one (any |tau_ext_j| above its
  threshold) or, where `sim.robot.cartesian_reflex_thresholds` is set (harness v2), libfranka's
  Cartesian one (any |component| of the wrench estimated at the pad); the robot stops, the trial
  ends at once. One reason for both: they stop the robot alike (the outcome's details name which).
- `drop`: after the lift, the box centre is more than `drop_fraction` x lift height below its
  lifted height (it has fallen out of the grip, or was never lifted).
- `partner_released` (only with `sim.task.attribute_drops`, harness v2; else such a fall is a
  `drop`): a drop in which the partner's palm lost the box first. The env reports after every
  2 ms tick whether the pad-box and palm-box contacts exist (`World.box_contacts`, into
  `note_contacts`: per 30 Hz step is too coarse, both are often gone within one step); the
  tracker keeps the last time each was seen. If the palm's last contact is strictly earlier than
  the pad's (or the palm never touched), the partner let go and the robot was left holding a box
  it cannot hold alone: `partner_released`. Otherwise (the pad lost it first, or both within the
  same tick, or both still touch a box that sank) it is `drop`, the robot's side: a tie is not
  blamed on the partner.
- `wrong_direction`: the box moved `wrong_direction_lateral` (0.10 m: half the success distance)
  perpendicular to the instructed direction, or `wrong_direction_opposite` (0.05 m) against it.
  The partner's own path stays on the instructed line (its tremor and the robot's compliance move
  the box by a few cm at most), so 10 cm sideways or 5 cm backward of the instructed direction is
  a box that went somewhere the partner did not lead it.
- success: the box reached the success distance along the instructed direction (0.20 m, 0.15 m
  forward: the paper) and no failure happened until the recording ended. A box that reaches the
  target and then wanders off sideways is a failure (the paper counted such right-then-backward
  trials as failures).
- `timeout`: the recording (420 steps at 30 Hz = 14 s) ended without success and without another
  failure. The paper had no time limit; the simulation needs an end, and 14 s is the paper's
  recording length.
"""

from __future__ import annotations

from collections.abc import Mapping
from enum import IntEnum

import numpy as np

from sim.config import TaskConfig

DIRECTIONS = ("forward", "backward", "left", "right")

DIRECTION_VECTORS: dict[str, np.ndarray] = {
    "forward": np.array([-1.0, 0.0, 0.0]),
    "backward": np.array([1.0, 0.0, 0.0]),
    "left": np.array([0.0, -1.0, 0.0]),
    "right": np.array([0.0, 1.0, 0.0]),
}

# torque_limit covers both FR3 reflexes, joint and Cartesian (TransportEnv.outcome's details
# name which tripped when the Cartesian one is configured): either stops the robot the same way.
FAILURE_REASONS = ("torque_limit", "drop", "partner_released", "wrong_direction", "timeout")

def direction_vector(direction: str) -> np.ndarray:
    if direction not in DIRECTION_VECTORS:
        raise ValueError(f"direction={direction!r}: expected one of {DIRECTIONS}")
    return DIRECTION_VECTORS[direction].copy()


class Phase(IntEnum):
    """Task phase label of each recorded step (the partner's view of the task).

    APPROACH: the robot moves to the box side, the partner's hand closes in and presses.
    LIFT: the scheduled joint lift.
    PAUSE: lifted, the partner has not started to lead yet.
    DETERMINATION: the partner leads (pushes toward its direction) and the box has not yet moved
        `transport_onset_distance` along it: the direction is being conveyed.
    TRANSPORT: the box moves along the instructed direction, until the partner's plan ends.
    HOLD: the partner's plan has ended; it holds the box where it is.
    """

    APPROACH = 0
    LIFT = 1
    PAUSE = 2
    DETERMINATION = 3
    TRANSPORT = 4
    HOLD = 5


class OutcomeTracker:
    """Watches the physical state step by step and decides the trial's outcome.

    Call `update(t, box_position, reflex_tripped)` after every 30 Hz step (and, to tell a
    `partner_released`, `note_contacts` after every tick); `failure_reason` is set at the first
    failure (then `done` is True); `finish()` at the end of the recording returns (success,
    failure_reason).
    """

    def __init__(self, task: TaskConfig | Mapping, direction: str,
                 box_rest_position: np.ndarray) -> None:
        self.task = task = TaskConfig.from_config(task)  # `sim.task`: a TaskConfig or a mapping
        self.direction = direction
        self.u = direction_vector(direction)
        self.success_distance = task.success_distance_for(direction)
        self.box_rest_height = float(box_rest_position[2])
        self.reference: np.ndarray | None = None  # box position at the scheduled end of the lift
        self.failure_reason: str | None = None
        self.reached = False
        self.reached_at_s: float | None = None  # when the box first reached the distance
        self.max_along = 0.0
        self.contact_last_seen: dict[str, float | None] = {"pad": None, "palm": None}  # s

    @property
    def done(self) -> bool:
        return self.failure_reason is not None

    def displacement(self, box_position: np.ndarray) -> tuple[float, float]:
        """(along, perpendicular) horizontal displacement (m) from the lift-end reference."""
        if self.reference is None:
            return 0.0, 0.0
        delta = np.asarray(box_position, dtype=float) - self.reference
        delta[2] = 0.0
        along = float(np.dot(delta, self.u))
        perpendicular = float(np.linalg.norm(delta - along * self.u))
        return along, perpendicular

    def note_contacts(self, t: float, pad: bool, palm: bool) -> None:
        """Whether the robot's pad and the partner's palm touch the box at time t (s)."""
        if not self.done:
            for name, touching in (("pad", pad), ("palm", palm)):
                if touching:
                    self.contact_last_seen[name] = float(t)

    def update(self, t: float, box_position: np.ndarray, reflex_tripped: bool) -> str | None:
        """Advance to time t (s); returns the failure reason if one happened now or before."""
        if self.done:
            return self.failure_reason
        if reflex_tripped:
            self.failure_reason = "torque_limit"
            return self.failure_reason
        task = self.task
        if t < task.schedule.lift_end_s:
            return None
        if self.reference is None:
            self.reference = np.asarray(box_position, dtype=float).copy()
        lifted_height = self.box_rest_height + task.lift_height
        if box_position[2] < lifted_height - task.drop_fraction * task.lift_height:
            self.failure_reason = self._drop_reason()
            return self.failure_reason
        along, perpendicular = self.displacement(box_position)
        self.max_along = max(self.max_along, along)
        if perpendicular > task.wrong_direction_lateral or along < -task.wrong_direction_opposite:
            self.failure_reason = "wrong_direction"
            return self.failure_reason
        if along >= self.success_distance:
            if not self.reached:
                self.reached_at_s = float(t)
            self.reached = True
        return None

    def _drop_reason(self) -> str:
        """`partner_released` if the palm lost the box strictly before the pad (module doc)."""
        if not self.task.attribute_drops:
            return "drop"
        pad, palm = (self.contact_last_seen[k] for k in ("pad", "palm"))
        if pad is not None and (palm is None or palm < pad):
            return "partner_released"
        return "drop"

    def finish(self) -> tuple[bool, str | None]:
        """(success, failure_reason) at the end of the recording."""
        if self.failure_reason is not None:
            return False, self.failure_reason
        if self.reached:
            return True, None
        self.failure_reason = "timeout"
        return False, self.failure_reason


def phase_at(t: float, partner, transport_started: bool, task: TaskConfig) -> Phase:
    """The phase label at time t from the partner's timeline and whether the box has started
    to move along the instructed direction (latched by the caller once it moved
    `transport_onset_distance`)."""
    schedule = task.schedule
    timeline = partner.timeline
    if t < schedule.lift_start_s:
        return Phase.APPROACH
    if t < schedule.lift_end_s:
        return Phase.LIFT
    if t < timeline.push_onset:
        return Phase.PAUSE
    if t >= timeline.transport_end:
        return Phase.HOLD
    if not transport_started:
        return Phase.DETERMINATION
    return Phase.TRANSPORT
