"""Short videos of representative trials: the camera view with sigma_norm, alpha and the force.

The partner's force is drawn as a bar (|F|) and its horizontal direction as an arrow in the
world x-y plane (arrow up = +x, away from the robot toward the partner; right = +y).
"""

from __future__ import annotations

import logging
import warnings
from pathlib import Path

import cv2
import numpy as np

from pact.reporting.analysis import PHASE_NAMES

log = logging.getLogger(__name__)

PANEL_HEIGHT = 96  # px of the info panel under the camera image
FONT = cv2.FONT_HERSHEY_SIMPLEX


def _open_writer(stem: Path, fps: float, size: tuple[int, int]) -> tuple[cv2.VideoWriter, Path]:
    """An MP4 (mp4v) writer, or an MJPG .avi with a warning if this OpenCV cannot write MP4."""
    path = stem.with_suffix(".mp4")
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), fps, size)
    if writer.isOpened():
        return writer, path
    writer.release()
    path.unlink(missing_ok=True)
    fallback = stem.with_suffix(".avi")
    message = f"OpenCV cannot write mp4v here; writing MJPG {fallback.name} instead"
    warnings.warn(message, RuntimeWarning, stacklevel=3)
    log.warning(message)
    writer = cv2.VideoWriter(str(fallback), cv2.VideoWriter_fourcc(*"MJPG"), fps, size)
    if not writer.isOpened():
        raise RuntimeError(f"OpenCV can write neither mp4v nor MJPG video ({stem})")
    return writer, fallback


def _even(n: float) -> int:
    return max(2, int(round(n / 2)) * 2)


def _bar(canvas: np.ndarray, x: int, y: int, width: int, fraction: float, colour: tuple,
         label: str) -> None:
    cv2.rectangle(canvas, (x, y), (x + width, y + 12), (80, 80, 80), 1)
    if np.isfinite(fraction):
        filled = int(round(np.clip(fraction, 0.0, 1.0) * width))
        cv2.rectangle(canvas, (x, y), (x + filled, y + 12), colour, -1)
    cv2.putText(canvas, label, (x + width + 6, y + 11), FONT, 0.4, (255, 255, 255), 1, cv2.LINE_AA)


def render_frame(frame_rgb: np.ndarray, title: str, step: int, phase: int, sigma_norm: float,
                 alpha: float, force: np.ndarray, force_scale: float, height: int) -> np.ndarray:
    """One video frame (BGR): the camera image scaled to ``height`` over an info panel."""
    h, w = frame_rgb.shape[:2]
    width = _even(w * height / h)
    image = cv2.resize(np.ascontiguousarray(frame_rgb[..., ::-1]), (width, height),
                       interpolation=cv2.INTER_NEAREST if height >= h else cv2.INTER_AREA)
    panel = np.zeros((PANEL_HEIGHT, width, 3), np.uint8)
    phase_name = PHASE_NAMES[phase].lower() if 0 <= phase < len(PHASE_NAMES) else str(phase)
    cv2.putText(panel, f"{title}  t={step}  {phase_name}", (4, 14), FONT, 0.4, (255, 255, 255), 1,
                cv2.LINE_AA)
    bar_width = max(40, width - 190)
    sigma_text = "n/a" if not np.isfinite(sigma_norm) else f"{sigma_norm:.2f}"
    _bar(panel, 4, 22, bar_width, sigma_norm, (60, 160, 255), f"sigma_norm {sigma_text}")
    _bar(panel, 4, 42, bar_width, alpha, (80, 200, 80), f"alpha {alpha:.2f}")
    magnitude = float(np.linalg.norm(force))
    _bar(panel, 4, 62, bar_width, magnitude / force_scale, (60, 60, 230),
         f"partner |F| {magnitude:.1f} N")
    # Horizontal force direction: +x up, +y right (world frame, seen from above).
    centre = (width - 20, 78)
    tip_scale = 14.0 / max(force_scale, 1e-9)
    tip = (int(centre[0] + force[1] * tip_scale), int(centre[1] - force[0] * tip_scale))
    cv2.circle(panel, centre, 15, (90, 90, 90), 1)
    cv2.arrowedLine(panel, centre, tip, (60, 60, 230), 2, tipLength=0.3)
    return np.concatenate([image, panel], axis=0)


def write_trial_video(trace: dict[str, np.ndarray], stem: Path, title: str, stride: int = 1,
                      height: int = 240) -> Path:
    """Write the trace's frames as a video at 30 Hz / stride; returns the written file."""
    frames = trace.get("frames")
    if frames is None or len(frames) == 0:
        raise ValueError(f"{stem}: the trace has no camera frames")
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    height = _even(height)
    width = _even(frames.shape[2] * height / frames.shape[1])
    stride = max(1, int(stride))
    forces = np.asarray(trace["human_force"], dtype=np.float64)
    force_scale = max(1.0, float(np.max(np.linalg.norm(forces, axis=1))))
    writer, path = _open_writer(stem, 30.0 / stride, (width, height + PANEL_HEIGHT))
    try:
        for t in range(0, len(frames), stride):
            writer.write(render_frame(
                frames[t], title, int(trace["step"][t]), int(trace["phase"][t]),
                float(trace["sigma_norm"][t]), float(trace["alpha"][t]), forces[t],
                force_scale, height,
            ))
    finally:
        writer.release()
    return path
