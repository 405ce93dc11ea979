"""Camera sources for the bridge: ``read() -> (H, W, 3) uint8 RGB or None`` at the trained size.

- ``OpenCVCamera``: ``cv2.VideoCapture`` on an index ("0") or a file / URL; asks for the paper's
  640x480.
- ``RealSenseCamera``: the paper's D435 colour stream through pyrealsense2 (where installed).
- ``SyntheticCamera``: a moving test pattern (time-varying, so never "frozen"), optionally turning
  black or freezing after a set time, for the end-to-end tests and camera-less dry runs.

Every source resizes its frame to (out_width, out_height), the harness camera's size the policy
was trained on (``sim.camera``), with ``cv2.INTER_AREA``; the policy's own transform then resizes
to ``model.image_size`` exactly as in training. A source that fails returns None: the runtime
counts a ``missing_image`` fault and drops to the low profile.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import cv2
import numpy as np

from pact.common.errors import PactError


def _to_output(frame_bgr: np.ndarray | None, width: int, height: int, bgr: bool = True
               ) -> np.ndarray | None:
    if frame_bgr is None or frame_bgr.ndim != 3 or frame_bgr.shape[2] != 3:
        return None
    rgb = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2RGB) if bgr else frame_bgr
    if rgb.shape[:2] != (height, width):
        rgb = cv2.resize(rgb, (width, height), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(rgb, dtype=np.uint8)


class OpenCVCamera:
    """A V4L2 / file / stream capture; ``device`` "0" is capture index 0."""

    def __init__(self, device: str, out_width: int, out_height: int,
                 capture_width: int = 640, capture_height: int = 480, fps: int = 30) -> None:
        source: int | str = int(device) if str(device).isdigit() else str(device)
        self.capture = cv2.VideoCapture(source)
        if not self.capture.isOpened():
            raise PactError(f"robot.camera.device={device!r}: OpenCV cannot open it (a capture "
                            "index such as 0, or a video file / URL)")
        self.capture.set(cv2.CAP_PROP_FRAME_WIDTH, capture_width)
        self.capture.set(cv2.CAP_PROP_FRAME_HEIGHT, capture_height)
        self.capture.set(cv2.CAP_PROP_FPS, fps)
        self.size = (int(out_width), int(out_height))

    def read(self) -> np.ndarray | None:
        ok, frame = self.capture.read()
        return _to_output(frame if ok else None, *self.size)

    def close(self) -> None:
        self.capture.release()


class RealSenseCamera:
    """The D435's colour stream (rgb8) at capture_width x capture_height, fps."""

    def __init__(self, out_width: int, out_height: int, capture_width: int = 640,
                 capture_height: int = 480, fps: int = 30) -> None:
        try:
            import pyrealsense2 as rs
        except ImportError:
            raise PactError("robot.camera.kind=realsense needs pyrealsense2 (pip install "
                            "pyrealsense2); or use robot.camera.kind=opencv") from None
        self._rs = rs
        self.pipeline = rs.pipeline()
        config = rs.config()
        config.enable_stream(rs.stream.color, capture_width, capture_height, rs.format.rgb8, fps)
        self.pipeline.start(config)
        self.size = (int(out_width), int(out_height))

    def read(self) -> np.ndarray | None:
        frames = self.pipeline.poll_for_frames()
        color = frames.get_color_frame() if frames else None
        if not color:
            frames = self.pipeline.wait_for_frames(timeout_ms=100)
            color = frames.get_color_frame() if frames else None
        if not color:
            return None
        return _to_output(np.asanyarray(color.get_data()), *self.size, bgr=False)

    def close(self) -> None:
        self.pipeline.stop()


class SyntheticCamera:
    """A smooth moving pattern (never two equal frames), plus an optional injected fault.

    fault: "none" | "black" (all-zero frames) | "frozen" (the same frame over and over), from
    ``fault_after_s`` seconds after the first read.
    """

    def __init__(self, out_width: int, out_height: int, fault: str = "none",
                 fault_after_s: float = 2.0, clock: Callable[[], float] = time.monotonic) -> None:
        self.width, self.height = int(out_width), int(out_height)
        self.fault, self.fault_after_s, self.clock = fault, float(fault_after_s), clock
        self._start: float | None = None
        self._frozen: np.ndarray | None = None
        self._count = 0
        y, x = np.mgrid[0:self.height, 0:self.width]
        self._x, self._y = x / max(self.width - 1, 1), y / max(self.height - 1, 1)

    def _pattern(self, t: float) -> np.ndarray:
        phase = 2.0 * np.pi * (self._x + 0.25 * t)
        red = 128 + 100 * np.sin(phase)
        green = 128 + 100 * np.cos(2.0 * np.pi * (self._y - 0.2 * t))
        blue = np.full_like(red, 60 + (self._count % 7))  # a counter: consecutive frames differ
        return np.stack([red, green, blue], axis=-1).astype(np.uint8)

    def read(self) -> np.ndarray | None:
        now = self.clock()
        if self._start is None:
            self._start = now
        self._count += 1
        faulted = self.fault != "none" and now - self._start >= self.fault_after_s
        if faulted and self.fault == "black":
            return np.zeros((self.height, self.width, 3), np.uint8)
        if faulted and self.fault == "frozen":
            if self._frozen is None:
                self._frozen = self._pattern(now - self._start)
            return self._frozen.copy()
        return self._pattern(now - self._start)

    def close(self) -> None:
        pass


def open_camera(cfg, out_width: int, out_height: int):
    """The source ``robot.camera`` names (a CameraSourceConfig or a mapping with its keys)."""
    get = cfg.get if hasattr(cfg, "get") else lambda key: getattr(cfg, key)
    kind = get("kind")
    if kind == "synthetic":
        return SyntheticCamera(out_width, out_height, get("synthetic_fault"),
                               get("synthetic_fault_after_s"))
    sizes = {"capture_width": get("capture_width"), "capture_height": get("capture_height"),
             "fps": get("fps")}
    if kind == "realsense":
        return RealSenseCamera(out_width, out_height, **sizes)
    if kind == "opencv":
        return OpenCVCamera(str(get("device")), out_width, out_height, **sizes)
    raise PactError(f"robot.camera.kind={kind!r}: must be opencv, realsense or synthetic")
