"""Typed configs of the simulator (`sim`) and the simulated partner (`human`): the only defaults.

`SimConfig` mirrors the `sim` section (conf/sim/default.yaml), `HumanConfig` the `human` one
(conf/human/<model>.yaml); key names are the YAML's, units SI. Every number carries its reason
beside it; they were fixed before any learned policy was evaluated (issue 3). The YAML files keep
only what differs from these defaults; pact registers both classes in Hydra's schema.

    cfg = as_sim_config({"camera": {"width": 128}})   # a mapping (plain dict, DictConfig) or not
    cfg.camera.width, cfg.task.schedule.lift_end_s

An unknown key (`sim.camera.widht: unknown key`), a wrong type (`sim.camera.width='wide': must be
an integer`) or a bad value (`sim.task.lift_height=-1: must be > 0`) raises `ConfigError` (a
ValueError) naming the full dotted key; a missing key takes its default. Value checks live in
`__post_init__`, so a dataclass built in Python is checked the same way. No Hydra needed here.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from sim.config_loader import ConfigError, check, floats, from_mapping, show

# the sensors' sections (and their constants) live in sim/sensor_config.py; importable from here
from sim.sensor_config import (  # noqa: F401
    ARM_JOINTS,
    FR3_TORQUE_LIMITS,
    FRANKA_ROS2_CARTESIAN_THRESHOLDS,
    FRANKA_ROS2_JOINT_THRESHOLDS,
    LIBFRANKA_EXAMPLE_CARTESIAN_THRESHOLDS,
    LIBFRANKA_EXAMPLE_COLLISION_THRESHOLDS,
    RENDERERS,
    CameraConfig,
    RobotConfig,
)


def as_sim_config(x: Any) -> SimConfig:
    """A `SimConfig` from itself or from a mapping of the `sim` section (defaults fill gaps)."""
    return from_mapping(SimConfig, x, "sim")


def as_human_config(x: Any) -> HumanConfig:
    """A `HumanConfig` from itself or from a mapping of the `human` section."""
    return from_mapping(HumanConfig, x, "human")


# ----------------------------------------------------------------------------------- sim


@dataclass
class DeskConfig:
    """The workbench: a slab whose top is `SimConfig.desk_height` above the robot base."""

    size: list[float] = floats(1.00, 1.40, 0.05)  # m: x, y, thickness; from x_near, centred y=0
    # With the pad facing +x, the FR3's wrist (link 6) hangs up to 0.19 m below and >= 0.03 m
    # behind the pad centre. So the box sits at the bench's near edge, overhanging it by 1.5 cm,
    # and the wrist passes beside the edge until the lift raises it above the bench top.
    x_near: float = 0.565  # m: the bench's near edge
    lateral_friction: float = 0.4  # sponge on a laminate bench top

    def __post_init__(self) -> None:
        check(self, vectors={"size": 3}, positive=("lateral_friction",))


@dataclass
class BoxConfig:
    """A light slab of layered sponge (paper: "multiple layers of black, spongy material"), held
    only by friction between pad and palm. Its depth L along the squeeze axis matters most: the
    two lateral forces on its faces form a couple F L that the contact patches must hold by
    shifting their pressure; beyond about N (a_pad + a_hand) / L the box yaws out of the grip
    (measured here: with a 0.20 m deep box a 10 N squeeze held only 5 N sideways, the issue's
    probe saw the same). A 0.10 m slab with the 0.10 m pad and a 0.12 m palm holds about its
    squeeze in lateral load at 10 N (10.5 N), 17 N at a 20 N squeeze, 23 N at 40 N
    (tests/sim/test_sim_grip.py measures it).

    Friction: Bullet multiplies the two bodies' coefficients; the box carries 1.0 so each pair's
    coefficient is the other body's value (pad 1.0, palm 1.2, desk 0.4). Sponge compliance is
    Bullet soft contact (per contact point; a face contact has ~4 points): a palm-sized patch of
    soft foam (E ~ 30-60 kPa, 0.01 m^2, 0.10 m thick) is 3-6 kN/m; 4 points x 1000 N/m = 4 kN/m
    lets a 10 N squeeze sink ~2.5 mm, so a pad tilted by a few degrees on soft wrist gains still
    touches over a patch rather than along one edge.
    """

    size: list[float] = floats(0.10, 0.20, 0.15)  # m: x (squeeze axis), y, z
    mass: float = 0.10  # kg: 3 litres of ~30 kg/m^3 foam
    position_xy: list[float] = floats(0.60, 0.0)  # m: centre on the desk; pad meets -x face at 0.55
    position_jitter: float = 0.01  # m, uniform in x and y per trial: nobody puts it back exactly
    lateral_friction: float = 1.0  # 1.0: each pair's coefficient is the other body's
    spinning_friction: float = 0.0  # Bullet multiplies these too; pad / palm / desk carry none
    rolling_friction: float = 0.0
    contact_stiffness: float = 1000.0  # N/m per contact point
    contact_damping: float = 40.0  # N s/m per point: well damped for the 0.10 kg box

    def __post_init__(self) -> None:
        check(self, vectors={"size": 3, "position_xy": 2}, non_negative=("position_jitter",),
               positive=("mass", "lateral_friction", "contact_stiffness", "contact_damping"))


@dataclass
class PadConfig:
    """The robot's pad face (sim/assets/fr3.urdf: foam on plastic)."""

    lateral_friction: float = 1.0  # foam-faced pad on sponge (foam on foam: 0.8-1.2)

    def __post_init__(self) -> None:
        check(self, positive=("lateral_friction",))


