"""Input checks of the policy runtime: is this step's (image, tau_ext) fit to run the policy on?

A failed check is a fault (``pact.control.runtime.FAULT_EVENTS``): the runtime skips the inference
and drops toward the low profile. Plain NumPy.
"""

from __future__ import annotations

import numpy as np

from pact.control.config import SafetyConfig
from pact.control.profiles import NUM_JOINTS

# The faults of the torque input: a step with one of them has no usable tau_ext.
TORQUE_FAULTS = ("missing_torque", "nonfinite_torque", "torque_out_of_range")


class InputChecks:
    """Torque: missing, non-finite, beyond the plausible range. Image: missing, non-finite,
    black, frozen (``frozen_image_steps`` identical consecutive frames; the only state kept)."""

    def __init__(self, config: SafetyConfig) -> None:
        self.config = config
        self.torque_limit = (
            None if config.external_torque_limit is None
            else np.asarray(config.external_torque_limit, dtype=np.float64)
        )
        self.reset()

    def reset(self) -> None:
        self._previous_image: np.ndarray | None = None
        self._identical_frames = 0

    def faults(self, image: np.ndarray | None, external_torque: np.ndarray | None) -> list[str]:
        """The fault names of this step's inputs, in a fixed order (empty: inputs are valid)."""
        found: list[str] = []
        if external_torque is None:
            found.append("missing_torque")
        else:
            torque = np.asarray(external_torque, dtype=np.float64)
            if torque.shape != (NUM_JOINTS,):  # a wiring bug, not a sensor fault
                raise ValueError(
                    f"external_torque must have shape ({NUM_JOINTS},), got {torque.shape}"
                )
            if not np.all(np.isfinite(torque)):
                found.append("nonfinite_torque")
            elif self.torque_limit is not None and np.any(np.abs(torque) > self.torque_limit):
                found.append("torque_out_of_range")
        if image is None:
            found.append("missing_image")
            self._identical_frames = 0
            return found
        frame = np.asarray(image)
        if frame.dtype.kind == "f" and not np.all(np.isfinite(frame)):
            found.append("nonfinite_image")
        elif (
            frame.dtype.kind in "ui"
            and self.config.black_image_max is not None
            and frame.size > 0
            and frame.max() <= self.config.black_image_max
        ):
            found.append("black_image")
        if self.config.frozen_image_steps > 0:
            if self._previous_image is not None and np.array_equal(frame, self._previous_image):
                self._identical_frames += 1
            else:
                self._identical_frames = 0
            self._previous_image = frame.copy()
            if self._identical_frames >= self.config.frozen_image_steps:
                found.append("frozen_image")
        return found
