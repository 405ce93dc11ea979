"""The action-deviation signal against hand-computed values, and its invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from pact.control.deviation import (
    ActionDeviationSignal,
    calibrate_thresholds,
    ema_update,
    min_max_normalise,
    offset_weights,
    per_offset_sigma,
    weighted_sigma,
)

# M = 2 samples, k+1 = 2 offsets, d_a = 2.
# offset 0: (0, 0) and (2, 0) -> mean (1, 0), squared deviations 1 + 1 = 2, / (M-1) = 2
# offset 1: (1, 0) and (1, 4) -> mean (1, 2), squared deviations 4 + 4 = 8, / (M-1) = 8
TWO_SAMPLES = np.array(
    [
        [[0.0, 0.0], [1.0, 0.0]],
        [[2.0, 0.0], [1.0, 4.0]],
    ]
)


def test_per_offset_sigma_two_samples_by_hand():
    sigma = per_offset_sigma(TWO_SAMPLES, eps=0.0 + 1e-8)
    assert sigma == pytest.approx([math.sqrt(2 + 1e-8), math.sqrt(8 + 1e-8)], rel=1e-12)


def test_per_offset_sigma_uses_bessel_correction():
    # M = 3 scalars 1, 2, 3: sum of squared deviations 2, over M - 1 = 2 -> variance 1 (not 2/3).
    chunks = np.array([1.0, 2.0, 3.0]).reshape(3, 1, 1)
    assert per_offset_sigma(chunks, eps=1e-8)[0] == pytest.approx(math.sqrt(1 + 1e-8), rel=1e-12)


def test_identical_samples_give_sqrt_eps():
    chunks = np.tile(np.random.default_rng(0).normal(size=(1, 100, 7)), (10, 1, 1))
    np.testing.assert_allclose(per_offset_sigma(chunks, eps=1e-8), 1e-4, rtol=1e-9)
    assert weighted_sigma(chunks) == pytest.approx(1e-4, rel=1e-9)


def test_per_offset_sigma_rejects_single_sample_and_bad_shapes():
    with pytest.raises(ValueError, match="M >= 2"):
        per_offset_sigma(np.zeros((1, 100, 7)))
    with pytest.raises(ValueError, match=r"\(M, k\+1, d_a\)"):
        per_offset_sigma(np.zeros((10, 7)))


def test_offset_weights_linear_from_start_to_end():
    np.testing.assert_allclose(offset_weights(5, 0.1, 0.9), [0.1, 0.3, 0.5, 0.7, 0.9])
    assert offset_weights(100)[0] == pytest.approx(0.1)
    assert offset_weights(100)[-1] == pytest.approx(0.9)


def test_weighted_sigma_by_hand():
    # weights 0.1 and 0.9 (k = 1): (0.1 sqrt(2) + 0.9 sqrt(8)) / 1.0 = 1.9 sqrt(2)
    assert weighted_sigma(TWO_SAMPLES, eps=1e-12) == pytest.approx(1.9 * math.sqrt(2), rel=1e-9)
    # uniform weights give the plain mean
    expected = (math.sqrt(2) + math.sqrt(8)) / 2
    assert weighted_sigma(TWO_SAMPLES, 0.5, 0.5, eps=1e-12) == pytest.approx(expected, rel=1e-9)


def test_weighted_sigma_emphasises_late_offsets():
    rng = np.random.default_rng(1)
    early = np.zeros((10, 100, 7))
    late = np.zeros((10, 100, 7))
    early[:, :50] = rng.normal(size=(10, 50, 7))  # the same spread, early vs late in the chunk
    late[:, 50:] = early[:, :50]
    assert weighted_sigma(late) > 2 * weighted_sigma(early)


def test_ema_update_by_hand():
    assert ema_update(0.2, 0.4, 0.1) == pytest.approx(0.9 * 0.2 + 0.1 * 0.4)
    assert ema_update(0.2, 0.4, 1.0) == pytest.approx(0.4)  # gamma = 1: no smoothing


def test_signal_initialises_ema_with_first_weighted_sigma_then_smooths():
    signal = ActionDeviationSignal(sigma_min=0.0, sigma_max=10.0, gamma=0.1, eps=1e-12)
    first = signal.update(TWO_SAMPLES)
    sigma_w = 1.9 * math.sqrt(2)
    assert signal.sigma_ema == pytest.approx(sigma_w, rel=1e-9)  # sigma_0,EMA = sigma_0,W
    assert first == pytest.approx(sigma_w / 10.0, rel=1e-9)
    identical = np.zeros((2, 2, 2))
    signal.update(identical)  # sigma_W = sqrt(1e-12) = 1e-6
    assert signal.sigma_ema == pytest.approx(0.9 * sigma_w + 0.1 * 1e-6, rel=1e-9)
    signal.reset()
    assert math.isnan(signal.sigma_ema)


def test_signal_without_thresholds_tracks_ema_but_norm_is_nan():
    signal = ActionDeviationSignal()
    assert math.isnan(signal.update(TWO_SAMPLES))
    assert math.isfinite(signal.sigma_ema)


@pytest.mark.parametrize(
    ("sigma_ema", "expected"),
    [(0.1385, 0.5), (0.061, 0.0), (0.216, 1.0), (0.01, 0.0), (0.5, 1.0)],
)
def test_min_max_normalise_clips_to_unit_interval(sigma_ema, expected):
    assert min_max_normalise(sigma_ema, 0.061, 0.216) == pytest.approx(expected)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"sigma_min": 0.2, "sigma_max": 0.1}, "greater than sigma_min"),
        ({"sigma_min": 0.1, "sigma_max": 0.1}, "greater than sigma_min"),
        ({"sigma_min": 0.1}, "both"),
        ({"gamma": 0.0}, "gamma"),
        ({"gamma": 1.5}, "gamma"),
        ({"eps": 0.0}, "eps"),
        ({"w_start": -0.1}, "w_start"),
    ],
)
def test_signal_rejects_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ActionDeviationSignal(**kwargs)


def test_calibrate_thresholds_by_hand():
    traces = [[0.1, 0.2, 0.5], np.array([0.05, 0.3])]
    sigma_min, sigma_max = calibrate_thresholds(traces)
    assert sigma_min == pytest.approx((0.1 + 0.05) / 2 * 0.9)  # 0.0675
    assert sigma_max == pytest.approx((0.5 + 0.3) / 2 * 0.6)  # 0.24
    # the paper's own values come out of traces whose mean extremes are 0.0678 and 0.36
    s_min, s_max = calibrate_thresholds([[0.061 / 0.9, 0.216 / 0.6]])
    assert (s_min, s_max) == (pytest.approx(0.061), pytest.approx(0.216))


@pytest.mark.parametrize(
    ("traces", "match"),
    [
        ([], "no traces"),
        ([[0.1, 0.2], []], "trace 1"),
        ([[0.1, float("nan"), 0.3]], "non-finite value nan at position 1"),
        ([[0.1, 0.1], [0.1]], "sigma_max=.* <= sigma_min"),
    ],
)
def test_calibrate_thresholds_clear_errors(traces, match):
    with pytest.raises(ValueError, match=match):
        calibrate_thresholds(traces)


def test_calibrate_thresholds_rejects_bad_margins():
    with pytest.raises(ValueError, match="max_margin"):
        calibrate_thresholds([[0.1, 0.5]], max_margin=1.0)


chunk_arrays = st.tuples(st.integers(2, 6), st.integers(1, 8), st.integers(1, 4)).flatmap(
    lambda shape: arrays(np.float64, shape, elements=st.floats(-5, 5, width=32))
)


@settings(max_examples=60, deadline=None)
@given(chunks=chunk_arrays, shift=st.floats(-3, 3), permutation_seed=st.integers(0, 100))
def test_sigma_invariants(chunks, shift, permutation_seed):
    sigma = per_offset_sigma(chunks)
    assert np.all(sigma >= math.sqrt(1e-8) - 1e-15)
    # the spread does not depend on where the samples are or on their order
    np.testing.assert_allclose(per_offset_sigma(chunks + shift), sigma, rtol=1e-6, atol=1e-6)
    order = np.random.default_rng(permutation_seed).permutation(chunks.shape[0])
    np.testing.assert_allclose(per_offset_sigma(chunks[order]), sigma, rtol=1e-9, atol=1e-12)
    # a weighted mean lies between the smallest and largest per-offset value
    sigma_w = weighted_sigma(chunks)
    assert sigma.min() - 1e-12 <= sigma_w <= sigma.max() + 1e-12
