"""The command guard (issue 43): every reference and gain bounded before it reaches an arm."""

from __future__ import annotations

import numpy as np
import pytest

from pact.control.command_guard import FR3_TORQUE_LIMITS, CommandGuard, GuardLimits
from pact.control.profiles import HIGH_D, HIGH_K, LOW_K, MEDIUM_D, MEDIUM_K
from sim.env import urdf_joint_limits

LOWER, UPPER = urdf_joint_limits()
Q = 0.5 * (LOWER + UPPER)  # mid-range


def _guard(**kw) -> CommandGuard:
    guard = CommandGuard(GuardLimits(tuple(LOWER), tuple(UPPER), **kw))
    guard.reset(Q)
    return guard


def test_a_command_inside_every_bound_passes_unchanged_and_uncounted():
    guard = _guard()
    q_d = Q + 0.002
    out = guard.apply(q_d, Q, MEDIUM_K, MEDIUM_D)
    assert out is not None
    assert np.array_equal(out[0], q_d) and np.array_equal(out[1], MEDIUM_K)
    assert guard.ticks_acted == 0 and guard.last == ()


def test_a_far_off_plan_at_high_stiffness_asks_for_at_most_the_torque_bound():
    guard = _guard(velocity_fraction=1.0)
    far = Q + 0.5  # franky's own error clip: at high K this is 50-225 N m
    for _ in range(500):  # long enough for the rate limit to reach it
        q_d, K, _ = guard.apply(far, Q, HIGH_K, HIGH_D)  # noqa: N806
    torque = np.abs(K * (q_d - Q))
    assert np.all(torque <= 0.9 * np.asarray(FR3_TORQUE_LIMITS) + 1e-9)
    assert guard.counts["error_bounded"] > 0


def test_a_jump_becomes_a_ramp_at_the_velocity_bound():
    guard = _guard()
    q_d, _, _ = guard.apply(Q + 0.3, Q, LOW_K, MEDIUM_D)
    step = np.abs(q_d - Q)
    assert np.allclose(step, np.array([2.62, 2.62, 2.62, 2.62, 5.26, 4.18, 5.26]) / 500)
    assert "rate_limited" in guard.last


def test_references_stay_inside_the_joint_range_and_gains_inside_table_i():
    guard = _guard(velocity_fraction=1.0, torque_fraction=1.0)
    q = UPPER - 0.01
    guard.reset(q)
    q_d, K, D = guard.apply(UPPER + 1.0, q, HIGH_K * 3, HIGH_D * 0)  # noqa: N806
    assert np.all(q_d <= UPPER - 0.05 + 1e-12)
    assert np.array_equal(K, HIGH_K) and np.all(D >= 0) and np.all(D > 0)
    assert {"position_clamped", "gains_clamped"} <= set(guard.last)


@pytest.mark.parametrize("bad", ["q_d", "K", "D", "q"])
def test_nan_or_inf_anywhere_is_rejected_and_nothing_is_sent(bad):
    guard = _guard()
    args = {"q_d": Q.copy(), "q": Q.copy(), "K": MEDIUM_K.copy(), "D": MEDIUM_D.copy()}
    args[bad][2] = np.nan if bad != "K" else np.inf
    assert guard.apply(args["q_d"], args["q"], args["K"], args["D"]) is None
    assert guard.counts["rejected"] == 1 and guard.ticks_acted == 1


def test_bad_limits_are_refused_naming_the_field():
    with pytest.raises(ValueError, match="torque_fraction=1.5"):
        GuardLimits(tuple(LOWER), tuple(UPPER), torque_fraction=1.5)
    with pytest.raises(ValueError, match="joint range"):
        GuardLimits(tuple(LOWER), tuple(LOWER))
