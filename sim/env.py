"""The transport task as a robot the control loop drives: 30 Hz steps over 500 Hz physics ticks.

    env = TransportEnv(sim_cfg, human_cfg, render=True)
    obs, info = env.reset(seed=3, options={"direction": "left"})
    # per 30 Hz step (pact.control.loop.run_step owns this schedule and the q_d interpolation):
    stopped = env.apply_tick(q_desired, K, D)      # one 500 Hz tick; True once the reflex trips
    obs, terminated, truncated, info = env.end_step(joint_target)
    env.outcome()                                  # success, failure reason, box displacement

The env owns the physics, the partner and the outcome rules; it owns no loop and no gains: the
agent's gain controller gives K, D every tick, so the same loop runs the sim and a real FR3.

Observation dict: image (H, W, 3) uint8 (only when render=True), external_torque (7,),
joint_position (7,), joint_velocity (7,), all float32. info: time, box_pose (7,), human_force
(3,) (mean over the last step's ticks), phase (sim.task.Phase), outcome (None or a failure
reason), success (bool, at the end), box_displacement (along, perpendicular) m.

Each reset builds a fresh PyBullet world (about 0.1 s), so a trial depends only on its seed and
options, never on what the env ran before: same seed, same record. The seed also keys the sensing
errors (tau_ext noise and drift, camera noise; sim/sensing.py), each in its own random stream.

Termination: the torque reflex stops the robot (the loop stops ticking at the tick it tripped);
drop and wrong_direction end the trial at the step they are detected; the trial is truncated
after `episode_steps` (420) or, on harness v3, `sim.task.hold_window_s` after the partner's plan
ended (`episode_steps` then a backstop), where success or the other end-of-trial reasons are
decided (sim.task).
"""

from __future__ import annotations

import numpy as np

from sim.config import as_human_config, as_sim_config
from sim.human import Partner, sample_human_params
from sim.scene import World
from sim.task import (
    DIRECTIONS,
    OutcomeTracker,
    Phase,
    direction_vector,
    failure_class,
    phase_at,
)


