"""One recorder for every episode: the demonstration record and the eval trace, one row per step.

Row n (docs/architecture.md, "Episode record") holds what the agent saw at the start of 30 Hz
step n and what the loop commanded during it:

- ``image``, ``external_torque``, ``joint_position``, ``joint_velocity``: the observation handed
  to ``agent.act(n, obs)``;
- ``box_pose``, ``phase``, ``human_force``: the robot's info at the same moment (in the harness
  ``human_force`` is the mean over the previous step's ticks, the latest measurement then);
- ``joint_target``: the target commanded for step n (reached at the step's last tick);
- ``stiffness``, ``damping``, ``alpha``: the first tick of step n; ``sigma_norm``: the agent's
  latest normalised spread at that tick (NaN before its first inference, or for scripted agents).

``episode_arrays()`` is the demonstration record the store writes; ``trace_arrays()`` the eval
trace (``traces/trial_NNN.npz``). Missing info keys (a real robot has no box pose) are NaN.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

EPISODE_KEYS = ("image", "external_torque", "joint_position", "joint_velocity", "joint_target",
                "stiffness", "damping", "box_pose", "human_force", "phase")
TRACE_KEYS = ("step", "phase", "external_torque", "joint_position", "joint_target", "sigma_norm",
              "alpha", "stiffness", "damping", "box_position", "box_displacement", "human_force")
TRACE_DTYPES = {"step": np.int32, "phase": np.int8}
_INFO_SHAPES = {"box_pose": 7, "human_force": 3}


class EpisodeRecorder:
    """Rows of one episode; ``frames``: keep the camera images (else none are stored).

    ``frame_shape`` (H, W, 3): a robot's camera may return no frame at a step (a
    ``missing_image`` fault); that row then stores an all-black frame of this shape, so the
    images stay one per step, and a black frame is what every reader (and the runtime's
    black-image check) takes for no image. Without it (the harness, which always renders) a
    missing frame is an error.
    """

    def __init__(self, frames: bool = True, frame_shape: tuple[int, int, int] | None = None
                 ) -> None:
        self.frames = bool(frames)
        self.frame_shape = None if frame_shape is None else tuple(int(v) for v in frame_shape)
        self.rows: dict[str, list] = {key: [] for key in (*EPISODE_KEYS, "sigma_norm", "alpha",
                                                          "box_displacement")}

    def add(self, obs: Mapping[str, Any], info: Mapping[str, Any], command) -> None:
        """One row: ``command`` is the loop's ``StepCommand`` for this step."""
        rows = self.rows
        if self.frames:
            image = obs.get("image")
            if image is None:
                if self.frame_shape is None:
                    raise ValueError(f"step {len(rows['joint_target'])}: no image to record "
                                     "(EpisodeRecorder(frame_shape=...) records a black frame)")
                image = np.zeros(self.frame_shape, np.uint8)
            rows["image"].append(image)
        for key in ("external_torque", "joint_position", "joint_velocity"):
            rows[key].append(obs[key])
        rows["joint_target"].append(np.asarray(command.joint_target, dtype=np.float32))
        rows["stiffness"].append(np.asarray(command.stiffness, dtype=np.float32))
        rows["damping"].append(np.asarray(command.damping, dtype=np.float32))
        rows["sigma_norm"].append(command.sigma_norm)
        rows["alpha"].append(command.alpha)
        for key, size in _INFO_SHAPES.items():
            value = info.get(key)
            rows[key].append(np.full(size, np.nan, np.float32) if value is None
                             else np.asarray(value, dtype=np.float32))
        rows["phase"].append(np.int8(int(info.get("phase", -1))))
        displacement = info.get("box_displacement")
        rows["box_displacement"].append(np.nan if displacement is None else displacement[0])

    def __len__(self) -> int:
        return len(self.rows["phase"])

    def _stack(self, key: str, dtype) -> np.ndarray:
        rows = self.rows[key]
        return np.stack(rows).astype(dtype) if rows else np.zeros((0, 1), dtype)

    def episode_arrays(self) -> dict[str, np.ndarray]:
        """The demonstration record: image (T, H, W, 3) uint8 (if kept), phase (T,) int8, the
        rest (T, n) float32."""
        out: dict[str, np.ndarray] = {}
        if self.rows["image"]:
            out["image"] = np.stack(self.rows["image"]).astype(np.uint8)
        for key in EPISODE_KEYS:
            if key == "image":
                continue
            out[key] = (np.asarray(self.rows[key], dtype=np.int8) if key == "phase"
                        else self._stack(key, np.float32))
        return out

    def trace_arrays(self) -> dict[str, np.ndarray]:
        """The eval trace (TRACE_KEYS, plus ``frames`` when images were kept)."""
        episode = self.episode_arrays()
        trace = {
            "step": np.arange(len(self), dtype=np.int32),
            "phase": episode["phase"],
            "external_torque": episode["external_torque"],
            "joint_position": episode["joint_position"],
            "joint_target": episode["joint_target"],
            "sigma_norm": np.asarray(self.rows["sigma_norm"], dtype=np.float32),
            "alpha": np.asarray(self.rows["alpha"], dtype=np.float32),
            "stiffness": episode["stiffness"],
            "damping": episode["damping"],
            "box_position": episode["box_pose"][:, :3],
            "box_displacement": np.asarray(self.rows["box_displacement"], dtype=np.float32),
            "human_force": episode["human_force"],
        }
        if "image" in episode:
            trace["frames"] = episode["image"]
        return trace
