"""A recorded episode as a robot: the episode runner replays its observations, commands go nowhere.

Offline calibration (``pact.calibrate``, the paper's mode) runs the policy runtime over validation
demonstrations with exactly the inference schedule of closed loop, through this robot, instead of
re-implementing the schedule. Plain NumPy.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

OBSERVATION_KEYS = ("image", "external_torque", "joint_position", "joint_velocity")


class ReplayRobot:
    """``pact.control.loop.Robot`` over a record {key: (T, ...)}: step n serves row n."""

    def __init__(self, record: Mapping[str, np.ndarray], control_hz: float = 500.0,
                 obs_hz: float = 30.0) -> None:
        self.record = record
        self.length = int(len(record["external_torque"]))
        if self.length < 1:
            raise ValueError("ReplayRobot: the record has no steps")
        self.control_hz = float(control_hz)
        self.obs_hz = float(obs_hz)
        self.step_index = 0

    def _observation(self, step: int) -> dict[str, Any]:
        return {key: self.record[key][step] for key in OBSERVATION_KEYS if key in self.record}

    def reset(self, *, seed: int, options: dict[str, Any]) -> tuple[dict, dict]:
        self.step_index = 0
        return self._observation(0), {"step": 0}

    @property
    def commanded_position(self) -> np.ndarray:
        return np.asarray(self.record["joint_position"][self.step_index], dtype=float)

    def joint_position(self) -> np.ndarray:
        return self.commanded_position  # the recorded q of the step being replayed

    def apply_tick(self, q_desired, K, D) -> bool:  # noqa: N803
        return False  # nothing moves: the next observation is the recorded one

    def end_step(self, joint_target: np.ndarray) -> tuple[dict, bool, bool, dict]:
        self.step_index += 1
        truncated = self.step_index >= self.length
        obs = self._observation(min(self.step_index, self.length - 1))
        return obs, False, truncated, {"step": self.step_index}

    def outcome(self) -> dict[str, Any]:
        return {"success": None, "failure_reason": None, "steps": self.step_index,
                "duration_s": self.step_index / self.obs_hz}
