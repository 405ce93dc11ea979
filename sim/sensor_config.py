"""Typed configs of the harness's sensors: the FR3 (`sim.robot`) and the front camera
(`sim.scene.Camera`), the `sim.robot` and `sim.camera` sections of `SimConfig`.

Part of sim/config.py's schema, kept in their own module so each file stays short; import them
from `sim.config` as the other sections. The same rules hold: key names are the YAML's, units SI,
every number carries its source beside it, and a default is harness v1's value. The sensing
errors (tau_ext noise and drift, the Cartesian reflex, the camera's pixel noise) are off here and
switched on by conf/sim/v2.yaml; their model is in sim/sensing.py.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from sim.config_loader import ConfigError, _coerce, check, floats, show

RENDERERS = ("auto", "egl", "tiny")
ARM_JOINTS = 7
# libfranka examples_common.cpp setDefaultBehavior: lower collision torque thresholds, N m ...
LIBFRANKA_EXAMPLE_COLLISION_THRESHOLDS = (20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0)
# ... and its Cartesian force / torque thresholds (x, y, z in N; R, P, Y in N m)
LIBFRANKA_EXAMPLE_CARTESIAN_THRESHOLDS = (20.0, 20.0, 20.0, 25.0, 25.0, 25.0)
# franka_ros2 (Franka Robotics, franka_example_controllers default_robot_behavior_utils.hpp):
# the upper (reflex) Cartesian thresholds its controllers set, the vendor's values for a robot in
# contact; the example's 20 N above are both its lower and upper values, for free motion.
FRANKA_ROS2_CARTESIAN_THRESHOLDS = (40.0, 40.0, 40.0, 35.0, 35.0, 35.0)
# ... and the upper (reflex) joint torque thresholds of the same request, N m: with the
# Cartesian ones above, one coherent set from one source (harness v3's reflexes, issue 29)
FRANKA_ROS2_JOINT_THRESHOLDS = (35.0, 35.0, 32.0, 30.0, 29.0, 27.0, 24.0)
FR3_TORQUE_LIMITS = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)  # N m: the FR3's joint torque limits


@dataclass
class RobotConfig:
    """The FR3 (sim.robot.FR3). Vectors are per joint (7,)."""

    # home pose: pad 0.4 m in front of the base, 0.75 m up, already facing +x (rad)
    home_q: list[float] = floats(0.0, -0.625, 0.0, -2.35, 0.0, 3.296, 0.0)
    # reflex thresholds on |tau_ext| (N m): libfranka's example collision thresholds (issue 3).
    # A config key so results can be reported across thresholds.
    reflex_thresholds: list[float] = floats(*LIBFRANKA_EXAMPLE_COLLISION_THRESHOLDS)
    torque_limits: list[float] = floats(*FR3_TORQUE_LIMITS)  # N m, |tau_cmd| is clipped to these
    # Hz, tau_ext low-pass: smooths contact-solver impulses (time constant 16 ms) yet follows the
    # 30 Hz observations; Franka does not publish the cut-off of tau_ext_hat_filtered.
    estimator_cutoff_hz: float = 10.0
    # --- tau_ext errors (sim/sensing.py): zero here, the exact residual of v1.
    # N m, std of white noise per 2 ms tick on the raw residual (the joint torque sensors).
    # v2: 0.2 on j1-4, 0.1 on j5-7, i.e. 0.05 / 0.025 N m after the 10 Hz low-pass. An
    # order-of-magnitude estimate: Franka publishes no noise figure for tau_ext_hat_filtered
    # (users report "clearly observable noise" at rest, libfranka issue 25), and it must stay a
    # small fraction of the 1-2 N m offsets below.
    tau_ext_noise_std: list[float] = floats(*[0.0] * ARM_JOINTS)
    # N m, std over the workspace of the model error in tau_ext, a function of the pose (not of
    # time). v2: 1.0 on j1-4, 0.5 on j5-7. An FR3's tau_ext shows offsets of about 1-2 N m on the
    # big joints with no contact; Franka's maintainers attribute them to joint friction (partly
    # unobservable) and to an inertia model "averaged across many robots" rather than identified
    # per robot (franka_ros issue 404). The Panda's identified friction alone spans 0.55-1.28 N m
    # on j1-4 and 0.30-0.84 N m on j5-7 (Gaz et al., RA-L 4(4) 2019, amplitudes phi_1 of its
    # friction model). A std of 1 N m keeps |error| under 2 N m 95 % of the time; the wrist's 0.5
    # is an estimate from its smaller friction and loads. Zeroed at the reset pose (the lab zeroes
    # tau_ext before a trial): a trial sees how the error changes as the arm moves.
    tau_ext_model_error_std: list[float] = floats(*[0.0] * ARM_JOINTS)
    # rad, correlation length of that model error in joint space: gravity and inertia residuals
    # vary like sines and cosines of the joint angles (period 2 pi), so about 1 rad (estimate).
    tau_ext_model_error_length_rad: float = 1.0
    # N m, stationary std of the bias that drifts in time (what zeroing at the start cannot
    # remove: the joints warm up). v2: 0.3 on j1-4, 0.15 on j5-7, an order-of-magnitude estimate
    # (a fraction of the 1-2 N m pose-dependent offsets above).
    tau_ext_bias_std: list[float] = floats(*[0.0] * ARM_JOINTS)
    # s, the drift's correlation time: thermal drift over minutes (estimate); drift std after
    # t s: bias_std sqrt(1 - exp(-2 t / tau)), 0.3 bias_std at the end of a 14 s trial.
    tau_ext_bias_time_constant_s: float = 300.0
    # N, N m: libfranka's Cartesian reflex beside the joint one: |f_x|, |f_y|, |f_z|, |m_x|, |m_y|,
    # |m_z| limits on the wrench estimated from tau_ext at the pad face (world axes = the base
    # frame's). v2: FRANKA_ROS2_CARTESIAN_THRESHOLDS; null: off (v1). With v2's tau_ext errors
    # the example's 20 N (LIBFRANKA_EXAMPLE_CARTESIAN_THRESHOLDS) tripped on a correct follower in
    # 9-13 of 32 trials (the partner's squeeze and lead alone reach 15-28 N at the pad).
    cartesian_reflex_thresholds: Any = None
    # Every tick's reference and gains pass pact's command guard first (pact/control/
    # command_guard.py: Table I gains, joint range, the FR3's velocity and torque limits), the
    # rule the robot bridge always applies (issue 43). Off in v1-v3 (their results stand as they
    # were measured: v1's backward expert commands faster than the FR3's joint velocity limit);
    # on from harness v4.
    command_guard: Any = False  # true | false (checked below)

    def __post_init__(self) -> None:
        check(self, vectors={"home_q": ARM_JOINTS, "reflex_thresholds": ARM_JOINTS,
                              "torque_limits": ARM_JOINTS, "tau_ext_noise_std": ARM_JOINTS,
                              "tau_ext_bias_std": ARM_JOINTS,
                              "tau_ext_model_error_std": ARM_JOINTS},
              positive=("estimator_cutoff_hz", "tau_ext_bias_time_constant_s",
                        "tau_ext_model_error_length_rad"))
        for name in ("reflex_thresholds", "torque_limits"):
            if not all(v > 0 for v in getattr(self, name)):
                raise ConfigError(f"RobotConfig.{name}",
                                  f"={show(getattr(self, name))}: must be 7 positive numbers")
        for name in ("tau_ext_noise_std", "tau_ext_bias_std", "tau_ext_model_error_std"):
            if not all(v >= 0 for v in getattr(self, name)):
                raise ConfigError(f"RobotConfig.{name}",
                                  f"={show(getattr(self, name))}: must be 7 numbers >= 0")
        if not isinstance(self.command_guard, bool):
            raise ConfigError("RobotConfig.command_guard",
                              f"={self.command_guard!r}: must be true or false")
        if self.cartesian_reflex_thresholds is not None:
            key = "RobotConfig.cartesian_reflex_thresholds"
            limits = _coerce(self.cartesian_reflex_thresholds, list[float], key)
            if len(limits) != 6 or not all(v > 0 for v in limits):
                raise ConfigError(key, f"={show(limits)}: must be 6 positive numbers or null")
            self.cartesian_reflex_thresholds = limits


@dataclass
class CameraConfig:
    """Front RGB camera (paper: RealSense D435 at the front, 640x480, resized to 224x224 for the
    model). Small presets lower width/height. Placed front-right, above the workbench, looking at
    the box so robot, box, palm and all four directions are in view."""

    width: int = 640  # px, >= 8
    height: int = 480  # px, >= 8
    eye: list[float] = floats(1.15, -0.80, 1.05)  # m, world
    target: list[float] = floats(0.50, 0.05, 0.60)  # m, world
    up: list[float] = floats(0.0, 0.0, 1.0)
    fov_deg: float = 50.0  # vertical field of view, degrees
    near: float = 0.05  # m, clipping planes
    far: float = 5.0
    renderer: str = "auto"  # auto: EGL plugin when it loads, else the tiny renderer | egl | tiny
    # DN (digital numbers, 0-255), std of per-pixel, per-channel temporal noise, drawn afresh
    # every frame (sim/sensing.py); 0: off, v1's exact renders. v2: 2.0, an order-of-magnitude
    # estimate, not a measurement of a D435: a consumer CMOS colour stream in indoor light shows
    # temporal noise of a few DN at mid-grey (shot noise of a small pixel's few thousand
    # electrons is 1-2 % of the signal, 2-3 DN at 128 DN, lowered by the camera's own denoising
    # and downscale to 640x480). Applied per delivered pixel whatever the render size: a small
    # preset's coarse frame keeps the full per-pixel noise (a real downscale would average it).
    noise_std: float = 0.0

    def __post_init__(self) -> None:
        check(self, vectors={"eye": 3, "target": 3, "up": 3}, positive=("fov_deg", "near", "far"),
              non_negative=("noise_std",))
        for name in ("width", "height"):
            if getattr(self, name) < 8:
                raise ConfigError(f"CameraConfig.{name}", f"={getattr(self, name)}: must be >= 8")
        if self.renderer not in RENDERERS:
            raise ConfigError("CameraConfig.renderer",
                              f"={self.renderer!r}: expected one of {RENDERERS}")
