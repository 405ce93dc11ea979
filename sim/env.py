"""Gymnasium environment of the collaborative transport: 30 Hz steps over 500 Hz physics ticks.

    env = TransportEnv(sim_cfg, human_cfg, render=True)
    obs, info = env.reset(seed=3, options={"direction": "left", "gains": "high"})
    obs, reward, terminated, truncated, info = env.step(joint_target)      # (7,) rad

Step n covers ticks round(n * 500 / 30) .. round((n + 1) * 500 / 30) - 1 (16 or 17 ticks). Over
them the joint target moves linearly from the previous command to `joint_target`, so it arrives
at the end of the step. K and D come from the gain source every tick: `set_gain_source(fn)` with
fn(tick_index) -> (K (7,), D (7,)) (the adaptive controller plugs in here); by default the fixed
profile given in reset's options (or `sim.gains`).

Observation dict: image (H, W, 3) uint8 (only when render=True), external_torque (7,),
joint_position (7,), joint_velocity (7,), all float32. info: time, box_pose (7,), human_force
(3,), phase (sim.task.Phase), outcome (None or a failure reason), success (bool, at the end),
box_displacement (along, perpendicular) m.

Each reset builds a fresh PyBullet world (about 0.1 s), so a trial depends only on its seed and
options, never on what the env ran before: same seed, same record.

Termination: the torque reflex stops the robot (the trial ends inside the step, at the tick it
tripped); drop and wrong_direction end the trial at the step they are detected; the recording
is truncated after `episode_steps` (420), where success or timeout is decided.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym
import numpy as np

from sim.human import Partner, sample_human_params
from sim.scene import World, positive, require, vector
from sim.task import (
    DIRECTIONS,
    OutcomeTracker,
    Phase,
    TaskConfig,
    direction_vector,
    phase_at,
    resolve_gains,
)

GainSource = Callable[[int], tuple[np.ndarray, np.ndarray]]


def tick_boundaries(num_steps: int, control_hz: float, obs_hz: float) -> np.ndarray:
    """(num_steps + 1,) first tick of each 30 Hz step: round(n * control_hz / obs_hz)."""
    return np.array([round(n * control_hz / obs_hz) for n in range(num_steps + 1)], dtype=np.int64)


class Recorder:
    """Collects the episode table of docs/architecture.md at 30 Hz (one row per step)."""

    KEYS = ("image", "external_torque", "joint_position", "joint_velocity", "joint_target",
            "stiffness", "damping", "box_pose", "human_force", "phase")

    def __init__(self) -> None:
        self.rows: dict[str, list] = {key: [] for key in self.KEYS}

    def add(self, obs: dict, joint_target: np.ndarray, stiffness: np.ndarray, damping: np.ndarray,
            info: dict) -> None:
        """One row: the observation at the step's start and what was commanded during it."""
        if "image" in obs:
            self.rows["image"].append(obs["image"])
        self.rows["external_torque"].append(obs["external_torque"])
        self.rows["joint_position"].append(obs["joint_position"])
        self.rows["joint_velocity"].append(obs["joint_velocity"])
        self.rows["joint_target"].append(np.asarray(joint_target, dtype=np.float32))
        self.rows["stiffness"].append(np.asarray(stiffness, dtype=np.float32))
        self.rows["damping"].append(np.asarray(damping, dtype=np.float32))
        self.rows["box_pose"].append(np.asarray(info["box_pose"], dtype=np.float32))
        self.rows["human_force"].append(np.asarray(info["human_force"], dtype=np.float32))
        self.rows["phase"].append(np.int8(int(info["phase"])))

    def __len__(self) -> int:
        return len(self.rows["phase"])

    def arrays(self) -> dict[str, np.ndarray]:
        """Stacked arrays: image (T, H, W, 3) uint8 (if rendered), phase (T,) int8, rest float32."""
        out: dict[str, np.ndarray] = {}
        for key, rows in self.rows.items():
            if key == "image":
                if rows:
                    out[key] = np.stack(rows).astype(np.uint8)
                continue
            if key == "phase":
                out[key] = np.asarray(rows, dtype=np.int8)
            else:
                out[key] = (np.stack(rows).astype(np.float32) if rows
                            else np.zeros((0, 1), np.float32))
        return out


