"""The paper's evaluation protocol as a trial plan: every condition runs the same seeds."""

from __future__ import annotations

from typing import Any

from omegaconf import DictConfig


def trial_plan(cfg: DictConfig) -> list[dict[str, Any]]:
    """[{index, direction, seed}] in the paper's cycle; seeds shared by every condition."""
    directions = list(cfg.eval.directions)
    total = int(cfg.eval.trials_per_direction) * len(directions)
    base = int(cfg.eval.seed_offset) + 1000 * int(cfg.seed)
    return [{"index": i, "direction": directions[i % len(directions)], "seed": base + i}
            for i in range(total)]
