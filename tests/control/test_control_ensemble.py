"""Temporal ensembling: the paper's weights, a hand-computed target, capacity and pruning."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pact.control.ensemble import TemporalEnsembler, ensemble_weights


def constant_chunk(value: float, length: int = 100, dim: int = 7) -> np.ndarray:
    return np.full((length, dim), float(value))


def test_paper_weights_with_eight_predictions():
    weights = ensemble_weights(8, 0.25)
    assert weights.sum() == pytest.approx(1.0)
    assert weights[0] == pytest.approx(0.256, abs=5e-4)  # the oldest: about 25.6 %
    assert weights[-1] == pytest.approx(0.044, abs=5e-4)  # the newest: about 4.4 %
    assert np.all(np.diff(weights) < 0)  # older weighs more


def test_eight_predictions_cover_a_step_at_the_paper_cadence():
    ensembler = TemporalEnsembler(decay=0.25, window=30, max_predictions=8)
    for start in range(0, 32, 4):  # inference every 4 steps: 0, 4, ..., 28
        ensembler.add(start, constant_chunk(start // 4))
    assert ensembler.covering(29) == 8  # step 29: starts 0..28 all still cover it
    expected = ensemble_weights(8, 0.25) @ np.arange(8.0)
    np.testing.assert_allclose(ensembler.target(29), np.full(7, expected))


def test_two_predictions_by_hand():
    ensembler = TemporalEnsembler(decay=0.25, window=30)
    ensembler.add(0, constant_chunk(0.0))
    ensembler.add(4, constant_chunk(1.0))
    # step 5: both cover it; w = (1, e^-0.25) / (1 + e^-0.25), the newer one holds 1.0
    w_new = math.exp(-0.25) / (1 + math.exp(-0.25))
    np.testing.assert_allclose(ensembler.target(5), np.full(7, w_new))
    assert w_new == pytest.approx(0.43782, abs=1e-5)
    np.testing.assert_allclose(ensembler.target(2), 0.0)  # only the first covers step 2
    np.testing.assert_allclose(ensembler.target(31), 1.0)  # the first ended at step 29
    assert ensembler.target(34) is None  # 4 + 30 - 1 = 33 is the last covered step
    assert ensembler.target(-1) is None


def test_target_uses_the_right_row_of_each_chunk():
    chunk = np.arange(100.0)[:, None] * np.ones((1, 7))  # row t holds t
    ensembler = TemporalEnsembler(window=30)
    ensembler.add(10, chunk)
    np.testing.assert_allclose(ensembler.target(10), 0.0)
    np.testing.assert_allclose(ensembler.target(25), 15.0)
    assert ensembler.target(40) is None  # only the first 30 rows are stored


def test_capacity_drops_the_oldest_and_pruning_drops_expired():
    ensembler = TemporalEnsembler(window=30, max_predictions=2)
    for start, value in ((0, 0.0), (1, 1.0), (2, 2.0)):
        ensembler.add(start, constant_chunk(value))
    assert len(ensembler) == 2
    np.testing.assert_allclose(ensembler.target(2), ensemble_weights(2, 0.25) @ [1.0, 2.0])
    unlimited = TemporalEnsembler(window=30, max_predictions=1000)
    for start in range(0, 400, 4):
        unlimited.add(start, constant_chunk(start))
    assert len(unlimited) <= 8  # expired predictions are pruned on add


def test_eight_is_enough_at_the_paper_cadence():
    capped = TemporalEnsembler(window=30, max_predictions=8)
    unlimited = TemporalEnsembler(window=30, max_predictions=1000)
    rng = np.random.default_rng(0)
    for start in range(0, 120, 4):
        chunk = rng.normal(size=(100, 7))
        capped.add(start, chunk)
        unlimited.add(start, chunk)
        for step in range(start, start + 30):  # every future step sees the same predictions
            np.testing.assert_array_equal(capped.target(step), unlimited.target(step))


def test_out_of_order_arrival_is_ordered_by_age():
    in_order = TemporalEnsembler()
    in_order.add(0, constant_chunk(0.0))
    in_order.add(4, constant_chunk(1.0))
    swapped = TemporalEnsembler()
    swapped.add(4, constant_chunk(1.0))
    swapped.add(0, constant_chunk(0.0))
    np.testing.assert_allclose(swapped.target(6), in_order.target(6))


def test_rejects_bad_chunks_and_parameters():
    ensembler = TemporalEnsembler()
    bad = constant_chunk(0.0)
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        ensembler.add(0, bad)
    with pytest.raises(ValueError, match=r"\(k\+1, d\)"):
        ensembler.add(0, np.zeros(7))
    ensembler.add(0, constant_chunk(0.0))
    with pytest.raises(ValueError, match="d=6"):
        ensembler.add(4, constant_chunk(0.0, dim=6))
    for kwargs in ({"decay": -1.0}, {"window": 0}, {"max_predictions": 0}):
        with pytest.raises(ValueError):
            TemporalEnsembler(**kwargs)


@settings(max_examples=60, deadline=None)
@given(
    starts=st.lists(st.integers(0, 60), min_size=1, max_size=12),
    seed=st.integers(0, 1000),
    query=st.integers(0, 100),
)
def test_target_is_within_the_covering_predictions(starts, seed, query):
    rng = np.random.default_rng(seed)
    ensembler = TemporalEnsembler(max_predictions=100)
    rows = []
    for start in sorted(starts):
        chunk = rng.uniform(-2, 2, size=(100, 7))
        ensembler.add(start, chunk)
        if start <= query < start + 30:
            rows.append(chunk[query - start])
    target = ensembler.target(query)
    if target is None:
        return
    stacked = np.stack(rows) if rows else None
    assert stacked is not None  # something covered the query: a row we recorded
    assert np.all(target >= stacked.min(axis=0) - 1e-12)
    assert np.all(target <= stacked.max(axis=0) + 1e-12)
