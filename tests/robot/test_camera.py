"""Camera sources on a lost, late or repeated frame: read() never waits and never raises; it
returns the newest frame if it is at most max_frame_age_s old, else None (the runtime counts None
as a missing_image fault). No hardware needed."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from waiting import WAIT_S, wait_until

from pact.common.errors import PactError
from pact.robot.camera import FrameGrabber, OpenCVCamera, RealSenseCamera, SyntheticCamera

MAX_AGE_S = 0.05
MARGIN_S = 0.15  # thread scheduling on a loaded CI machine
INSTANT_S = 0.005  # one read: it runs between two 2 ms ticks of the 500 Hz loop


def _frame(value: int, shape=(4, 6, 3)) -> np.ndarray:
    return np.full(shape, value, np.uint8)


def _timed(read):
    start = time.monotonic()
    result = read()
    return result, time.monotonic() - start


def _first_frame(read) -> np.ndarray:
    """Polls (read never waits) until read gives a frame; the test fails if none comes."""
    frames = []

    def got() -> bool:
        frame = read()
        if frame is not None:
            frames.append(frame)
        return bool(frames)

    wait_until(got, WAIT_S, "a first frame from the camera's grab thread", interval_s=0.001)
    return frames[0]


def test_stuck_grab_reads_none_once_the_frame_is_older_than_max_age():
    release = threading.Event()
    first = threading.Event()

    def grab():
        if not first.is_set():
            first.set()
            return _frame(1)
        release.wait()  # a device that stops answering: the grab never returns
        return None

    opened = time.monotonic()
    grabber = FrameGrabber(grab)
    try:
        frame = _first_frame(lambda: grabber.read(MAX_AGE_S))
        seen = time.monotonic()
        assert frame is not None and frame[0, 0, 0] == 1
        assert grabber.read(MAX_AGE_S) is frame  # read again within the age: the same frame
        took = []

        def aged_out() -> bool:  # the same frame until it is MAX_AGE_S old, then None
            result, duration = _timed(lambda: grabber.read(MAX_AGE_S))
            took.append(duration)
            assert result is None or result is frame
            return result is None

        wait_until(aged_out, WAIT_S, "the stuck grab's frame to age out", interval_s=0.001)
        gone = time.monotonic()
        assert gone - opened >= MAX_AGE_S  # not before the frame was MAX_AGE_S old
        assert gone - seen < MAX_AGE_S + MARGIN_S  # and as soon as it was
        assert max(took) < INSTANT_S  # no read waited for a frame
        assert grabber.read(60.0) is frame  # still kept: only too old for MAX_AGE_S
        start = time.monotonic()
        stopped = grabber.close(join_timeout_s=0.1)  # the grab is still stuck: a bounded wait
        assert not stopped and time.monotonic() - start < 0.1 + MARGIN_S
        result, duration = _timed(lambda: grabber.read(60.0))
        assert result is None and duration < INSTANT_S  # closed: None at once, however young
    finally:
        release.set()


def test_read_never_blocks_on_a_grab_that_blocks_for_ever():
    release = threading.Event()
    with_frame = threading.Event()

    def stuck():
        release.wait()
        return None

    def one_then_stuck():
        if not with_frame.is_set():
            with_frame.set()
            return _frame(3)
        return stuck()

    never = FrameGrabber(stuck, name="never")
    once = FrameGrabber(one_then_stuck, name="once")
    try:
        start = time.monotonic()
        results = [never.read(MAX_AGE_S) for _ in range(100)]  # no frame ever: None, no wait
        assert time.monotonic() - start < 0.05  # 100 reads, in all
        assert all(r is None for r in results)
        assert _first_frame(lambda: once.read(60.0)) is not None
        start = time.monotonic()
        results = [once.read(60.0) for _ in range(100)]  # a kept frame, while the grab is stuck
        assert time.monotonic() - start < 0.05
        assert all(r is not None and r[0, 0, 0] == 3 for r in results)
    finally:
        release.set()
        never.close()
        once.close()


def test_failed_grabs_are_lost_frames_and_a_good_frame_after_them_is_delivered():
    script = [None, RuntimeError("frame didn't arrive"), None, _frame(7)]

    def grab():
        if script:
            item = script.pop(0)
            if isinstance(item, Exception):
                raise item
            return item
        time.sleep(0.01)
        return None

    grabber = FrameGrabber(grab, retry_s=0.001)
    frame = _first_frame(lambda: grabber.read(1.0))
    assert frame is not None and frame[0, 0, 0] == 7  # delivered after the failures
    assert grabber.failures >= 3 and isinstance(grabber.last_error, RuntimeError)
    assert grabber.running and grabber.frames == 1
    assert grabber.read(1.0) is frame  # nothing newer: the same frame again, not a fault
    time.sleep(MAX_AGE_S + 0.01)
    assert grabber.read(MAX_AGE_S) is None  # no new frame since: it has aged out
    assert grabber.close()


class _FakeColor:
    def __init__(self, image: np.ndarray | None) -> None:
        self.image = image

    def __bool__(self) -> bool:
        return self.image is not None

    def get_data(self) -> np.ndarray:
        return self.image


class _FakeFrames:
    def __init__(self, image: np.ndarray | None) -> None:
        self.image = image

    def get_color_frame(self) -> _FakeColor:
        return _FakeColor(self.image)


class _FakePipeline:
    """pyrealsense2.pipeline's try_wait_for_frames / stop, answering from a script."""

    def __init__(self, script: list) -> None:
        self.script, self.stopped = script, False
        self.lock = threading.Lock()

    def try_wait_for_frames(self, timeout_ms: int):
        with self.lock:
            item = self.script.pop(0) if self.script else None
        if item is None:  # a timeout: no frame set, no exception
            time.sleep(timeout_ms / 1000.0)
            return False, None
        if isinstance(item, Exception):
            raise item
        return True, _FakeFrames(item)

    def stop(self) -> None:
        self.stopped = True


