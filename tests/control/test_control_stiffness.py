"""Gain controllers: hand-computed steps, fault handling and the safety invariants (hypothesis)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pact.control.deviation import weighted_sigma
from pact.control.profiles import HIGH_D, HIGH_K, LOW_D, LOW_K, MEDIUM_D, MEDIUM_K
from pact.control.stiffness import (
    AdaptiveStiffness,
    FixedGains,
    alpha_target_from_sigma,
    slew_limit,
    stiffness_blend,
)

SIGMA_MIN, SIGMA_MAX = 0.061, 0.216


def adaptive(**overrides) -> AdaptiveStiffness:
    kwargs = dict(k_low=LOW_K, d_low=LOW_D, k_high=HIGH_K, d_high=HIGH_D,
                  sigma_min=SIGMA_MIN, sigma_max=SIGMA_MAX)
    kwargs.update(overrides)
    return AdaptiveStiffness(**kwargs)


def chunks_with_sigma_w(sigma_w: float, num_samples: int = 10) -> np.ndarray:
    """(M, 100, 7) chunks with weighted sigma ``sigma_w`` (up to eps): two clusters on joint 0."""
    chunks = np.zeros((num_samples, 100, 7))
    half = num_samples // 2
    # +a for half the samples, -a for the other half: sum of squares M a^2, / (M-1)
    a = sigma_w * math.sqrt((num_samples - 1) / num_samples)
    chunks[:half, :, 0] = a
    chunks[half:, :, 0] = -a
    return chunks


def test_chunk_helper_is_right():
    assert weighted_sigma(chunks_with_sigma_w(0.15)) == pytest.approx(0.15, rel=1e-6)


def test_alpha_target_and_blend_by_hand():
    assert alpha_target_from_sigma(0.0) == 1.0
    assert alpha_target_from_sigma(0.25) == 0.75
    np.testing.assert_allclose(stiffness_blend(0.25, np.array([300.0]), np.array([70.0])), [127.5])
    np.testing.assert_array_equal(stiffness_blend(1.0, HIGH_K, LOW_K), HIGH_K)
    np.testing.assert_array_equal(stiffness_blend(0.0, HIGH_K, LOW_K), LOW_K)


@pytest.mark.parametrize(
    ("prev", "target", "expected"),
    [(1.0, 0.0, 0.995), (0.0, 1.0, 0.005), (0.5, 0.502, 0.502), (0.3, 0.3, 0.3),
     (0.5, 0.495, 0.495), (0.5, 0.4, 0.495)],
)
def test_slew_limit_by_hand(prev, target, expected):
    assert slew_limit(prev, target, 0.005) == pytest.approx(expected, abs=1e-15)


def test_observe_sets_target_from_normalised_ema_and_tick_slews():
    controller = adaptive()
    assert controller.alpha == 1.0
    sigma_w = SIGMA_MIN + 0.5 * (SIGMA_MAX - SIGMA_MIN)  # halfway -> sigma_norm 0.5
    sigma_norm = controller.observe(chunks_with_sigma_w(sigma_w))
    assert sigma_norm == pytest.approx(0.5, abs=1e-5)
    assert controller.sigma_ema == pytest.approx(sigma_w, rel=1e-6)  # initialised with sigma_W
    assert controller.alpha_target == pytest.approx(0.5, abs=1e-5)
    for tick in range(1, 11):
        K, D = controller.tick()
        assert controller.alpha == pytest.approx(1.0 - 0.005 * tick)
    alpha = controller.alpha
    np.testing.assert_allclose(K, alpha * HIGH_K + (1 - alpha) * LOW_K)
    np.testing.assert_allclose(D, alpha * HIGH_D + (1 - alpha) * LOW_D)
    for _ in range(200):  # 0.45 more to go at 0.005 per tick: 90 ticks
        controller.tick()
    assert controller.alpha == pytest.approx(controller.alpha_target, abs=0)


def test_second_observation_is_smoothed_by_ema():
    controller = adaptive(gamma=0.1)
    controller.observe(chunks_with_sigma_w(0.1))
    controller.observe(chunks_with_sigma_w(0.3))
    assert controller.sigma_ema == pytest.approx(0.9 * 0.1 + 0.1 * 0.3, rel=1e-6)
    expected_norm = (0.12 - SIGMA_MIN) / (SIGMA_MAX - SIGMA_MIN)
    assert controller.alpha_target == pytest.approx(1 - expected_norm, rel=1e-5)


def test_nonfinite_chunks_drop_target_to_low_and_keep_ema():
    controller = adaptive()
    controller.observe(chunks_with_sigma_w(0.1))
    ema = controller.sigma_ema
    bad = chunks_with_sigma_w(0.1)
    bad[3, 10, 2] = np.nan
    assert controller.observe(bad) == 1.0
    assert controller.alpha_target == 0.0
    assert controller.sigma_ema == ema
    bad[3, 10, 2] = np.inf
    assert controller.observe(bad) == 1.0
    assert controller.sigma_ema == ema


def test_fault_then_recovery_by_slew():
    controller = adaptive()
    controller.observe(chunks_with_sigma_w(0.01))  # very confident: target 1
    controller.fault()
    assert controller.alpha_target == 0.0
    for _ in range(300):
        controller.tick()
    K, D = controller.tick()
    np.testing.assert_array_equal(K, LOW_K)  # fully compliant
    controller.observe(chunks_with_sigma_w(0.01))  # valid again
    assert controller.alpha_target == 1.0
    alphas = []
    for _ in range(250):
        controller.tick()
        alphas.append(controller.alpha)
    steps = np.diff([0.0, *alphas])
    assert np.all(steps >= 0) and np.all(steps <= 0.005 + 1e-12)  # back up, never a jump
    assert alphas[199] == 1.0


def test_tick_returns_read_only_arrays_that_stay_valid():
    controller = adaptive()
    controller.fault()
    K1, _ = controller.tick()
    K1_copy = K1.copy()
    controller.tick()
    np.testing.assert_array_equal(K1, K1_copy)  # a kept reference is not overwritten
    with pytest.raises(ValueError):
        K1[0] = 0.0


def test_reset_restores_alpha0_and_forgets_ema():
    controller = adaptive(alpha0=0.7)
    controller.observe(chunks_with_sigma_w(0.2))
    controller.tick()
    controller.reset()
    assert controller.alpha == controller.alpha_target == 0.7
    assert math.isnan(controller.sigma_ema)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"sigma_min": 0.3}, "greater than sigma_min"),
        ({"gamma": 0.0}, "gamma"),
        ({"gamma": 1.1}, "gamma"),
        ({"dalpha_max": 0.0}, "dalpha_max"),
        ({"alpha0": 1.5}, "alpha0"),
        ({"k_low": HIGH_K, "k_high": LOW_K}, "k_low must be <= k_high"),
        ({"d_high": np.ones(6)}, r"d_high: expected 7"),
        ({"k_low": np.full(7, np.nan)}, "finite"),
    ],
)
def test_adaptive_rejects_bad_arguments(overrides, match):
    with pytest.raises(ValueError, match=match):
        adaptive(**overrides)


def test_fixed_gains_never_move_except_fail_safe():
    controller = FixedGains(MEDIUM_K, MEDIUM_D, LOW_K, LOW_D, SIGMA_MIN, SIGMA_MAX)
    for sigma_w in (0.01, 0.1, 0.5):
        sigma_norm = controller.observe(chunks_with_sigma_w(sigma_w))
        assert 0.0 <= sigma_norm <= 1.0  # logged, but
        K, D = controller.tick()
        np.testing.assert_array_equal(K, MEDIUM_K)  # the gains do not follow it
        np.testing.assert_array_equal(D, MEDIUM_D)
    controller.fault()
    for _ in range(300):
        K, D = controller.tick()
    np.testing.assert_array_equal(K, LOW_K)
    np.testing.assert_array_equal(D, LOW_D)
    controller.observe(chunks_with_sigma_w(0.1))
    K, _ = controller.tick()
    np.testing.assert_allclose(K, 0.005 * MEDIUM_K + 0.995 * LOW_K)  # one slew step back


def test_fixed_gains_deterministic_policy_and_no_fail_safe():
    controller = FixedGains(MEDIUM_K, MEDIUM_D)
    assert math.isnan(controller.observe(np.zeros((1, 100, 7))))  # M = 1: no spread to log
    nan_chunks = np.full((1, 100, 7), np.nan)
    assert controller.observe(nan_chunks) == 1.0
    controller.fault()
    K, D = controller.tick()
    np.testing.assert_array_equal(K, MEDIUM_K)  # without a fail-safe profile nothing changes
    with pytest.raises(ValueError, match="both k_low and d_low"):
        FixedGains(MEDIUM_K, MEDIUM_D, k_low=LOW_K)
    with pytest.raises(ValueError, match="k_low must be <= K"):
        FixedGains(LOW_K, LOW_D, k_low=HIGH_K, d_low=HIGH_D)


# ----------------------------------------------------------------- property tests (hypothesis)
events = st.lists(
    st.one_of(
        st.tuples(st.just("observe"), st.floats(0.0, 1.0), st.booleans()),
        st.tuples(st.just("fault"), st.just(0.0), st.just(False)),
        st.tuples(st.just("ticks"), st.integers(1, 150), st.just(False)),
    ),
    min_size=1,
    max_size=40,
)


def _run_and_check(controller, sequence, k_low, k_high, d_low, d_high, dalpha_max):
    alpha_before = controller.alpha
    for kind, value, corrupt in sequence:
        if kind == "observe":
            chunks = chunks_with_sigma_w(value)
            if corrupt:
                chunks[0, 0, 0] = np.nan
            controller.observe(chunks)
            assert 0.0 <= controller.alpha_target <= 1.0
        elif kind == "fault":
            controller.fault()
        else:
            for _ in range(int(value)):
                K, D = controller.tick()
                assert abs(controller.alpha - alpha_before) <= dalpha_max + 1e-12
                assert 0.0 <= controller.alpha <= 1.0
                alpha_before = controller.alpha
                assert np.all(np.isfinite(K)) and np.all(np.isfinite(D))
                assert np.all(k_low <= K) and np.all(K <= k_high)
                assert np.all(d_low <= D) and np.all(D <= d_high)


@settings(max_examples=80, deadline=None)
@given(sequence=events, dalpha_max=st.floats(1e-4, 0.5), alpha0=st.floats(0.0, 1.0),
       gamma=st.floats(0.01, 1.0))
def test_adaptive_alpha_slew_and_gain_bounds_hold_for_any_inputs(sequence, dalpha_max, alpha0,
                                                                 gamma):
    controller = adaptive(dalpha_max=dalpha_max, alpha0=alpha0, gamma=gamma)
    _run_and_check(controller, sequence, LOW_K, HIGH_K, LOW_D, HIGH_D, dalpha_max)


@settings(max_examples=40, deadline=None)
@given(sequence=events)
def test_fixed_gains_stay_between_fail_safe_and_fixed(sequence):
    controller = FixedGains(MEDIUM_K, MEDIUM_D, LOW_K, LOW_D, SIGMA_MIN, SIGMA_MAX)
    _run_and_check(controller, sequence, LOW_K, MEDIUM_K, LOW_D, MEDIUM_D, 0.005)


@settings(max_examples=200, deadline=None)
@given(alpha=st.floats(0.0, 1.0), low=st.floats(0.0, 500.0), extra=st.floats(0.0, 500.0))
def test_blend_is_within_profiles_for_any_alpha(alpha, low, extra):
    k_low, k_high = np.full(7, low), np.full(7, low + extra)
    controller = AdaptiveStiffness(k_low, k_low, k_high, k_high, 0.0, 1.0, alpha0=alpha)
    K, D = controller.tick()
    assert np.all(k_low <= K) and np.all(K <= k_high)
    assert np.all(k_low <= D) and np.all(D <= k_high)
    if alpha in (0.0, 1.0):
        np.testing.assert_array_equal(K, k_high if alpha == 1.0 else k_low)
