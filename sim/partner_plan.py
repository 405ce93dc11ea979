"""Partner v2's plan and arm (used by sim.human.Partner): the time-warped intended path, the lead
allowance, the escalation's limits and co-contraction. No PyBullet here: plain state machines.

Intended path ("plan", `HandConfig.intended_path`). The partner holds its hand by an impedance
about its own plan in the world frame, not about the box. Its plan says where the box should be,
the minimum-jerk path d(tau) = D s(tau / T) of its own clock tau (s since the onset), and its hand
leads that point by the lead allowance L(t):

    p_int . u = anchor . u + min(d(tau) + L(t), D)
    dtau/dt   = 1  while d(tau) < achieved(t)  else 0                (time warp)

so the plan waits for a lagging box (the partner slows or stops, and is never more than L ahead
of where the box has been: it does not run away), and d never decreases: a box the robot drives
the wrong way or sideways moves the hand off the plan, and K_arm (p_int - p_hand) resists it. A
box that runs ahead of the plan is held back to the partner's pace. L(t) = lead_distance
s((t - onset) / lead_ramp_s) (minimum jerk; lead_ramp_s = 0: the whole lead at once): before the
box moves the lead force K_arm L(t) builds over the ramp, then the transport runs at the plan's
speed. The plan is complete once the intended point reached D.

The box lags (the partner is waiting) while it trails the intended point by more than
L(t) - stall_slack.

Escalation limits ("grip_floor_and_goal", `HandConfig.escalation_limits`): e(t) stops growing
and relaxes once the plan is complete (the intended point reached D) or the box reached the
instructed success distance, and the arm's pull along +x, escalation included, never eases the
palm below the grip floor (backward, insisting can only mean easing the press to the floor).

Holding the target ("hold_target", v3): the partner insists on where it means the box to be,
read from where the box is now (offset: the box's horizontal displacement since the onset):

    during the plan:  off  <=>  |offset off the line| > tol,  or lagging and offset . u < d_s
                      toward   (progress - offset . u) u - offset off the line
    after the plan:   off  <=>  |D u - offset| > tol,          toward  D u - offset

and the escalation pushes along toward / |toward| (the grip floor still bounds its pull).

Co-contraction (`HumanV2Distributions.cocontraction_gain` > 1): once the hand is pushed off its
plan beyond its own lead (behind the intended point by more than L(t), or off its line;
`conflict_stretch`) by more than `cocontraction_threshold` for longer than
`cocontraction_delay_s`, the activation a rises toward 1 with `cocontraction_rise_s`, else it
relaxes toward 0 with `cocontraction_relax_s`:

    K_eff = K_arm c,  D_eff = D_arm sqrt(c),  c = 1 + (gain - 1) a

(the damping ratio is kept: endpoint viscosity grows with stiffness, Tsuji et al. 1995). The
arm's force stays capped by the push cap.
"""

from __future__ import annotations

import math

import numpy as np


def clip_norm(vector_: np.ndarray, limit: float) -> np.ndarray:
    """vector scaled down to norm `limit` if longer."""
    norm = float(np.linalg.norm(vector_))
    return vector_ if norm <= limit else vector_ * (limit / norm)


def minimum_jerk(tau: float) -> float:
    """Minimum-jerk progress s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5, tau clipped to [0, 1]."""
    tau = min(max(tau, 0.0), 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau * tau)


