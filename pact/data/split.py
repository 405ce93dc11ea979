"""The paper's manual stratified train/validation split, made a deterministic function.

Paper (Data Collection): 15 trials per (stiffness, direction) condition, 100 train / 20 val;
low-stiffness train 13 right, 13 forward, 12 left, 12 backward; high-stiffness train 12 right,
12 forward, 13 left, 13 backward. No random split, no seed.

The rule that reproduces it and scales to other sizes: the validation share (20 of 120 = 1/6)
gives a total validation count; every condition gets the same base count and the remainder goes
one each to conditions in a checkerboard order over (stiffness, direction) that keeps each
stiffness and each direction as balanced as possible (the paper's 2/3 alternation). Every
condition keeps at least one validation and one training trial, so small presets still have every
direction and stiffness in both splits. The validation trials of a condition are its last trial
indices; the split is written into the manifest and never re-drawn when loading.
"""

from __future__ import annotations

from collections.abc import Sequence

from pact.common import paper

DEFAULT_DIRECTIONS = paper.DIRECTIONS
DEFAULT_STIFFNESS_PROFILES = paper.STIFFNESS_PROFILES
PAPER_VAL_FRACTION = paper.VAL_TRIALS / paper.DEMONSTRATIONS


def _extra_priority(n_stiffness: int, n_directions: int) -> list[tuple[int, int]]:
    """(stiffness index, direction index) pairs in the order they receive a remainder trial.

    Each successive stiffness profile starts half the direction list further on, and profiles take
    turns, so with 4 directions x 2 profiles the first four extras go to low-left, high-right,
    low-backward, high-forward: each direction once, each profile twice (the paper's pattern).
    """
    half = n_directions // 2

    def rank(pair: tuple[int, int]) -> tuple[int, int]:
        s, d = pair
        return ((d - half - s * half) % n_directions, s)

    pairs = [(s, d) for s in range(n_stiffness) for d in range(n_directions)]
    return sorted(pairs, key=rank)


def stratified_split(
    trials_per_condition: int,
    directions: Sequence[str] = DEFAULT_DIRECTIONS,
    stiffness_profiles: Sequence[str] = DEFAULT_STIFFNESS_PROFILES,
    val_fraction: float = PAPER_VAL_FRACTION,
) -> dict[tuple[str, str], int]:
    """Number of training trials per (stiffness, direction); the rest of each condition is val."""
    n = int(trials_per_condition)
    if n < 2:
        raise ValueError(
            f"data.trials_per_condition={trials_per_condition}: need at least 2 per condition so "
            "that every condition is in both the training and the validation split"
        )
    if not 0.0 < val_fraction < 1.0:
        raise ValueError(f"data.val_fraction={val_fraction} must lie strictly between 0 and 1")
    if len(set(directions)) != len(directions) or len(set(stiffness_profiles)) != len(
        stiffness_profiles
    ):
        raise ValueError(f"duplicate names in directions {list(directions)} or "
                         f"stiffness_profiles {list(stiffness_profiles)}")
    n_conditions = len(directions) * len(stiffness_profiles)
    # The epsilon keeps 120 * (20/120) from rounding down through float error.
    n_val_total = int(n_conditions * n * val_fraction + 0.5 + 1e-9)
    base, remainder = divmod(n_val_total, n_conditions)
    receives_extra = set(_extra_priority(len(stiffness_profiles), len(directions))[:remainder])
    n_train: dict[tuple[str, str], int] = {}
    for s, stiffness in enumerate(stiffness_profiles):
        for d, direction in enumerate(directions):
            n_val = base + (1 if (s, d) in receives_extra else 0)
            n_val = min(max(n_val, 1), n - 1)
            n_train[(stiffness, direction)] = n - n_val
    return n_train


def split_of_trial(trial_index: int, trials_per_condition: int, n_train: int) -> str:
    """'train' for the first n_train trial indices of a condition, 'val' for the last ones."""
    if not 0 <= trial_index < trials_per_condition:
        raise ValueError(f"trial index {trial_index} outside 0..{trials_per_condition - 1}")
    return "train" if trial_index < n_train else "val"