@dataclass
class ScheduleConfig:
    """The fixed script both partners know (s from the trial start); the partner adds its own
    delays and durations (sim.human)."""

    approach_end_s: float = 3.0  # robot pad pressing the box side
    squeeze_start_s: float = 3.0  # partner closes in and presses (plus its own delay)
    lift_start_s: float = 4.0
    lift_end_s: float = 5.5  # robot's lift; the partner lifts with its own delay / duration

    def __post_init__(self) -> None:
        check(self, positive=("approach_end_s", "squeeze_start_s", "lift_start_s", "lift_end_s"))
        if not self.squeeze_start_s < self.lift_start_s < self.lift_end_s:
            raise ConfigError("ScheduleConfig", f"={dataclasses.asdict(self)}: need "
                              "squeeze_start_s < lift_start_s < lift_end_s")


SCORINGS = ("first_reach", "at_end")
UNINTENDED_MOTION = ("early_stop", "excursion", "after_reach")
TRIAL_ENDS = ("fixed", "plan_end_and_hold")


@dataclass
class TaskConfig:
    """Outcome rules of the transport (sim.task explains each failure reason)."""

    lift_height: float = 0.15  # m, the "specified height" of the joint lift
    success_distance: float = 0.20  # m (paper)
    success_distance_forward: float = 0.15  # m (paper: less room toward the robot)
    wrong_direction_lateral: float = 0.10  # m sideways of the instructed line (half success)
    wrong_direction_opposite: float = 0.05  # m against the instructed direction
    drop_fraction: float = 0.5  # drop: box centre fell > this x lift height below lifted
    transport_onset_distance: float = 0.03  # m along the direction: DETERMINATION -> TRANSPORT
    # true (v2): a drop whose palm-box contact was lost before the pad-box one is
    # `partner_released` (sim/task.py); false (v1): every fall is `drop`
    attribute_drops: Any = False
    # --- harness v3 (issue 29; each off at its default, sim/task.py explains the rules)
    # When success is judged. "first_reach" (v1, v2): the box once at the success distance and
    # no failure after. "at_end" (v3): where the box is when the trial ends (paper: "the object
    # reached the prespecified displacement"; its rightward failures reached and came back).
    scoring: str = "first_reach"
    # What ends a trial for unintended motion. "early_stop" (v1, v2): 10 cm sideways or 5 cm
    # against the direction. "excursion" (v3): only a clear excursion, the box at another
    # direction's success distance (paper: "movement in an unintended direction"); otherwise
    # the partner's physics and the robot's reflexes decide a conflict, judged at the end.
    unintended_motion: str = "early_stop"
    # --- harness v4 (issue 41), read under unintended_motion: after_reach (sim/task.py)
    # m: after the box first reached the success distance, a displacement from the furthest point
    # it reached that is not along the instructed direction (back along the line, or sideways off
    # it) larger than this is `unintended_motion` (paper: its rightward failures "transitioned
    # into backward motion after rightward transport"; it states no distance). 3 cm is the
    # partner's own hold tolerance (human.hand.hold_tolerance): the displacement a person holding
    # a box at its place notices and pushes back against.
    unintended_motion_m: float = 0.03
    # m: the same rule read at these thresholds as well, from the same trials (the outcome's
    # details.outcome_by_unintended_m), the claim's sensitivity columns (issue 41: 5 and 10 cm)
    unintended_motion_sensitivity_m: list[float] = floats(0.05, 0.10)
    # What ends the recording. "fixed" (v1, v2): SimConfig.episode_steps (14 s).
    # "plan_end_and_hold" (v3): the partner's plan end plus `hold_window_s`, with
    # SimConfig.episode_steps the backstop (paper: "no time limit was imposed"; a trial ended
    # once the box had been placed).
    trial_end: str = "fixed"
    # s the partner holds the box at its target after its plan, before the trial ends (v3). The
    # paper's recordings were 14 s with the lead starting at 6.5-8.5 s and lasting 2-4 s, so its
    # demonstrations held 1.5-5.5 s after the transport; 3 s is that range's middle, and long
    # enough for the paper's terminal misread (a return started after the transport) to show.
    hold_window_s: float = 3.0
    schedule: ScheduleConfig = field(default_factory=ScheduleConfig)

    def __post_init__(self) -> None:
        check(self, positive=("lift_height", "success_distance", "success_distance_forward",
                              "wrong_direction_lateral", "wrong_direction_opposite",
                              "drop_fraction", "transport_onset_distance", "hold_window_s",
                              "unintended_motion_m"))
        if not all(v > 0 for v in self.unintended_motion_sensitivity_m):
            raise ConfigError("TaskConfig.unintended_motion_sensitivity_m",
                              f"={show(self.unintended_motion_sensitivity_m)}: must be > 0 m")
        if not isinstance(self.attribute_drops, bool):
            raise ConfigError("TaskConfig.attribute_drops",
                              f"={self.attribute_drops!r}: must be true or false")
        for name, allowed in (("scoring", SCORINGS), ("unintended_motion", UNINTENDED_MOTION),
                              ("trial_end", TRIAL_ENDS)):
            if getattr(self, name) not in allowed:
                raise ConfigError(f"TaskConfig.{name}",
                                  f"={getattr(self, name)!r}: expected one of {allowed}")

    @staticmethod
    def from_config(cfg: Any) -> TaskConfig:
        """The `sim.task` section (a mapping or a TaskConfig)."""
        return from_mapping(TaskConfig, cfg, "sim.task")

    def success_distance_for(self, direction: str) -> float:
        return self.success_distance_forward if direction == "forward" else self.success_distance


