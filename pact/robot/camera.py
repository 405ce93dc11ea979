"""Camera sources for the bridge: ``read() -> (H, W, 3) uint8 RGB or None`` at the trained size.

- ``OpenCVCamera``: ``cv2.VideoCapture`` on an index ("0") or a file / URL; asks for the paper's
  640x480. ``capture.read()`` can block for ever on a dead or unplugged device, so it runs on a
  ``FrameGrabber`` thread; lost frames (or a file that has ended) leave the last frame to age
  until it is None. A video file is replayed at its own frame rate, as a live camera would
  deliver it.
- ``RealSenseCamera``: the paper's D435 colour stream through pyrealsense2 (where installed),
  read on a ``FrameGrabber`` thread with ``try_wait_for_frames`` (no exception on a timeout); a
  timeout, a frame set without colour, or a RuntimeError from pyrealsense2 (a device gone) is a
  lost frame.
- ``SyntheticCamera``: a moving test pattern (time-varying, so never "frozen"), optionally turning
  black, freezing or stalling (no new frame: None once the last is older than the maximum age)
  after a set time, for the end-to-end tests and camera-less dry runs.

Every source resizes its frame to (out_width, out_height), the harness camera's size the policy
was trained on (``sim.camera``), with ``cv2.INTER_AREA``; the policy's own transform then resizes
to ``model.image_size`` exactly as in training.

``read()`` never raises for a lost frame and never waits: the robot bridge calls it from its main
loop between two 2 ms ticks of the 500 Hz reference, which must not be made late. It returns at
once the newest frame if that was grabbed within ``max_frame_age_s``
(``robot.camera.max_frame_age_s``) of now, else None (none yet, or a camera stalled, dead or
unplugged), which the runtime counts as a ``missing_image`` fault and answers by dropping to the
low profile. When the loop reads faster than the camera delivers, two consecutive reads may
return the same frame: that is not a fault (the runtime's frozen-camera check needs
``robot.frozen_image_steps``, 10 by default, identical frames in a row), while a camera that
really stops delivering reads None within ``max_frame_age_s``. A returned frame may be returned
again, so callers must not modify it in place.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Callable

import cv2
import numpy as np

from pact.common.errors import PactError
from pact.robot.config import CameraSourceConfig

log = logging.getLogger(__name__)

DEFAULT_MAX_FRAME_AGE_S = CameraSourceConfig.max_frame_age_s


def _to_output(frame_bgr: np.ndarray | None, width: int, height: int, bgr: bool = True
               ) -> np.ndarray | None:
    if frame_bgr is None or frame_bgr.ndim != 3 or frame_bgr.shape[2] != 3:
        return None
    rgb = cv2.cvtColor(frame_bgr, cv2.COLOR_BGR2RGB) if bgr else frame_bgr
    if rgb.shape[:2] != (height, width):
        rgb = cv2.resize(rgb, (width, height), interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(rgb, dtype=np.uint8)


class FrameGrabber:
    """Calls a source's blocking ``grab() -> frame | None`` on a daemon thread, keeps the newest
    frame with the ``time.monotonic()`` at which it was grabbed.

    ``read(max_age_s)`` never waits, neither on the device nor on this thread: it returns at once
    the newest frame if it was grabbed within ``max_age_s`` of now, else None (none yet, a grab
    blocked on a stalled / dead / unplugged device, or closed). The same frame is returned again
    by the next read when no newer one has been grabbed meanwhile. A grab that returns None or
    raises is a lost frame, not the end of the thread (the next grab may succeed: a cable
    re-seated, a late frame set); the last good frame then ages until it reads None.
    """

    def __init__(self, grab: Callable[[], np.ndarray | None], name: str = "camera",
                 retry_s: float = 0.005) -> None:
        self._grab, self._retry_s = grab, float(retry_s)
        self._stop = threading.Event()
        # (frame, time.monotonic() when grabbed), replaced as one tuple: a single attribute
        # store is atomic, so read() takes no lock the grab thread could be holding.
        self._latest: tuple[np.ndarray, float] | None = None
        self.frames = 0  # good frames grabbed so far
        self.failures = 0  # grabs that gave no frame (None or an exception)
        self.last_error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name=f"{name}-grabber", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        failing = False
        while not self._stop.is_set():
            try:
                frame = self._grab()
            except Exception as err:  # a lost frame (e.g. pyrealsense2's RuntimeError): go on
                frame, self.last_error = None, err
                if not failing:  # once per outage, not 30 times a second
                    log.warning("camera grab failed (%s: %s); frames count as missing until "
                                "it recovers", type(err).__name__, err)
            if frame is None:
                self.failures += 1
                failing = True
                # A grab that fails at once (a file at its end, an unplugged device) would
                # otherwise spin a core and starve the control loop of the GIL.
                self._stop.wait(self._retry_s)
                continue
            failing = False
            self._latest = (frame, time.monotonic())
            self.frames += 1

    def read(self, max_age_s: float) -> np.ndarray | None:
        """At once: the newest frame if grabbed within max_age_s of now, else None.

        Two reads closer together than the camera's frame period return the same frame; that is
        no fault (the frozen check needs frozen_image_steps identical frames in a row), whereas
        a camera that stops delivering reads None once its last frame is max_age_s old."""
        latest = self._latest
        if latest is None or self._stop.is_set():
            return None
        frame, grabbed_at = latest
        if time.monotonic() - grabbed_at > max_age_s:
            return None
        return frame

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def close(self, join_timeout_s: float = 1.0) -> bool:
        """Stops the thread; True if it ended within join_timeout_s (a grab blocked on a dead
        device may never return: the daemon thread is then left to end with the process)."""
        self._stop.set()  # read() returns None from now on
        if self._thread is not threading.current_thread():
            self._thread.join(join_timeout_s)
        return not self._thread.is_alive()


class OpenCVCamera:
    """A V4L2 / file / stream capture; ``device`` "0" is capture index 0."""

    def __init__(self, device: str, out_width: int, out_height: int,
                 capture_width: int = 640, capture_height: int = 480, fps: int = 30,
                 max_frame_age_s: float = DEFAULT_MAX_FRAME_AGE_S) -> None:
        source: int | str = int(device) if str(device).isdigit() else str(device)
        self.capture = cv2.VideoCapture(source)
        if not self.capture.isOpened():
            raise PactError(f"robot.camera.device={device!r}: OpenCV cannot open it (a capture "
                            "index such as 0, or a video file / URL)")
        self.capture.set(cv2.CAP_PROP_FRAME_WIDTH, capture_width)
        self.capture.set(cv2.CAP_PROP_FRAME_HEIGHT, capture_height)
        self.capture.set(cv2.CAP_PROP_FPS, fps)
        self.size = (int(out_width), int(out_height))
        self.max_frame_age_s = float(max_frame_age_s)
        # A file decodes as fast as the CPU allows: unpaced, the thread would run through it
        # in a burst and every read() after max_frame_age_s would be None. A device or a
        # stream paces itself.
        self._period_s = 0.0
        if isinstance(source, str) and os.path.isfile(source):
            file_fps = self.capture.get(cv2.CAP_PROP_FPS)
            self._period_s = 1.0 / (file_fps if file_fps > 0 else fps)
        self._next_due = time.monotonic()
        self.grabber = FrameGrabber(self._grab, name="opencv")

    def _grab(self) -> np.ndarray | None:
        if self._period_s:
            delay = self._next_due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            self._next_due = max(self._next_due + self._period_s, time.monotonic())
        ok, frame = self.capture.read()  # may block for ever on a dead device: on the thread
        return _to_output(frame if ok else None, *self.size)

    def read(self) -> np.ndarray | None:
        return self.grabber.read(self.max_frame_age_s)

    def close(self) -> None:
        # Releasing the capture while the thread is inside capture.read() is undefined in
        # OpenCV (a crash at worst); a thread stuck on a dead device keeps it to process exit.
        if self.grabber.close():
            self.capture.release()


def select_realsense_serial(wanted: str, found: list[str]) -> str:
    """The serial number to open: ``wanted`` (``robot.camera.serial``) if it is among ``found``,
    the only device when none is named; else a `PactError` naming the serials found."""
    listing = ", ".join(found) or "none"
    if wanted:
        if wanted not in found:
            raise PactError(f"robot.camera.serial={wanted!r}: no such RealSense connected "
                            f"(found: {listing})")
        return wanted
    if len(found) != 1:
        raise PactError(f"robot.camera.serial is unset and {len(found)} RealSense devices are "
                        f"connected (found: {listing}); name the front camera's serial")
    return found[0]


class RealSenseCamera:
    """The D435's colour stream (rgb8) at capture_width x capture_height, fps.

    ``pipeline``: an already started pipeline to read instead of opening the device (the tests
    pass a stand-in with ``try_wait_for_frames``); pyrealsense2 is then not imported.
    """

    def __init__(self, out_width: int, out_height: int, capture_width: int = 640,
                 capture_height: int = 480, fps: int = 30,
                 max_frame_age_s: float = DEFAULT_MAX_FRAME_AGE_S, pipeline=None,
                 grab_timeout_ms: int = 100, serial: str = "") -> None:
        self.serial = serial
        if pipeline is None:
            try:
                import pyrealsense2 as rs
            except ImportError:
                raise PactError("robot.camera.kind=realsense needs pyrealsense2 (pip install "
                                "pyrealsense2); or use robot.camera.kind=opencv") from None
            found = [d.get_info(rs.camera_info.serial_number)
                     for d in rs.context().query_devices()]
            self.serial = select_realsense_serial(serial, found)
            pipeline = rs.pipeline()
            config = rs.config()
            config.enable_device(self.serial)  # the front camera, not whichever enumerates first
            config.enable_stream(rs.stream.color, capture_width, capture_height, rs.format.rgb8,
                                 fps)
            pipeline.start(config)
        self.pipeline = pipeline
        self.size = (int(out_width), int(out_height))
        self.max_frame_age_s = float(max_frame_age_s)
        # How long one grab waits inside librealsense: bounds only how soon close() is obeyed;
        # read() never waits, and judges a frame by its age (max_frame_age_s).
        self.grab_timeout_ms = int(grab_timeout_ms)
        self.grabber = FrameGrabber(self._grab, name="realsense")

    def _grab(self) -> np.ndarray | None:
        # try_: wait_for_frames raises RuntimeError on a timeout, which is only a late frame. A
        # RuntimeError from try_ (a device gone or reset) propagates to the FrameGrabber, which
        # counts it as this grab's lost frame, logs it once and grabs again.
        ok, frames = self.pipeline.try_wait_for_frames(self.grab_timeout_ms)
        color = frames.get_color_frame() if ok and frames else None
        if not color:
            return None
        # A copy: a view would hold the frame's buffer, keeping it out of librealsense's pool.
        data = np.array(color.get_data(), dtype=np.uint8, copy=True)
        return _to_output(data, *self.size, bgr=False)

    def read(self) -> np.ndarray | None:
        return self.grabber.read(self.max_frame_age_s)

    def close(self) -> None:
        self.grabber.close()  # each grab ends within grab_timeout_ms
        try:
            self.pipeline.stop()
        except RuntimeError:  # already stopped, or the device is gone: nothing left to stop
            pass


class SyntheticCamera:
    """A smooth moving pattern (no two frames generated equal; a "stall" camera's reads may
    repeat one, as a real camera's do), plus an optional injected fault.

    fault: "none" | "black" (all-zero frames) | "frozen" (the same frame over and over) | "stall"
    (no new frame at all: read() returns None once the last frame is older than
    ``max_frame_age_s``, as a camera that stops delivering), from ``fault_after_s`` seconds
    after the first read. "stall" goes through a ``FrameGrabber`` started here, as a real camera
    starts delivering when opened (frames at ``stall_fps`` until the fault, then a grab that
    never returns), so the end-to-end tests exercise the real cameras' frame-age path; the
    others are synchronous.
    """

    def __init__(self, out_width: int, out_height: int, fault: str = "none",
                 fault_after_s: float = 2.0, clock: Callable[[], float] = time.monotonic,
                 max_frame_age_s: float = DEFAULT_MAX_FRAME_AGE_S, stall_fps: float = 60.0
                 ) -> None:
        self.width, self.height = int(out_width), int(out_height)
        self.fault, self.fault_after_s, self.clock = fault, float(fault_after_s), clock
        self.max_frame_age_s = float(max_frame_age_s)
        # 60 fps, twice a real camera's 30: at the bridge's 30 Hz each read then finds a new
        # frame, and one late frame on a loaded test machine stays well within the maximum age.
        self._stall_period_s = 1.0 / float(stall_fps)
        self._start: float | None = None
        self._frozen: np.ndarray | None = None
        self._count = 0
        self._closed = threading.Event()
        self.grabber: FrameGrabber | None = None
        y, x = np.mgrid[0:self.height, 0:self.width]
        self._x, self._y = x / max(self.width - 1, 1), y / max(self.height - 1, 1)
        if fault == "stall":
            # Grabbing from now on, so the first read already finds a frame (read never waits).
            self.grabber = FrameGrabber(self._stall_grab, name="synthetic")

    def _pattern(self, t: float) -> np.ndarray:
        phase = 2.0 * np.pi * (self._x + 0.25 * t)
        red = 128 + 100 * np.sin(phase)
        green = 128 + 100 * np.cos(2.0 * np.pi * (self._y - 0.2 * t))
        blue = np.full_like(red, 60 + (self._count % 7))  # a counter: consecutive frames differ
        return np.stack([red, green, blue], axis=-1).astype(np.uint8)

    def _stall_grab(self) -> np.ndarray | None:
        if self._count:  # the first frame at once, the next ones paced
            self._closed.wait(self._stall_period_s)
        start = self._start  # None until the first read: the fault's clock has not started
        t = 0.0 if start is None else self.clock() - start
        if start is not None and t >= self.fault_after_s:
            self._closed.wait()  # stalled: no frame until close()
            return None
        self._count += 1
        return self._pattern(t)

    def read(self) -> np.ndarray | None:
        now = self.clock()
        if self._start is None:
            self._start = now  # the fault's clock starts at the first read, not at opening
        if self.fault == "stall":
            return self.grabber.read(self.max_frame_age_s)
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
        self._closed.set()  # releases a stalled grab, so the thread ends at once
        if self.grabber is not None:
            self.grabber.close()


def open_camera(cfg, out_width: int, out_height: int):
    """The source ``robot.camera`` names (a CameraSourceConfig or a mapping with its keys)."""
    get = cfg.get if hasattr(cfg, "get") else lambda key: getattr(cfg, key)
    kind = get("kind")
    max_age = get("max_frame_age_s")
    max_age = DEFAULT_MAX_FRAME_AGE_S if max_age is None else float(max_age)
    if kind == "synthetic":
        return SyntheticCamera(out_width, out_height, get("synthetic_fault"),
                               get("synthetic_fault_after_s"), max_frame_age_s=max_age)
    sizes = {"capture_width": get("capture_width"), "capture_height": get("capture_height"),
             "fps": get("fps"), "max_frame_age_s": max_age}
    if kind == "realsense":
        return RealSenseCamera(out_width, out_height, **sizes, serial=str(get("serial") or ""))
    if kind == "opencv":
        return OpenCVCamera(str(get("device")), out_width, out_height, **sizes)
    raise PactError(f"robot.camera.kind={kind!r}: must be opencv, realsense or synthetic")
