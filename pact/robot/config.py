"""The ``robot`` section of the config tree: how ``pact.deploy`` connects to and guards an FR3.

Every default is a documented field here (conf/config.yaml has no group file for it); override
on the command line, e.g. ``python -m pact.deploy robot.host=172.16.0.2 policy=<dir>``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from sim.sensor_config import (
    FRANKA_ROS2_CARTESIAN_THRESHOLDS,
    LIBFRANKA_EXAMPLE_COLLISION_THRESHOLDS,
)

CAMERA_KINDS = ("opencv", "realsense", "synthetic")
SYNTHETIC_FAULTS = ("none", "black", "frozen", "stall")


@dataclass
class CameraSourceConfig:
    """Where the bridge's RGB frames come from.

    kind: opencv | realsense (pyrealsense2, the paper's D435) | synthetic (a moving test
        pattern, for tests and dry runs without a camera).
    device: for opencv, a capture index such as 0, or a video file / URL.
    capture_width: px asked of the camera (the paper's 640); capture_height: px (480). The frames
        are then resized to ``sim.camera.width x height``, the size the policy was trained on
        (the harness renders at that size), so the policy's own preprocessing runs unchanged.
    fps: frames per second asked of the camera (the paper's 30).
    serial: for realsense, the serial number of the front camera to open ("" with exactly one
        connected: that one); a serial not connected is refused, naming the serials found.
    max_frame_age_s: the oldest a frame may be (since it was grabbed) for a read to return it; a
        read never waits (it runs between two 2 ms ticks of the 500 Hz loop): it returns the
        newest frame at once, or None if that is older than this (none yet, or a camera stalled,
        dead or unplugged), which is a ``missing_image`` fault (the low profile), never a hang
        or an abort. 0.1 s: about three frame periods at 30 fps (33 ms), so a late or dropped
        frame is tolerated, yet below the paper's 133 ms inference period, so a stopped camera
        is a fault before the next inference. A frame read twice (the loop reading faster than
        the camera delivers) is no fault: the frozen check needs ``frozen_image_steps``
        identical frames in a row.
    synthetic_fault: none | black | frozen | stall: the synthetic camera turns black, freezes or
        stops delivering frames (each read then None once the last is max_frame_age_s old) ...
    synthetic_fault_after_s: ... this many seconds after its first frame (tests the fail-safe).
    """

    kind: str = "opencv"
    device: str = "0"
    capture_width: int = 640
    capture_height: int = 480
    fps: int = 30
    serial: str = ""
    max_frame_age_s: float = 0.1
    synthetic_fault: str = "none"
    synthetic_fault_after_s: float = 2.0


@dataclass
class RobotBridgeConfig:
    """The FR3 connection and the bridge's guards (pact/robot).

    host: the FCI address of the robot (or of a franky-sim server).
    realtime: enforce (a real-time kernel, as libfranka requires on a real FR3) | ignore (a
        stock kernel or franky-sim; libfranka then does not demand real-time scheduling).
    dry_run: read the robot's state, the camera and the policy, compute every command, record it,
        but start no motion: the robot is never commanded (``python -m pact.deploy --dry-run``).
    duration_s: the trial length in s (the harness's 420 steps = 14 s); a stop signal ends it early.
    direction: a label recorded with the episode (the partner's intended direction, if known).
    start_tolerance_rad: refuse to start unless every joint is this close to the policy's start
        pose (``sim.robot.home_q``, where every demonstration began).
    bias_window_s: tau_ext_hat_filtered is averaged this long at rest before the trial and that
        mean subtracted, as the harness zeroes tau_ext at the reset pose (franky-sim reads about
        -9 / +22 N m on joints 2 / 4 at rest; a real FR3 with a payload shows offsets too).
        A bias above half the joint's reflex threshold (``torque_thresholds``) is refused: a
        wrong payload or a person touching the arm during zeroing, and a bias that large would
        leave the trial less than half the threshold's margin before a reflex.
    recover: acknowledge an error the robot reports at connection (a reflex left from before)
        and recover from it; false (the default): refuse, or ask at the terminal, so no error is
        cleared without an operator having seen it.
    torque_thresholds: the joint reflex (libfranka ``set_collision_behavior``, N m): the harness's
        thresholds, so a trial on the robot stops where a trial in the harness does.
    force_thresholds: the Cartesian reflex (N, N m): harness v2's (franka_ros2's) values.
    gains_time_constant_s: franky's exponential smoothing of gain updates; the runtime's slew
        limiter already smooths alpha, so this only removes the 2 ms steps (4 ms).
    inference_timeout_s: a policy answer later than this is a fault (the low profile); the
        default is the paper's 133 ms inference period.
    policy_extra_latency_s: a rehearsal setting: the policy worker waits this long before each
        answer, so a run against franky-sim shows the watchdog and a slow policy's effect on
        the 500 Hz reference (0: off; never set on a robot with a person beside it).
    frozen_image_steps: identical consecutive camera frames that count as a frozen camera (a real
        sensor never repeats a frame bit for bit; a frame read twice because the loop outran the
        camera is one repeat, far below this count; the harness leaves this check off).
    watchdog_s: the robot side's own fail-safe (issue 43): every motion the bridge starts
        carries a franky reaction, evaluated in franky's C++ control thread without Python, that
        swaps in a constant-target joint impedance motion at the low profile once the motion has
        run this long; the bridge re-arms it (starts a fresh tracking motion at the same gains
        and reference) every 30 Hz step. So if the Python side stops refreshing for longer
        (a hang, a blocked read, a pause), the arm drops to the low profile and holds, and the
        bridge ends the trial (``watchdog``) when it wakes. 0.1 s: three observation steps,
        twice the re-arm period past it, far above the loop's tick jitter; 0: off.
    rehearsal_stall_at_s: a rehearsal setting: this many s into the trial (0: off) the bridge's
        loop sleeps ``rehearsal_stall_s`` once, so a run against franky-sim shows the watchdog;
        never on a robot with a person beside it.
    rehearsal_stall_s: how long that stall lasts (s).
    rehearsal_watchdog_probe: a rehearsal setting: the watchdog's hold motion reports (through
        a Python callback, which a real hold must not need) the robot time it first ran, so a
        rehearsal measures the watchdog's latency.
    release_s: on a stop, the bridge holds the last target and slews to the low profile for this
        long before it ends the motion.
    end_hold_s: then it holds the box at the low profile until the person has let go (every
        joint's |tau_ext| below ``letgo_torque_nm`` for ``letgo_s``) or this long has passed, and
        only then stops: no stiff stop under a squeeze (issue 43).
    letgo_torque_nm: |tau_ext| (bias removed) below this on every joint is "let go": above
        the estimate's offsets at rest (1-2 N m on the big joints, franka_ros issue 404), below
        the squeeze's 3-6 N m on joints 2 and 4.
    letgo_s: how long it must stay below (0.3 s: longer than a grip's readjustment).
    clock_timeout_s: the robot's clock must advance within this wall time, else the bridge stops.
    camera_lost_s: no camera frame for this long (robot time) ends the trial (failure cause
        camera); a single missing frame only sends the gains low (the runtime's missing_image).
    load_mass_kg: the payload's mass set with libfranka's ``set_load`` at connection: the pad
        on the flange (the harness's pad, sim/assets/fr3.urdf: 0.10 kg), so tau_ext does not
        carry its weight as contact; weigh your own. The box is not in it: the person carries
        part of it and the harness feels it through contact, as the policy did.
    load_com_m: the payload's centre of mass from the flange (m): 10 mm out.
    load_inertia: its inertia (kg m^2, column-major 3 x 3): diag(8.7e-5, 8.7e-5, 1.7e-4).
    record_dir: where the episode file and the timing report go (``${paths.runs_dir}/deploy``).
    ne_t_ee: the nominal-end-effector-to-end-effector frame (``set_ee``, 16 values,
        column-major): identity, the pad face at the flange frame the harness uses.
    camera: the image source (CameraSourceConfig).
    """

    host: str = "172.16.0.2"
    realtime: str = "enforce"
    dry_run: bool = False
    duration_s: float = 14.0
    direction: str = "unknown"
    start_tolerance_rad: float = 0.05
    bias_window_s: float = 0.5
    recover: bool = False
    torque_thresholds: list[float] = field(
        default_factory=lambda: list(LIBFRANKA_EXAMPLE_COLLISION_THRESHOLDS))
    force_thresholds: list[float] = field(
        default_factory=lambda: list(FRANKA_ROS2_CARTESIAN_THRESHOLDS))
    gains_time_constant_s: float = 0.004
    inference_timeout_s: float = 0.133
    policy_extra_latency_s: float = 0.0
    frozen_image_steps: int = 10
    watchdog_s: float = 0.1
    rehearsal_stall_at_s: float = 0.0
    rehearsal_stall_s: float = 0.0
    rehearsal_watchdog_probe: bool = False
    release_s: float = 1.0
    end_hold_s: float = 5.0
    letgo_torque_nm: float = 2.0
    letgo_s: float = 0.3
    clock_timeout_s: float = 0.1
    camera_lost_s: float = 1.0
    load_mass_kg: float = 0.101
    load_com_m: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.01])
    load_inertia: list[float] = field(default_factory=lambda: [
        8.6667e-05, 0.0, 0.0, 0.0, 8.6667e-05, 0.0, 0.0, 0.0, 1.6667e-04])
    ne_t_ee: list[float] = field(default_factory=lambda: [
        1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    record_dir: str = "${paths.runs_dir}/deploy"
    camera: CameraSourceConfig = field(default_factory=CameraSourceConfig)

    def __post_init__(self) -> None:
        def fail(key: str, message: str) -> None:
            raise ValueError(f"robot.{key}: {message}")

        if self.realtime not in ("enforce", "ignore"):
            fail("realtime", f"={self.realtime!r}: must be enforce or ignore")
        if len(self.torque_thresholds) != 7 or min(self.torque_thresholds) <= 0:
            fail("torque_thresholds", f"={self.torque_thresholds}: must be 7 positive numbers")
        if len(self.force_thresholds) != 6 or min(self.force_thresholds) <= 0:
            fail("force_thresholds", f"={self.force_thresholds}: must be 6 positive numbers")
        for key in ("duration_s", "start_tolerance_rad", "bias_window_s",
                    "gains_time_constant_s", "inference_timeout_s", "release_s",
                    "end_hold_s", "letgo_torque_nm", "letgo_s",
                    "clock_timeout_s", "camera_lost_s"):
            if not getattr(self, key) > 0:
                fail(key, f"={getattr(self, key)}: must be > 0")
        for key in ("watchdog_s", "rehearsal_stall_at_s", "rehearsal_stall_s"):
            if not getattr(self, key) >= 0:
                fail(key, f"={getattr(self, key)}: must be >= 0")
        if not self.policy_extra_latency_s >= 0:
            fail("policy_extra_latency_s", f"={self.policy_extra_latency_s}: must be >= 0")
        if not self.load_mass_kg >= 0 or len(self.load_com_m) != 3 or len(
                self.load_inertia) != 9 or len(self.ne_t_ee) != 16:
            fail("load_mass_kg", f"={self.load_mass_kg}, load_com_m={self.load_com_m}, "
                 f"load_inertia={self.load_inertia}, ne_t_ee={self.ne_t_ee}: need a mass >= 0, "
                 "3, 9 and 16 numbers")
        if self.camera.kind not in CAMERA_KINDS:
            fail("camera.kind", f"={self.camera.kind!r}: must be one of {CAMERA_KINDS}")
        if not self.camera.max_frame_age_s > 0:
            fail("camera.max_frame_age_s", f"={self.camera.max_frame_age_s}: must be > 0")
        if self.camera.synthetic_fault not in SYNTHETIC_FAULTS:
            fail("camera.synthetic_fault",
                 f"={self.camera.synthetic_fault!r}: must be one of {SYNTHETIC_FAULTS}")


def fr3_joint_limits() -> tuple[list[float], list[float]]:
    """(lower, upper) rad of the 7 arm joints, read from the harness's FR3 URDF (sim/assets),
    which takes them from franka_description's joint_limits.yaml: one source for both."""
    import xml.etree.ElementTree as ElementTree
    from pathlib import Path

    import sim

    urdf = Path(sim.__file__).resolve().parent / "assets" / "fr3.urdf"
    lower, upper = [], []
    for joint in ElementTree.parse(urdf).getroot().iter("joint"):
        limit = joint.find("limit")
        if joint.get("type") == "revolute" and limit is not None:
            lower.append(float(limit.get("lower")))
            upper.append(float(limit.get("upper")))
    if len(lower) != 7:
        raise ValueError(f"{urdf}: expected 7 revolute arm joints, found {len(lower)}")
    return lower, upper