@dataclass
class MaxTravel:
    """m the expert may carry the box per direction: the robot's workspace."""

    forward: float = 0.22
    backward: float = 0.30
    left: float = 0.30
    right: float = 0.30

    def __post_init__(self) -> None:
        check(self, positive=("forward", "backward", "left", "right"))


FORCE_SENSORS = ("tau_ext", "wrist_ft")


@dataclass
class ExpertConfig:
    """The scripted demonstrator (sim/expert.py; the reasoning is there)."""

    pre_contact_gap: float = 0.04  # m: pad stops this far from the face before closing in
    press_depth: float = 0.004  # m: target inside the sponge face, a light press of its own
    settle_s: float = 0.3  # s after the lift before watching (the lift's transient)
    reaction_time_s: float = 0.25  # s the detection must hold before the expert commits
    detect_force: float = 2.0  # N change of the pad force that is a lead (tremor < 0.5; lead 6-21)
    baseline_time_constant_s: float = 0.5  # s: slow average of the force while waiting
    follow_deadband: float = 0.5  # N
    follow_admittance: float = 0.06  # m/s per N: yields 6 cm/s for every newton of lead
    max_speed: float = 0.35  # m/s
    max_travel: MaxTravel = field(default_factory=MaxTravel)  # m, workspace
    # What the demonstrator reads the partner's force from: "tau_ext", the FR3's estimate (the
    # policy's own input), or "wrist_ft", the exact contact wrench, as from a wrist F/T sensor a
    # lab fits for collecting demonstrations (v2: with FR3-like tau_ext errors the tau_ext expert
    # scored 44-52 of 64 on fresh seeds, failing after choosing the right direction).
    force_sensor: str = "tau_ext"
    wrong_distance: float = 0.30  # m the `wrong` policy drives opposite to the partner
    wrong_duration_s: float = 2.0  # s
    # IK rest pose (null-space pull): the lifted pose in the arm's plane, j6 0.97 rad from limit
    rest_q: list[float] = floats(0.0, -0.15, 0.0, -2.125, 0.0, 3.546, 0.0)

    def __post_init__(self) -> None:
        if self.force_sensor not in FORCE_SENSORS:
            raise ConfigError("ExpertConfig.force_sensor",
                              f"={self.force_sensor!r}: must be one of {FORCE_SENSORS}")
        check(self, vectors={"rest_q": ARM_JOINTS}, positive=(
            "pre_contact_gap", "settle_s", "reaction_time_s", "detect_force",
            "baseline_time_constant_s", "follow_admittance", "max_speed", "wrong_distance",
            "wrong_duration_s"))


