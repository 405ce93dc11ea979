"""z-score statistics of actions and external torques, computed on the training split only.

They travel with the dataset (``stats.json`` beside the manifest) and inside every checkpoint and
exported policy, so a policy always de-normalises with the statistics it was trained with.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pact.common.utils import load_json

# A joint that never moved in the training split would divide by zero; its std is floored.
MIN_STD = 1e-3


@dataclass(frozen=True)
class NormStats:
    """Per-dimension mean and standard deviation, each (d,) float64."""

    action_mean: np.ndarray
    action_std: np.ndarray
    torque_mean: np.ndarray
    torque_std: np.ndarray

    @classmethod
    def from_arrays(cls, actions: np.ndarray, torques: np.ndarray) -> NormStats:
        """actions (N, d_a), torques (N, d_tau): every training-split row stacked."""
        return cls(
            action_mean=actions.mean(axis=0),
            action_std=np.maximum(actions.std(axis=0), MIN_STD),
            torque_mean=torques.mean(axis=0),
            torque_std=np.maximum(torques.std(axis=0), MIN_STD),
        )

    def normalize_action(self, action: np.ndarray) -> np.ndarray:
        return (action - self.action_mean) / self.action_std  # q = (q_raw - mu) / s

    def denormalize_action(self, action: np.ndarray) -> np.ndarray:
        return action * self.action_std + self.action_mean  # q_raw = q s + mu

    def normalize_torque(self, torque: np.ndarray) -> np.ndarray:
        return (torque - self.torque_mean) / self.torque_std

    def to_dict(self) -> dict[str, list[float]]:
        return {k: np.asarray(getattr(self, k), dtype=float).tolist() for k in _FIELDS}

    @classmethod
    def from_dict(cls, data: dict, source: str = "<dict>") -> NormStats:
        missing = [k for k in _FIELDS if k not in data]
        if missing:
            raise ValueError(f"{source}: normalisation stats lack {missing}")
        arrays = {k: np.asarray(data[k], dtype=np.float64) for k in _FIELDS}
        for k, v in arrays.items():
            if v.ndim != 1 or not np.all(np.isfinite(v)):
                raise ValueError(f"{source}: stats field {k!r} must be a finite 1-D list: {v!r}")
        for a, b in (("action_mean", "action_std"), ("torque_mean", "torque_std")):
            if arrays[a].shape != arrays[b].shape:
                raise ValueError(f"{source}: {a} and {b} differ in length")
            if np.any(arrays[b] <= 0):
                raise ValueError(f"{source}: {b} must be positive")
        return cls(**arrays)

    def save(self, path: Path) -> None:
        path = Path(path)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=2))
        tmp.replace(path)

    @classmethod
    def load(cls, path: Path) -> NormStats:
        data = load_json(path, "normalisation stats file")
        return cls.from_dict(data, source=str(path))

    @property
    def action_dim(self) -> int:
        return int(self.action_mean.shape[0])


_FIELDS = ("action_mean", "action_std", "torque_mean", "torque_std")