class TransportEnv:
    """The transport task as a ``pact.control.loop.Robot`` (see the module docstring)."""

    def __init__(self, sim_cfg, human_cfg, render: bool = True) -> None:
        """sim_cfg / human_cfg: ``sim.config.SimConfig`` / ``HumanConfig`` or their mappings."""
        self.sim_cfg = as_sim_config(sim_cfg)
        self.human_cfg = as_human_config(human_cfg)
        self.render_images = bool(render)
        self.task = self.sim_cfg.task
        self.control_hz = float(self.sim_cfg.control_hz)
        self.obs_hz = float(self.sim_cfg.obs_hz)
        self.episode_steps = int(self.sim_cfg.episode_steps)
        self.home_q = np.asarray(self.sim_cfg.robot.home_q, dtype=float)
        self.joint_lower, self.joint_upper = urdf_joint_limits()
        self.world: World | None = None
        self.partner: Partner | None = None

    # ------------------------------------------------------------------ the Robot interface

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """New trial. options: direction (str; default drawn from the seed)."""
        options = dict(options or {})
        self.seed_value = int(seed) if seed is not None else 0
        rng = np.random.default_rng(np.random.SeedSequence([self.seed_value, 0x424F58]))  # "BOX"
        direction = options.get("direction")
        if direction is None:
            direction = DIRECTIONS[int(rng.integers(len(DIRECTIONS)))]
        self.direction = str(direction)
        self.u = direction_vector(self.direction)

        if self.world is not None:
            self.world.close()
        self.world = World(self.sim_cfg, render=self.render_images, seed=self.seed_value)
        world = self.world
        jitter = world.box_position_jitter
        box_position = world.box_rest_position(rng.uniform(-jitter, jitter, size=2))
        world.reset_box(box_position)
        world.robot.reset(self.home_q, seed=self.seed_value)
        self.human_params = sample_human_params(self.human_cfg, self.direction, self.seed_value)
        self.partner = Partner(world, self.human_params, self.u, self.task.schedule,
                               self.human_cfg.hand, self.task.lift_height)
        self.partner.reset(box_position)
        self.box_start = box_position
        self.tracker = OutcomeTracker(self.task, self.direction, box_position)
        self.step_index = 0
        self.tick_index = 0
        self._commanded = self.home_q.copy()
        self.reflex_cause: str | None = None
        self.transport_started = False
        self.success: bool | None = None
        self.failure_reason: str | None = None
        self._human_force = np.zeros(3)
        self._step_force = np.zeros(3)
        self._step_ticks = 0
        self._obs = self._observe()
        self._info = self._make_info()
        return self._obs, dict(self._info)

    def joint_position(self) -> np.ndarray:
        """The measured joint positions q (7,) rad now (the command guard bounds from them)."""
        return self.world.robot.state()[0]

    @property
    def commanded_position(self) -> np.ndarray:
        """The joint target the robot holds now: home at reset, then the last step's target."""
        return self._commanded.copy()

    def apply_tick(self, q_desired: np.ndarray, K: np.ndarray, D: np.ndarray) -> bool:  # noqa: N803
        """One 500 Hz tick of the joint impedance law and the physics; True once the reflex
        has stopped the robot (the loop then ends the step)."""
        if self.world is None:
            raise RuntimeError("TransportEnv.apply_tick before reset")
        if self.tracker.done or self.success is not None:
            raise RuntimeError("TransportEnv.apply_tick after the episode ended; call reset")
        self.world.tick(q_desired, K, D)
        self.tick_index += 1
        if self.task.attribute_drops:  # who lost the box first (sim.task: partner_released)
            self.tracker.note_contacts(self.tick_index / self.control_hz,
                                       *self.world.box_contacts())
        self._step_ticks += 1
        self._step_force += self.partner.applied_force
        self.reflex_cause = self.world.robot.reflex_cause()  # "joint" / "cartesian" / None
        return self.reflex_cause is not None

    def end_step(self, joint_target: np.ndarray):
        """Close the 30 Hz step whose ticks ran: outcome rules, next observation.

        Returns (obs, terminated, truncated, info)."""
        target = np.asarray(joint_target, dtype=float)
        if target.shape != (7,) or not np.all(np.isfinite(target)):
            raise ValueError(
                f"TransportEnv.end_step: joint_target must be 7 finite values, got {target!r}")
        world = self.world
        self._human_force = self._step_force / max(self._step_ticks, 1)
        self._step_force, self._step_ticks = np.zeros(3), 0
        self._commanded = target
        self.step_index += 1

        t = self.step_index / self.obs_hz
        box = world.box_state()
        reason = self.tracker.update(t, box.position, world.robot.reflex_tripped())
        along, _ = self.tracker.displacement(box.position)
        if along >= self.task.transport_onset_distance and t >= self.partner.timeline.push_onset:
            self.transport_started = True
        terminated = reason is not None
        truncated = not terminated and self._recording_over(t)
        if terminated or truncated:  # a stop or the end: the tracker decides (sim.task)
            self.success, self.failure_reason = self.tracker.finish()
        self._obs = self._observe()
        self._info = self._make_info()
        return self._obs, terminated, truncated, dict(self._info)

    def _recording_over(self, t: float) -> bool:
        """The backstop (`episode_steps`) or, under `sim.task.trial_end: plan_end_and_hold`
        (v3), `hold_window_s` after the partner's plan ended (sim.task)."""
        if self.step_index >= self.episode_steps:
            return True
        if self.task.trial_end == "plan_end_and_hold":
            return t >= self.partner.timeline.transport_end + self.task.hold_window_s - 1e-9
        return False

    def outcome(self) -> dict:
        """What the trial's result needs from the physics (``pact.common.results.TrialResult``)."""
        box = self.world.box_state()
        along, perpendicular = self.tracker.displacement(box.position)
        details = {"human_params": self.human_params.as_dict(),
                   "human_model": str(self.human_cfg.name),
                   # s after the trial's start when the box first reached the success
                   # distance (None: never); results before it had this name called it
                   # time_to_target_s, the name the measures' time from the partner's onset
                   # has (sim.task.time_to_target_s)
                   "first_reach_at_s": self.tracker.first_reach_at_s}
        robot = self.world.robot
        if robot.cartesian_reflex_thresholds is not None:  # which reflex stopped the robot
            details["reflex"] = self.reflex_cause
        if self.task.attribute_drops:  # s each contact with the box was last seen
            details["box_contact_last_seen_s"] = dict(self.tracker.contact_last_seen)
        if self.task.unintended_motion == "after_reach":  # harness v4 (sim.task)
            details["failure_class"] = failure_class(self.failure_reason)
            details["unintended_motion_m"] = float(self.tracker.unintended_m)
            details["outcome_by_unintended_m"] = self.tracker.outcomes_by_threshold()
            if self.tracker.failed_at_s is not None:  # what stopped the trial, and when
                details["stopped_by"] = self.tracker.stop_reason
                details["stopped_at_s"] = self.tracker.failed_at_s
        return {
            "success": bool(self.success),
            "failure_reason": self.failure_reason,
            "box_displacement": float(along),
            "box_perpendicular": float(perpendicular),
            "box_displacement_xyz": (np.asarray(box.position, dtype=np.float64)
                                     - self.box_start).tolist(),
            "peak_abs_external_torque":
                self.world.robot.peak_external_torque.astype(float).tolist(),
            "duration_s": float(self.time),
            "steps": int(self.step_index),
            "details": details,
        }

    def render(self):
        return self.world.render()

    def close(self) -> None:
        if self.world is not None:
            self.world.close()
            self.world = None

    # ------------------------------------------------------------------ helpers

    @property
    def time(self) -> float:
        return self.step_index / self.obs_hz

    def _observe(self) -> dict:
        robot = self.world.robot
        q, qdot = robot.state()
        obs = {
            "external_torque": robot.external_torque.astype(np.float32),
            "joint_position": q.astype(np.float32),
            "joint_velocity": qdot.astype(np.float32),
        }
        if self.render_images:
            obs["image"] = self.world.render()
        return obs

    def _make_info(self) -> dict:
        box = self.world.box_state()
        along, perpendicular = self.tracker.displacement(box.position)
        phase = phase_at(self.time, self.partner, self.transport_started, self.task)
        return {
            "time": self.time,
            "step": self.step_index,
            "box_pose": box.pose,
            "human_force": self._human_force.copy(),
            "phase": Phase(phase),
            "outcome": self.failure_reason,
            "success": self.success,
            "box_displacement": (along, perpendicular),
            "direction": self.direction,
        }


def urdf_joint_limits(urdf_path: str | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(lower (7,), upper (7,)) rad of the FR3's arm joints, read from the URDF without PyBullet.

    What ``FR3.joint_lower`` / ``joint_upper`` report after a reset (a test checks they agree),
    available before any world exists, as a real robot's limits are.
    """
    import xml.etree.ElementTree as ET  # noqa: N817

    from sim.robot import ARM_JOINT_NAMES, DEFAULT_URDF_PATH

    path = urdf_path or DEFAULT_URDF_PATH
    joints = {j.get("name"): j for j in ET.parse(path).getroot().iter("joint")}
    lower, upper = [], []
    for name in ARM_JOINT_NAMES:
        limit = joints[name].find("limit") if name in joints else None
        if limit is None:
            raise ValueError(f"{path}: joint {name!r} has no <limit>")
        lower.append(float(limit.get("lower")))
        upper.append(float(limit.get("upper")))
    return np.array(lower), np.array(upper)