@dataclass
class SimConfig:
    """The PyBullet world of the collaborative-transport task (sim.scene.World, sim.env).

    The FR3 points its pad horizontally (+x) only with joint 6 near its upper limit (4.52 rad)
    when the pad is low in front of its base; with the pad 0.5-0.7 m above the base the pose
    keeps 0.6-1.0 rad of j6 margin. So the desk top is 0.45 m above the robot base (the robot
    stands on a low stand at the workbench's near edge). At the lifted pose (pad 0.675 m up,
    0.55 m out) the static loads tau = J^T F are: along the robot-partner axis j2 0.34 N m/N
    (the libfranka example reflex trips at ~58 N); sideways j1 0.55, j3 0.59 N m/N (trips at
    ~30 N); vertical j2 0.55, j4 0.51 N m/N.
    """

    name: str = "default"
    control_hz: int = 500  # Hz: the paper's FR3 control rate (2 ms ticks)
    obs_hz: int = 30  # Hz: observation / action rate (paper)
    episode_steps: int = 420  # 30 Hz steps per trial (paper: 420 steps = 14 s)
    solver_iterations: int = 50  # Bullet's default; enough for a 3-body friction stack at 2 ms
    desk_height: float = 0.45  # m: desk top above the robot base (see above)
    desk: DeskConfig = field(default_factory=DeskConfig)
    box: BoxConfig = field(default_factory=BoxConfig)
    pad: PadConfig = field(default_factory=PadConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    expert: ExpertConfig = field(default_factory=ExpertConfig)

    def __post_init__(self) -> None:
        check(self, positive=("control_hz", "obs_hz", "episode_steps", "solver_iterations"))
        nyquist_hz = 0.5 * self.control_hz
        if not self.robot.estimator_cutoff_hz < nyquist_hz:
            raise ConfigError("SimConfig.robot.estimator_cutoff_hz",
                              f"={show(self.robot.estimator_cutoff_hz)}: must be below "
                              f"control_hz / 2 = {show(nyquist_hz)} Hz")


# --------------------------------------------------------------------------------- human

# The partner's classes live in sim/human_config.py (split for size); re-exported here.
from sim.human_config import (  # noqa: E402,F401
    HandConfig,
    HumanConfig,
    HumanDistributions,
    HumanV2Distributions,
    TransportDistance,
)