class TransportEnv(gym.Env):
    """The transport task as a gymnasium env (see the module docstring)."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, sim_cfg: dict, human_cfg: dict, render: bool = True) -> None:
        self.sim_cfg = sim_cfg
        self.human_cfg = human_cfg
        self.render_images = bool(render)
        self.task = TaskConfig.from_config(require(sim_cfg, "task", "sim"))
        self.control_hz = positive(sim_cfg, "control_hz", "sim")
        self.obs_hz = positive(sim_cfg, "obs_hz", "sim")
        self.episode_steps = int(require(sim_cfg, "episode_steps", "sim"))
        self.home_q = vector(require(sim_cfg, "robot", "sim"), "home_q", "sim.robot", 7)
        self.boundaries = tick_boundaries(self.episode_steps, self.control_hz, self.obs_hz)
        camera = require(sim_cfg, "camera", "sim")
        height, width = int(require(camera, "height", "sim.camera")), int(
            require(camera, "width", "sim.camera"))
        spaces = {
            "external_torque": gym.spaces.Box(-np.inf, np.inf, (7,), np.float32),
            "joint_position": gym.spaces.Box(-np.inf, np.inf, (7,), np.float32),
            "joint_velocity": gym.spaces.Box(-np.inf, np.inf, (7,), np.float32),
        }
        if self.render_images:
            spaces["image"] = gym.spaces.Box(0, 255, (height, width, 3), np.uint8)
        self.observation_space = gym.spaces.Dict(spaces)
        self.action_space = gym.spaces.Box(-np.pi * 1.5, np.pi * 1.5, (7,), np.float32)
        self.world: World | None = None
        self.partner: Partner | None = None
        self._gain_source: GainSource | None = None
        self.recorder: Recorder | None = None

    # ------------------------------------------------------------------ configuration

    def set_gain_source(self, source: GainSource | None) -> None:
        """fn(tick_index) -> (K (7,), D (7,)) called every 500 Hz tick; None: the fixed profile."""
        self._gain_source = source

    def _gains(self, tick: int) -> tuple[np.ndarray, np.ndarray]:
        if self._gain_source is None:
            return self._fixed_K, self._fixed_D
        K, D = self._gain_source(tick)
        return np.asarray(K, dtype=float), np.asarray(D, dtype=float)

    # ------------------------------------------------------------------ gym API

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """New trial. options: direction (str; default drawn from the seed), gains (profile name
        or dict(K, D); default `sim.gains`), record (bool, default True)."""
        super().reset(seed=seed)
        options = dict(options or {})
        self.seed_value = int(seed) if seed is not None else 0
        rng = np.random.default_rng(np.random.SeedSequence([self.seed_value, 0x424F58]))  # "BOX"
        direction = options.get("direction")
        if direction is None:
            direction = DIRECTIONS[int(rng.integers(len(DIRECTIONS)))]
        self.direction = str(direction)
        self.u = direction_vector(self.direction)
        self.profile_name, self._fixed_K, self._fixed_D = resolve_gains(
            options.get("gains", require(self.sim_cfg, "gains", "sim")))

        if self.world is not None:
            self.world.close()
        self.world = World(self.sim_cfg, render=self.render_images)
        world = self.world
        jitter = world.box_position_jitter
        box_position = world.box_rest_position(rng.uniform(-jitter, jitter, size=2))
        world.reset_box(box_position)
        world.robot.reset(self.home_q)
        self.human_params = sample_human_params(self.human_cfg, self.direction, self.seed_value)
        self.partner = Partner(world, self.human_params, self.u, self.task.schedule,
                               require(self.human_cfg, "hand", "human"), self.task.lift_height)
        self.partner.reset(box_position)
        self.box_start = box_position
        self.outcome = OutcomeTracker(self.task, self.direction, box_position)
        self.step_index = 0
        self.tick_index = 0
        self.previous_target = self.home_q.copy()
        self.transport_started = False
        self.success: bool | None = None
        self.failure_reason: str | None = None
        self._human_force = np.zeros(3)
        self.recorder = Recorder() if options.get("record", True) else None
        self._obs = self._observe()
        self._info = self._make_info()
        return self._obs, dict(self._info)

    def step(self, action):
        if self.world is None:
            raise RuntimeError("TransportEnv.step before reset")
        if self.outcome.done or self.step_index >= self.episode_steps:
            raise RuntimeError("TransportEnv.step after the episode ended; call reset")
        target = np.asarray(action, dtype=float)
        if target.shape != (7,) or not np.all(np.isfinite(target)):
            raise ValueError(
                f"TransportEnv.step: action must be 7 finite joint targets, got {action!r}")
        world = self.world
        first = int(self.boundaries[self.step_index])
        end = int(self.boundaries[self.step_index + 1])
        count = end - first
        K_step, D_step = self._gains(first)
        human_force = np.zeros(3)
        ticks_done = 0
        for i in range(count):
            K, D = (K_step, D_step) if i == 0 else self._gains(first + i)
            fraction = (i + 1) / count
            q_desired = self.previous_target + fraction * (target - self.previous_target)
            world.tick(q_desired, K, D)
            self.tick_index += 1
            ticks_done += 1
            human_force += self.partner.applied_force
            if world.robot.reflex_tripped():
                break  # the reflex stops the robot at once
        self._human_force = human_force / max(ticks_done, 1)
        if self.recorder is not None:
            self.recorder.add(self._obs, target, K_step, D_step, self._info)
        self.previous_target = target
        self.step_index += 1

        t = self.step_index / self.obs_hz
        box = world.box_state()
        reason = self.outcome.update(t, box.position, world.robot.reflex_tripped())
        along, _ = self.outcome.displacement(box.position)
        if along >= self.task.transport_onset_distance and t >= self.partner.timeline.push_onset:
            self.transport_started = True
        terminated = reason is not None
        truncated = not terminated and self.step_index >= self.episode_steps
        reward = 0.0
        if terminated:
            self.success, self.failure_reason = False, reason
        elif truncated:
            self.success, self.failure_reason = self.outcome.finish()
            reward = 1.0 if self.success else 0.0
        self._obs = self._observe()
        self._info = self._make_info()
        return self._obs, reward, terminated, truncated, dict(self._info)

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
        along, perpendicular = self.outcome.displacement(box.position)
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
