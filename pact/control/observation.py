"""What the policy sees at one 30 Hz step: the one observation type from runtime to policy."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Observation:
    """One step's inputs to the policy, as ``PolicyRuntime`` hands them to its ``sample_fn``.

    image: (H, W, 3) uint8 RGB frame (None when the camera gave none).
    external_torque: (7,) N m, tau_ext (None when the robot gave none).
    joint_position: (7,) rad, the measured q (for model.joint_position_token; None if unknown).
    torque_change: (7,) N m, tau_ext minus its 1 s baseline (``pact.control.torque_change``, for
        model.torque_change_token; None before the first usable tau_ext).
    """

    image: np.ndarray | None
    external_torque: np.ndarray | None
    joint_position: np.ndarray | None = None
    torque_change: np.ndarray | None = None