def test_realsense_timeouts_are_none_at_once_then_a_frame_is_rgb_at_the_output_size():
    rgb = np.zeros((480, 640, 3), np.uint8)
    rgb[..., 0] = 200  # red in rgb8: must stay in channel 0 (no BGR swap)
    pipeline = _FakePipeline([None, RuntimeError("Frame didn't arrive within 20")])
    camera = RealSenseCamera(128, 96, pipeline=pipeline, max_frame_age_s=MAX_AGE_S,
                             grab_timeout_ms=20)
    try:
        frame, took = _timed(camera.read)
        assert frame is None and took < INSTANT_S  # no frame yet: None, not a wait

        def failed() -> bool:
            assert camera.read() is None  # the timeout, then the RuntimeError: no frame
            return camera.grabber.last_error is not None

        wait_until(failed, WAIT_S, "the scripted RuntimeError to reach the grabber",
                   interval_s=0.001)
        assert isinstance(camera.grabber.last_error, RuntimeError)
        with pipeline.lock:
            pipeline.script = [rgb]  # the camera comes back, for one frame
        frame = _first_frame(camera.read)
        assert frame is not None and frame.shape == (96, 128, 3) and frame.dtype == np.uint8
        assert frame[0, 0, 0] == 200 and frame[0, 0, 2] == 0
        assert camera.grabber.running  # the RuntimeError did not end the thread
        time.sleep(MAX_AGE_S + 0.01)  # timeouts again since: the frame ages out
        frame, took = _timed(camera.read)
        assert frame is None and took < INSTANT_S
    finally:
        camera.close()
    assert pipeline.stopped and not camera.grabber.running


def test_realsense_frame_set_without_colour_is_none():
    pipeline = _FakePipeline([])
    pipeline.try_wait_for_frames = lambda timeout_ms: (time.sleep(0.005), (True,
                                                       _FakeFrames(None)))[1]
    camera = RealSenseCamera(64, 48, pipeline=pipeline, max_frame_age_s=MAX_AGE_S)
    try:
        wait_until(lambda: camera.grabber.failures >= 3, WAIT_S,
                   "three frame sets without colour to count as failures")
        assert camera.read() is None and camera.grabber.frames == 0
    finally:
        camera.close()


