"""Temporal ensembling of overlapping action chunks (paper Sec. IV-D, following ACT).

Each inference event stores the first ``window`` steps of its (de-normalised) control candidate,
starting at the observation step it was computed from. The target for a step is the weighted
mean of every stored prediction covering it, w_i = exp(-decay i) with i = 0 the oldest, so older
predictions weigh more and consecutive chunks join smoothly.

With a 30-step window and an inference every 4 steps a step is covered by at most 8 predictions
(30 / 4 rounded up): ``max_predictions = 8`` then never drops a prediction that still covers a
future step; a smaller cap drops the oldest first.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pact.common import paper


def ensemble_weights(num_predictions: int, decay: float) -> np.ndarray:
    """Normalised weights of ``num_predictions`` overlapping predictions, oldest first, (N,)."""
    ages = np.arange(num_predictions, dtype=np.float64)
    weights = np.exp(-decay * ages)  # w_i = exp(-m i), i = 0 the oldest
    return weights / weights.sum()  # q_target = (1 / W) sum_i w_i q_i


@dataclass
class _Prediction:
    start_step: int
    targets: np.ndarray  # (window, d) joint targets for steps start_step .. start_step + window - 1

    @property
    def end_step(self) -> int:  # the last step it covers
        return self.start_step + self.targets.shape[0] - 1


class TemporalEnsembler:
    """Buffer of overlapping predictions; ``target(step)`` is their exponentially weighted mean."""

    def __init__(self, decay: float = paper.ENSEMBLE_DECAY, window: int = paper.ENSEMBLE_WINDOW,
                 max_predictions: int = paper.ENSEMBLE_MAX_PREDICTIONS) -> None:
        if not (math.isfinite(decay) and decay >= 0):
            raise ValueError(f"ensemble decay={decay}: must be finite and >= 0")
        if window < 1:
            raise ValueError(f"ensemble window={window}: must be >= 1 step")
        if max_predictions < 1:
            raise ValueError(f"ensemble max_predictions={max_predictions}: must be >= 1")
        self.decay = float(decay)
        self.window = int(window)
        self.max_predictions = int(max_predictions)
        self._predictions: list[_Prediction] = []  # sorted by start_step, oldest first

    def __len__(self) -> int:
        return len(self._predictions)

    def reset(self) -> None:
        self._predictions.clear()

    def add(self, step: int, chunk: np.ndarray) -> None:
        """Store the first ``window`` rows of ``chunk`` (k+1, d) as targets from ``step`` on."""
        chunk = np.asarray(chunk, dtype=np.float64)
        if chunk.ndim != 2 or chunk.shape[0] < 1:
            raise ValueError(f"chunk must have shape (k+1, d), got {chunk.shape}")
        if not np.all(np.isfinite(chunk[: self.window])):
            raise ValueError("chunk has non-finite targets: they must never reach the robot")
        if self._predictions and chunk.shape[1] != self._predictions[0].targets.shape[1]:
            raise ValueError(
                f"chunk has d={chunk.shape[1]}, stored predictions d="
                f"{self._predictions[0].targets.shape[1]}"
            )
        prediction = _Prediction(int(step), chunk[: self.window].copy())
        # Keep the buffer ordered by age even if a delayed result arrives after a newer one.
        index = len(self._predictions)
        while index > 0 and self._predictions[index - 1].start_step > prediction.start_step:
            index -= 1
        self._predictions.insert(index, prediction)
        self.prune(self._predictions[-1].start_step)
        while len(self._predictions) > self.max_predictions:
            self._predictions.pop(0)  # over capacity: the oldest goes first

    def prune(self, step: int) -> None:
        """Drop predictions that cover nothing at or after ``step``."""
        self._predictions = [p for p in self._predictions if p.end_step >= step]

    def covering(self, step: int) -> int:
        """How many stored predictions cover ``step``."""
        return sum(p.start_step <= step <= p.end_step for p in self._predictions)

    def target(self, step: int) -> np.ndarray | None:
        """Ensembled target for ``step`` (d,), or None when no prediction covers it."""
        rows = [
            p.targets[step - p.start_step]
            for p in self._predictions
            if p.start_step <= step <= p.end_step
        ]
        if not rows:
            return None
        weights = ensemble_weights(len(rows), self.decay)
        return weights @ np.stack(rows)
