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
- `wrong_direction`, under `sim.task.unintended_motion`:
  - "early_stop" (v1, v2): the box moved `wrong_direction_lateral` (0.10 m: half the success
    distance) perpendicular to the instructed direction, or `wrong_direction_opposite` (0.05 m)
    against it; the trial ends there.
  - "excursion" (v3): the trial ends only on a clear excursion, the box at another direction's
    success distance along that direction. Smaller deviations end nothing: the partner's physics
    and the robot's reflexes decide what a conflict comes to, and the end judges it (below).
- success, under `sim.task.scoring`:
  - "first_reach" (v1, v2): the box reached the success distance along the instructed direction
    (0.20 m, 0.15 m forward: the paper) and no failure happened until the recording ended.
  - "at_end" (v3): when the recording ends the box is at or beyond the success distance along
    the direction and within `wrong_direction_lateral` of its line (the paper's rule read at the
    trial's end: its rightward failures reached the target and were carried back).
- `unintended_motion` (under "after_reach", v4): after the box first reached the success
  distance, it moved more than `unintended_motion_m` (3 cm) in a way that is not along the
  instructed direction: back along the line from the furthest point it reached, and sideways
  from where it crossed the success distance, combined (the paper's "backward motion after
  rightward transport"). It does not end the trial (so the same
  trial can be read at other thresholds, `unintended_motion_sensitivity_m`); it is the outcome
  unless a stop came first (a reflex, a drop, a clear excursion: whichever happened earlier).
- `left_target` ("at_end" only): the box reached the target but is not there at the end.
- `wrong_direction` at the end ("excursion" only): never at the target, and at the end the box
  is more than `wrong_direction_lateral` off the line or `wrong_direction_opposite` behind its
  start: it went somewhere the partner did not lead it.
- `timeout`: the recording ended without success and without another failure: the target was
  never reached. The recording ends, under `sim.task.trial_end`, after `episode_steps` (420 steps
  at 30 Hz = 14 s, the paper's recording length: "fixed", v1, v2) or ("plan_end_and_hold", v3)
  `hold_window_s` after the partner's plan ended, with `episode_steps` a backstop long enough
  that no expert trial meets it (the paper imposed no time limit).

Measures beside the outcome (all rules): `first_reach_at_s` (s after the trial's start at which
the box was first at the success distance, whether or not it stayed there: "first_reach" scoring
never asks, "at_end" says at the end, `left_target` when it did not) and `max_along` (its largest
displacement along the direction).

The same first reach read from a recorded trace (one row per 30 Hz step, row n the state after
step n: `pact.control.recorder`): `first_reach_row`, and the one time to target every table
shows, `time_to_target_s`: from the partner's onset (`partner_onset_row`) to that first reach.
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
FAILURE_REASONS = ("torque_limit", "drop", "partner_released", "wrong_direction",
                   "unintended_motion", "left_target", "timeout")
# Failure classes (harness v4, issue 41): a grip lost by the contact model (the box fell, or the
# partner's palm let go first) is reported apart from the robot's failures; the paper saw no drop.
GRIP_LOSS = ("drop", "partner_released")


def failure_class(reason: str | None) -> str | None:
    """None (success), "grip_loss" (`GRIP_LOSS`) or "robot" (every other failure reason)."""
    if reason is None:
        return None
    return "grip_loss" if reason in GRIP_LOSS else "robot"


def direction_name(vector: np.ndarray) -> str:
    """The direction whose unit vector `vector` (3,) is."""
    return next(d for d, v in DIRECTION_VECTORS.items() if np.allclose(v, vector))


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
        # s after the trial's start when the box first reached the distance (None: never)
        self.first_reach_at_s: float | None = None
        self.max_along = 0.0
        self.last_displacement = (0.0, 0.0)  # (along, perpendicular) m at the last update
        self.contact_last_seen: dict[str, float | None] = {"pad": None, "palm": None}  # s
        self.stop_reason: str | None = None  # what stopped the trial, if something did ...
        self.failed_at_s: float | None = None  # ... and when (s)
        # "after_reach" (v4): the box's sideways offset from the line (2,) when it first reached
        # the success distance, the largest unintended displacement since (m), and s each
        # threshold was first exceeded (m -> s)
        self.reach_sideways: np.ndarray | None = None
        self.unintended_m = 0.0
        self.unintended_at_s: dict[float, float] = {}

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
        reason = self._stop(t, box_position, reflex_tripped)
        if reason is not None:
            self.failure_reason = self.stop_reason = reason
            self.failed_at_s = float(t)
        return reason

    def _stop(self, t: float, box_position: np.ndarray, reflex_tripped: bool) -> str | None:
        """The reason the trial stops now, if it does; else None (and the measures advance)."""
        if reflex_tripped:
            return "torque_limit"
        task = self.task
        if t < task.schedule.lift_end_s:
            return None
        if self.reference is None:
            self.reference = np.asarray(box_position, dtype=float).copy()
        lifted_height = self.box_rest_height + task.lift_height
        if box_position[2] < lifted_height - task.drop_fraction * task.lift_height:
            return self._drop_reason()
        along, perpendicular = self.displacement(box_position)
        self.last_displacement = (along, perpendicular)
        self.max_along = max(self.max_along, along)
        if task.unintended_motion == "early_stop":
            if (perpendicular > task.wrong_direction_lateral
                    or along < -task.wrong_direction_opposite):
                return "wrong_direction"
        elif self._excursion(box_position):
            return "wrong_direction"
        if along >= self.success_distance:
            if not self.reached:
                self.first_reach_at_s = float(t)
            self.reached = True
        if self.reached and task.unintended_motion == "after_reach":
            self._track_after_reach(t, box_position, along)
        return None

    def _track_after_reach(self, t: float, box_position: np.ndarray, along: float) -> None:
        """Advance the after-reach measure (module doc: `unintended_motion`): how far the box is
        back along the line from the furthest point it reached, and how far sideways from where
        it crossed the success distance, combined (m)."""
        delta = (np.asarray(box_position, dtype=float) - self.reference)[:2]
        sideways = delta - along * self.u[:2]  # (2,) off the line
        if self.reach_sideways is None:
            self.reach_sideways = sideways.copy()
        back = self.max_along - along
        unintended = float(np.hypot(back, np.linalg.norm(sideways - self.reach_sideways)))
        self.unintended_m = max(self.unintended_m, unintended)
        for threshold in self._thresholds():
            if unintended > threshold:
                self.unintended_at_s.setdefault(threshold, float(t))

    def _thresholds(self) -> list[float]:
        """The primary unintended-motion threshold, then the sensitivity ones (m)."""
        task = self.task
        return [float(task.unintended_motion_m),
                *(float(v) for v in task.unintended_motion_sensitivity_m)]

    def _excursion(self, box_position: np.ndarray) -> bool:
        """The box at another direction's success distance along that direction (v3)."""
        delta = np.asarray(box_position, dtype=float) - self.reference
        delta[2] = 0.0
        return any(float(np.dot(delta, vector)) >= self.task.success_distance_for(name)
                   for name, vector in DIRECTION_VECTORS.items() if name != self.direction)

    def at_target(self) -> bool:
        """The box now (at the last update) at the success distance and within the band."""
        along, perpendicular = self.last_displacement
        return (along >= self.success_distance
                and perpendicular <= self.task.wrong_direction_lateral)

    def _drop_reason(self) -> str:
        """`partner_released` if the palm lost the box strictly before the pad (module doc)."""
        if not self.task.attribute_drops:
            return "drop"
        pad, palm = (self.contact_last_seen[k] for k in ("pad", "palm"))
        if pad is not None and (palm is None or palm < pad):
            return "partner_released"
        return "drop"

    def finish(self) -> tuple[bool, str | None]:
        """(success, failure_reason) when the recording ends, by a stop or at its end (module
        docstring); failure_reason is then the trial's."""
        success, reason = self.outcome_at(float(self.task.unintended_motion_m))
        self.failure_reason = reason
        return success, reason

    def outcome_at(self, threshold_m: float) -> tuple[bool, str | None]:
        """(success, failure_reason) with unintended motion read at `threshold_m` (one of
        `_thresholds()`; only "after_reach" has any): the earlier of that motion and a stop."""
        moved_at = self.unintended_at_s.get(float(threshold_m))
        if self.failed_at_s is not None:  # a stop ended the trial
            if moved_at is not None and moved_at <= self.failed_at_s:
                return False, "unintended_motion"
            return False, self.stop_reason
        if moved_at is not None:
            return False, "unintended_motion"
        if self.task.scoring == "first_reach":
            return (True, None) if self.reached else (False, "timeout")
        if self.at_target():
            return True, None
        along, perpendicular = self.last_displacement
        if self.reached:
            return False, "left_target"
        if self.task.unintended_motion != "early_stop" and (
                perpendicular > self.task.wrong_direction_lateral
                or along < -self.task.wrong_direction_opposite):
            return False, "wrong_direction"
        return False, "timeout"

    def outcomes_by_threshold(self) -> dict[str, str]:
        """{threshold in m as text: "success" or the failure reason} over `_thresholds()`
        ("after_reach" only; else {}): the sensitivity columns from the same trial."""
        if self.task.unintended_motion != "after_reach":
            return {}
        return {f"{m:g}": (self.outcome_at(m)[1] or "success") for m in self._thresholds()}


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


# --------------------------------------------------------------- the same, from a recorded trace
def after_lift(phase: np.ndarray) -> np.ndarray:
    """Which rows of a trace (phase (T,) of `Phase` codes) come after the scheduled lift, when
    the tracker starts measuring: PAUSE and later, (T,) bool."""
    return np.asarray(phase).astype(int) >= int(Phase.PAUSE)


def partner_onset_row(phase: np.ndarray) -> int | None:
    """The partner's onset in a trace: the first row (phase (T,) of `Phase` codes) at or past
    DETERMINATION (TRANSPORT where the box was already moving when the partner began to lead, so
    the trace has no DETERMINATION row); None if the partner never led."""
    rows = np.flatnonzero(np.asarray(phase).astype(int) >= int(Phase.DETERMINATION))
    return int(rows[0]) if rows.size else None


def first_reach_row(box_displacement: np.ndarray, phase: np.ndarray,
                    success_distance: float) -> int | None:
    """The first row at or after the end of the lift (phase >= PAUSE) with the box at the success
    distance along the instructed direction (box_displacement (T,) m: the tracker's `along`);
    None if never. Whether the box stayed there is not asked (`OutcomeTracker`).

    The trace's `OutcomeTracker.first_reach_at_s`: row r is the state after step r, at
    t = r / obs_hz, so `first_reach_at_s == first_reach_row / obs_hz`, save for a first reach at
    the trial's last step, whose state no row records (then None here).
    """
    along = np.asarray(box_displacement, dtype=float)
    rows = np.flatnonzero(after_lift(phase) & (along >= success_distance))
    return int(rows[0]) if rows.size else None


def time_to_target_s(phase: np.ndarray, box_displacement: np.ndarray, success_distance: float,
                     obs_hz: float) -> float:
    """Time to target, s: from the partner's onset (`partner_onset_row`) to the box's first reach
    of the success distance (`first_reach_row`), whether or not the box stayed there; NaN if the
    partner never led, the box never reached it, or reached it before the onset.

    phase (T,), box_displacement (T,) m: a trace's rows at obs_hz (Hz). The one definition the
    results' measures, the claim's and sweep reports' tables and the mechanism gate show.
    """
    onset = partner_onset_row(phase)
    reached = first_reach_row(box_displacement, phase, success_distance)
    if onset is None or reached is None or reached < onset:
        return float("nan")
    return float((reached - onset) * (1.0 / obs_hz))  # rows x the row period
