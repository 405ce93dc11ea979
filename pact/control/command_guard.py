"""The command guard: every joint reference and gain passes it before it reaches an arm.

Plain NumPy, one rule for the harness and the real FR3 (issue 43). Per 500 Hz tick, given the
measured joint position q (7,) and the commanded (q_d, K, D) (7,) each, in this order:

1. **Finite.** A NaN or inf in q_d, K or D is *rejected*: nothing is sent; the caller latches
   its fault (the robot bridge holds q at the low profile and ends the trial).
2. **Gains within Table I.** K and D are clamped per joint into [low, high] of the paper's
   Table I (``pact.control.profiles``): the blend of the two profiles can never leave them, so a
   gain outside is a bug, and the arm must not be stiffer than the high profile.
3. **Joint limits.** q_d is clamped into the joint range shrunk by ``position_margin_rad``.
4. **Velocity.** q_d moves at most ``velocity_fraction`` x the FR3's joint velocity limit per
   tick from the previous guarded q_d: a jump in the plan becomes a ramp. The whole limit by
   default: what the FR3 itself enforces (libfranka's joint velocity violation), so the guard
   asks nothing of a plan the arm would have run.
5. **Torque.** |q_d - q| is bounded per joint so that K |q_d - q| <= ``torque_fraction`` x the
   FR3's joint torque limit: a far-off plan (a bad checkpoint, a statistics mismatch) cannot ask
   for more than the arm's torque. franky's joint impedance law clips the error at 0.5 rad only,
   which at the high profile is 50-225 N m (the limits are 87 N m on joints 1-4, 12 N m on 5-7).

Each rule that changes a command counts once per tick in ``counts`` (``ticks_acted``: the ticks
on which any did); the last tick's actions are in ``last``. Sources: the FR3's joint limits are
the URDF's (``sim/assets/fr3.urdf``, Franka's published ranges); its velocity limits (2.62, 2.62,
2.62, 2.62, 5.26, 4.18, 5.26 rad/s) and torque limits (87 x 4, 12 x 3 N m) are Franka's FR3
robot specifications
(``sim.sensor_config.FR3_TORQUE_LIMITS``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pact.control.profiles import HIGH_D, HIGH_K, LOW_D, LOW_K

# rad/s: the FR3's joint velocity limits (Franka Robotics, FR3 robot specifications)
FR3_VELOCITY_LIMITS = (2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26)
# N m: the FR3's joint torque limits (the same as sim.sensor_config.FR3_TORQUE_LIMITS)
FR3_TORQUE_LIMITS = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
GUARD_ACTIONS = ("rejected", "gains_clamped", "position_clamped", "rate_limited",
                 "error_bounded")


@dataclass(frozen=True)
class GuardLimits:
    """The guard's bounds (module docstring). Vectors are per joint (7,).

    Args:
        joint_lower, joint_upper: the joint range (rad).
        position_margin_rad: q_d stays this far inside the range (rad).
        velocity_limits: rad/s; velocity_fraction of them per tick at most.
        torque_limits: N m; K |q_d - q| <= torque_fraction of them.
        control_hz: the tick rate the velocity bound is per (Hz).
    """

    joint_lower: tuple[float, ...]
    joint_upper: tuple[float, ...]
    position_margin_rad: float = 0.05
    velocity_limits: tuple[float, ...] = FR3_VELOCITY_LIMITS
    velocity_fraction: float = 1.0
    torque_limits: tuple[float, ...] = FR3_TORQUE_LIMITS
    torque_fraction: float = 0.9
    control_hz: float = 500.0
    k_range: tuple[tuple[float, ...], tuple[float, ...]] = (tuple(LOW_K), tuple(HIGH_K))
    d_range: tuple[tuple[float, ...], tuple[float, ...]] = (tuple(LOW_D), tuple(HIGH_D))

    def __post_init__(self) -> None:
        lower, upper = np.asarray(self.joint_lower), np.asarray(self.joint_upper)
        if lower.shape != (7,) or upper.shape != (7,) or not np.all(
                upper - lower > 2 * self.position_margin_rad):
            raise ValueError(f"GuardLimits: joint range {self.joint_lower} .. {self.joint_upper} "
                             f"must be 7 joints wider than twice position_margin_rad="
                             f"{self.position_margin_rad}")
        for name in ("velocity_fraction", "torque_fraction"):
            if not 0 < getattr(self, name) <= 1:
                raise ValueError(f"GuardLimits.{name}={getattr(self, name)}: must be in (0, 1]")
        if not self.control_hz > 0 or self.position_margin_rad < 0:
            raise ValueError(f"GuardLimits: control_hz={self.control_hz} must be > 0 and "
                             f"position_margin_rad={self.position_margin_rad} >= 0")


@dataclass
class CommandGuard:
    """Applies `GuardLimits` tick by tick (module docstring); ``reset(q)`` before a trial."""

    limits: GuardLimits
    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(GUARD_ACTIONS, 0))
    ticks_acted: int = 0
    last: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        lim = self.limits
        self._lower = np.asarray(lim.joint_lower, float) + lim.position_margin_rad
        self._upper = np.asarray(lim.joint_upper, float) - lim.position_margin_rad
        self._step = np.asarray(lim.velocity_limits, float) * lim.velocity_fraction / lim.control_hz
        self._torque = np.asarray(lim.torque_limits, float) * lim.torque_fraction
        self._k = tuple(np.asarray(v, float) for v in lim.k_range)
        self._d = tuple(np.asarray(v, float) for v in lim.d_range)
        self._previous: np.ndarray | None = None

    def reset(self, q: np.ndarray) -> None:
        """A new trial from the measured q (7,): the first reference ramps from there."""
        self._previous = np.clip(np.asarray(q, dtype=float), self._lower, self._upper)
        self.counts = dict.fromkeys(GUARD_ACTIONS, 0)
        self.ticks_acted = 0
        self.last = ()

    def apply(self, q_desired: np.ndarray, q: np.ndarray, K: np.ndarray,  # noqa: N803
              D: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:  # noqa: N803
        """(q_d, K, D) safe to send, or None when rejected (a non-finite command or state)."""
        q_desired, q = np.asarray(q_desired, float), np.asarray(q, float)
        K, D = np.asarray(K, float), np.asarray(D, float)  # noqa: N806
        actions = []
        if not all(np.all(np.isfinite(x)) for x in (q_desired, q, K, D)):
            self._count(["rejected"])
            return None
        if self._previous is None:
            self.reset(q)
        K_safe = np.clip(K, *self._k)  # noqa: N806
        D_safe = np.clip(D, *self._d)  # noqa: N806
        if not (np.array_equal(K_safe, K) and np.array_equal(D_safe, D)):
            actions.append("gains_clamped")
        target = np.clip(q_desired, self._lower, self._upper)
        if not np.array_equal(target, q_desired):
            actions.append("position_clamped")
        ramped = np.clip(target, self._previous - self._step, self._previous + self._step)
        if not np.array_equal(ramped, target):
            actions.append("rate_limited")
        reach = self._torque / K_safe  # rad: K |q_d - q| <= the torque bound
        bounded = np.clip(ramped, q - reach, q + reach)
        if not np.array_equal(bounded, ramped):
            actions.append("error_bounded")
        self._count(actions)
        self._previous = bounded
        return bounded, K_safe, D_safe

    def _count(self, actions: list[str]) -> None:
        for action in actions:
            self.counts[action] += 1
        self.ticks_acted += bool(actions)
        self.last = tuple(actions)
