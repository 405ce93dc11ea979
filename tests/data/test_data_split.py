"""The paper's stratified split, and how it scales down to the smaller presets."""

from __future__ import annotations

import pytest
from omegaconf import OmegaConf

from pact.config.stages import DataConfig
from pact.data.manifest import split_counts
from pact.data.split import DEFAULT_DIRECTIONS, DEFAULT_STIFFNESS_PROFILES, stratified_split
from pact.experiment.collection import plan_episodes, trial_seed


def paper_data_cfg():
    data = OmegaConf.structured(DataConfig)
    data.trials_per_condition = 15
    return data


def test_paper_split_is_the_papers() -> None:
    n_train = stratified_split(15)
    assert n_train == {
        ("low", "right"): 13, ("low", "forward"): 13,
        ("low", "left"): 12, ("low", "backward"): 12,
        ("high", "right"): 12, ("high", "forward"): 12,
        ("high", "left"): 13, ("high", "backward"): 13,
    }


def test_paper_plan_counts_without_simulating() -> None:
    plans = plan_episodes(paper_data_cfg())
    assert len(plans) == 120
    counts = split_counts([
        {"split": p.split, "stiffness": p.stiffness, "direction": p.direction} for p in plans
    ])
    assert counts["train"]["total"] == 100 and counts["val"]["total"] == 20
    assert counts["train"]["by_stiffness"] == {"high": 50, "low": 50}
    assert counts["train"]["by_direction"] == {d: 25 for d in DEFAULT_DIRECTIONS}
    assert counts["val"]["by_condition"] == {
        "low/right": 2, "low/forward": 2, "low/left": 3, "low/backward": 3,
        "high/right": 3, "high/forward": 3, "high/left": 2, "high/backward": 2,
    }
    # Validation trials are the last trial indices of each condition, fixed by the plan.
    low_left = [p.split for p in plans if (p.stiffness, p.direction) == ("low", "left")]
    assert low_left == ["train"] * 12 + ["val"] * 3


@pytest.mark.parametrize("per_condition", range(2, 31))
def test_every_condition_in_both_splits(per_condition: int) -> None:
    n_train = stratified_split(per_condition)
    assert set(n_train) == {(s, d) for s in DEFAULT_STIFFNESS_PROFILES for d in DEFAULT_DIRECTIONS}
    for count in n_train.values():
        assert 1 <= count <= per_condition - 1
    n_val = {k: per_condition - v for k, v in n_train.items()}
    # Balanced: no condition has more than one validation trial above another.
    assert max(n_val.values()) - min(n_val.values()) <= 1


def test_too_few_trials_is_refused() -> None:
    with pytest.raises(ValueError, match="trials_per_condition=1"):
        stratified_split(1)


def test_trial_seeds_are_distinct_and_order_free() -> None:
    seeds = {
        trial_seed(0, s, d, i, a)
        for s in DEFAULT_STIFFNESS_PROFILES for d in DEFAULT_DIRECTIONS
        for i in range(15) for a in range(3)
    }
    assert len(seeds) == 2 * 4 * 15 * 3
    assert trial_seed(0, "low", "left", 3, 0) == trial_seed(0, "low", "left", 3, 0)
    assert trial_seed(0, "low", "left", 3, 0) != trial_seed(1, "low", "left", 3, 0)