def test_opencv_file_reads_at_the_trained_size_then_none_once_the_last_frame_aged(tmp_path):
    import cv2

    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (640, 480))
    for i in range(5):
        writer.write(np.full((480, 640, 3), 40 * i + 20, np.uint8))
    writer.release()
    max_age_s = 0.1
    camera = OpenCVCamera(str(path), 128, 96, max_frame_age_s=max_age_s)
    try:
        frame = _first_frame(camera.read)
        assert frame is not None
        frames, last_new = [frame], time.monotonic()

        def aged_out() -> bool:  # until the file has ended and its last frame aged
            nonlocal last_new
            if (frame := camera.read()) is None:
                return True
            if frame is not frames[-1]:
                frames.append(frame)
                last_new = time.monotonic()
            assert time.monotonic() - last_new < max_age_s + MARGIN_S
            return False

        wait_until(aged_out, WAIT_S, "the file's last frame to age out", interval_s=0.005)
        assert len(frames) >= 2  # replayed at the file's 30 fps, not in one burst
        assert all(f.shape == (96, 128, 3) and f.dtype == np.uint8 for f in frames)
        assert camera.grabber.failures > 0  # the file has ended: every grab now fails
        frame, took = _timed(camera.read)
        assert frame is None and took < INSTANT_S
    finally:
        camera.close()


def test_synthetic_stall_gives_frames_then_none_after_fault_after_s():
    fault_after_s = 0.5
    camera = SyntheticCamera(64, 48, "stall", fault_after_s, max_frame_age_s=MAX_AGE_S)
    try:
        wait_until(lambda: camera.grabber.frames, WAIT_S,  # grabbing since opened, as a camera
                   "the stall camera's first frame")
        start = time.monotonic()  # the fault's clock starts at the first read
        frames = []

        def moving() -> bool:  # frames (60 fps) until they have moved on, before the fault
            if (frame := camera.read()) is not None:  # (a starved grab thread may age one out)
                frames.append(frame)
            return len(frames) >= 3 and not np.array_equal(frames[0], frames[-1])

        wait_until(moving, fault_after_s, "moving frames from the stall camera before its fault")
        assert all(f.shape == (48, 64, 3) for f in frames)
        wait_until(lambda: time.monotonic() - start > fault_after_s and camera.read() is None,
                   WAIT_S, "the stalled camera's last frame to age out", interval_s=0.001)
        gone = time.monotonic() - start
        assert gone < fault_after_s + MAX_AGE_S + MARGIN_S  # as soon as it was MAX_AGE_S old
        for _ in range(3):  # stalled since fault_after_s: the last frame is older than MAX_AGE_S
            frame, took = _timed(camera.read)
            assert frame is None and took < INSTANT_S
    finally:
        start = time.monotonic()
        camera.close()
    assert time.monotonic() - start < 0.1 and not camera.grabber.running


@pytest.mark.parametrize("fault", ["none", "black", "frozen"])
def test_synthetic_synchronous_faults_read_at_once(fault):
    camera = SyntheticCamera(64, 48, fault, 10.0)
    frames = [camera.read() for _ in range(5)]
    camera.close()
    assert camera.grabber is None  # no thread for the synchronous faults
    assert all(not np.array_equal(a, b) for a, b in zip(frames, frames[1:]))


def test_open_camera_passes_the_max_frame_age():
    from pact.robot.camera import open_camera
    from pact.robot.config import CameraSourceConfig, RobotBridgeConfig

    camera = open_camera(CameraSourceConfig(kind="synthetic", synthetic_fault="stall",
                                            max_frame_age_s=0.02), 32, 24)
    assert camera.max_frame_age_s == 0.02
    camera.close()
    mapping = {"kind": "synthetic", "synthetic_fault": "none", "synthetic_fault_after_s": 1.0}
    camera = open_camera(mapping, 32, 24)  # a mapping without the key: the documented default
    assert camera.max_frame_age_s == CameraSourceConfig.max_frame_age_s == 0.1
    camera.close()
    with pytest.raises(ValueError, match=r"robot\.camera\.max_frame_age_s: =0: must be > 0"):
        RobotBridgeConfig(camera=CameraSourceConfig(max_frame_age_s=0))
    RobotBridgeConfig(camera=CameraSourceConfig(synthetic_fault="stall"))


def test_the_realsense_is_opened_by_serial_and_a_wrong_one_names_those_found():
    from pact.robot.camera import select_realsense_serial

    assert select_realsense_serial("123", ["456", "123"]) == "123"
    assert select_realsense_serial("", ["456"]) == "456"
    with pytest.raises(PactError, match=r"robot.camera.serial='999'.*found: 456, 123"):
        select_realsense_serial("999", ["456", "123"])
    with pytest.raises(PactError, match=r"2 RealSense devices.*found: 456, 123"):
        select_realsense_serial("", ["456", "123"])
    with pytest.raises(PactError, match=r"0 RealSense devices.*found: none"):
        select_realsense_serial("", [])