class WarpedPlan:
    """The partner's transport plan along u, time-warped to wait for the box (module docstring).

    distance D (m), duration T (s), lead_distance (m), lead_ramp_s (s, 0: no ramp).
    """

    def __init__(self, distance: float, duration: float, lead_distance: float,
                 lead_ramp_s: float) -> None:
        self.distance = float(distance)
        self.duration = float(duration)
        self.lead_distance = float(lead_distance)
        self.lead_ramp_s = float(lead_ramp_s)
        self.clock = 0.0  # tau, s of plan time elapsed
        self.box_progress = 0.0  # d(tau), m along u: where the plan means the box to be
        self.progress = 0.0  # min(d + L, D), m along u: the intended point of the hand

    def lead_allowance(self, since_onset: float) -> float:
        """L(t) (m): how far the partner's hand leads its plan, `since_onset` s in."""
        if self.lead_ramp_s <= 0.0:
            return self.lead_distance
        return self.lead_distance * minimum_jerk(since_onset / self.lead_ramp_s)

    def advance(self, since_onset: float, dt: float, achieved: float) -> None:
        """One tick: the clock runs while the box keeps up with the plan (d(tau) < achieved)."""
        if self.box_progress < achieved:
            self.clock = min(self.clock + dt, self.duration)
            self.box_progress = self.distance * minimum_jerk(self.clock / self.duration)
        self.progress = min(self.box_progress + self.lead_allowance(since_onset), self.distance)

    @property
    def complete(self) -> bool:
        return self.progress >= self.distance

    def waiting(self, since_onset: float, achieved: float, slack: float) -> bool:
        """True while the box trails the intended point by (about) the whole lead: it lags."""
        return self.progress - achieved > self.lead_allowance(since_onset) - slack


def limit_intent(intent: np.ndarray, squeeze: float, grip_floor: float) -> np.ndarray:
    """The arm's force (3,) with its pull along +x (off the palm) limited so the palm keeps at
    least `grip_floor` on the box: x <= squeeze - grip_floor (when the squeeze exceeds it)."""
    if squeeze > grip_floor and intent[0] > squeeze - grip_floor:
        intent = intent.copy()
        intent[0] = squeeze - grip_floor
    return intent


def off_target(offset: np.ndarray, direction: np.ndarray, plan: WarpedPlan, lagging_plan: bool,
               success_distance: float, tolerance: float) -> np.ndarray | None:
    """The unit direction (3,) toward where the partner means the box to be, or None while the
    box is there ("hold_target", module docstring). offset: the box's horizontal displacement
    since the onset (3,); lagging_plan: the plan's own lagging test; tolerance: m."""
    along = float(np.dot(offset, direction))
    off_line = offset - along * direction
    if plan.complete:
        error = plan.distance * direction - offset
        off = float(np.linalg.norm(error)) > tolerance
    else:
        error = (plan.progress - along) * direction - off_line
        off = (float(np.linalg.norm(off_line)) > tolerance
               or (lagging_plan and along < success_distance))
    norm = float(np.linalg.norm(error))
    return error / norm if off and norm > 1e-9 else None


def conflict_stretch(deviation: np.ndarray, direction: np.ndarray, lead: float) -> float:
    """How far (m) the hand is pushed off its plan beyond its own lead: `deviation` = p_int -
    p_hand (3,); counts the hand behind the intended point along u by more than the lead `lead`
    (the stretch the partner means), and off its line; not ahead of it along u (where the
    partner's own insisting, or a follower running ahead, puts it: no conflict)."""
    behind = float(np.dot(deviation, direction))
    off_line = deviation - behind * direction
    return math.sqrt(max(behind - lead, 0.0) ** 2 + float(np.dot(off_line, off_line)))


class CoContraction:
    """The arm's co-contraction under sustained conflict: `factor` c = K_eff / K_arm (docstring).

    gain: the most c reaches (1: none); threshold (m), delay (s), rise / relax time constants (s).
    """

    def __init__(self, gain: float, threshold: float, delay: float, rise: float,
                 relax: float) -> None:
        self.gain = float(gain)
        self.threshold = float(threshold)
        self.delay = float(delay)
        self.rise = float(rise)
        self.relax = float(relax)
        self.activation = 0.0
        self.conflict_for = 0.0  # s the spring has been stretched beyond the threshold

    @property
    def active(self) -> bool:
        return self.gain > 1.0

    @property
    def factor(self) -> float:
        return 1.0 + (self.gain - 1.0) * self.activation

    def update(self, stretch: float, dt: float) -> float:
        """One tick with the spring stretched by `stretch` (m); returns the new factor c."""
        self.conflict_for = self.conflict_for + dt if stretch > self.threshold else 0.0
        if self.conflict_for > self.delay:
            self.activation += (dt / (self.rise + dt)) * (1.0 - self.activation)
        else:
            self.activation -= (dt / (self.relax + dt)) * self.activation
        return self.factor

    def damping_factor(self) -> float:
        return math.sqrt(self.factor)
