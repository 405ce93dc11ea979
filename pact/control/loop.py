"""The control loop: one 30 Hz step of 500 Hz ticks, and one whole episode, for any agent and robot.

This is the only place where the tick schedule and the joint-target interpolation live, so the
PyBullet harness (``sim.env.TransportEnv``), a replayed recording (``pact.control.replay``) and a
real FR3 driver run the very same loop. Plain NumPy: no torch, no simulator.

Per 30 Hz step n (``run_step``)::

    q_target = agent.act(n, obs)                      # the agent sees the step's observation
    for i in range(ticks_in_step(n)):                 # 16 or 17 ticks at 500 Hz
        K, D = agent.gains(first_tick(n) + i)         # the gain controller's slew-limited blend
        q_d = interpolate_target(q_prev, q_target, i, ticks)
        stopped = robot.apply_tick(q_d, K, D)         # tau = K (q_d - q) - D qdot, physics
        if stopped: break                             # the torque reflex stops the robot at once
    obs, terminated, truncated, info = robot.end_step(q_target)

An **agent** (``Agent``) is anything with ``reset(obs)``, ``act(step, obs) -> q_target (7,)`` and
``gains(tick) -> (K (7,), D (7,))``; optionally ``signal() -> (sigma_norm, alpha)`` and
``summary() -> dict`` (events, latencies) for the record. ``PolicyRuntime`` (the learned policies)
and ``pact.experiment.agents.ScriptedAgent`` (expert, hold, wrong) implement it.

A **robot** (``Robot``) has ``control_hz``, ``obs_hz``, ``reset(seed, options) -> (obs, info)``,
``commanded_position`` (the joint target it holds now), ``joint_position()`` (the measured q,
which the command guard bounds each tick's reference from), ``apply_tick(q_d, K, D) -> stopped``,
``end_step(q_target) -> (obs, terminated, truncated, info)`` and ``outcome() -> dict``.

Record alignment (``pact.control.recorder``): row n holds the observation and info the agent saw
at the start of step n, the target it commanded for step n, and the gains and alpha of step n's
first tick.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from pact.common.results import TrialResult, TrialSpec
from pact.control.command_guard import CommandGuard


class Agent(Protocol):
    def reset(self, obs: Mapping[str, Any]) -> None: ...

    def act(self, step: int, obs: Mapping[str, Any]) -> np.ndarray: ...

    def gains(self, tick: int) -> tuple[np.ndarray, np.ndarray]: ...


class Robot(Protocol):
    control_hz: float
    obs_hz: float

    def reset(self, *, seed: int, options: dict[str, Any]) -> tuple[dict, dict]: ...

    @property
    def commanded_position(self) -> np.ndarray: ...

    def apply_tick(self, q_desired: np.ndarray, K: np.ndarray, D: np.ndarray) -> bool: ...  # noqa: N803

    def joint_position(self) -> np.ndarray: ...  # measured q (7,) rad: what the guard bounds from

    def end_step(self, joint_target: np.ndarray) -> tuple[dict, bool, bool, dict]: ...

    def outcome(self) -> dict[str, Any]: ...


class TickSchedule:
    """Which 500 Hz ticks belong to which 30 Hz step: step n starts at round(n f_c / f_o)."""

    def __init__(self, control_hz: float, obs_hz: float) -> None:
        if not (control_hz > 0 and obs_hz > 0):
            raise ValueError(f"rates control_hz={control_hz}, obs_hz={obs_hz}: must be > 0")
        self.ratio = float(control_hz) / float(obs_hz)

    def first_tick(self, step: int) -> int:
        return round(step * self.ratio)

    def ticks_in_step(self, step: int) -> int:
        """round((n+1) f_c / f_o) - round(n f_c / f_o): 16 or 17 at 500 / 30 Hz."""
        return self.first_tick(step + 1) - self.first_tick(step)


def interpolate_target(previous: np.ndarray, target: np.ndarray, tick: int, ticks: int
                       ) -> np.ndarray:
    """q_d of tick ``tick`` (0-based) of a ``ticks``-tick step: linear, reaching ``target`` last.

    q_d,i = q_prev + (i + 1) / n (q_target - q_prev): the step's target arrives at its end, so
    a 7.5 Hz policy's 30 Hz targets become a continuous 500 Hz reference.
    """
    fraction = (tick + 1) / ticks
    return previous + fraction * (target - previous)


@dataclass
class StepCommand:
    """What the loop sent during one step: the target and the first tick's gains."""

    joint_target: np.ndarray  # (7,) rad
    stiffness: np.ndarray  # (7,) K of the step's first tick
    damping: np.ndarray  # (7,) D of the step's first tick
    sigma_norm: float  # the agent's last sigma_norm (NaN before the first, or without one)
    alpha: float  # alpha after the first tick (NaN for an agent without a blend)
    ticks: int  # ticks run (fewer than scheduled when the robot stopped)


def _signal(agent: Agent) -> tuple[float, float]:
    signal = getattr(agent, "signal", None)
    return signal() if signal is not None else (float("nan"), float("nan"))


class CommandRejected(ValueError):
    """The command guard refused a tick's command (a NaN or inf): nothing was sent."""


def run_step(robot: Robot, agent: Agent, schedule: TickSchedule, step: int,
             previous_target: np.ndarray, target: np.ndarray,
             guard: CommandGuard | None = None) -> StepCommand:
    """The 500 Hz ticks of one 30 Hz step (module docstring); returns what was commanded.

    guard: every tick's (q_d, K, D) passes it with the robot's measured ``joint_position()``
    first (``pact.control.command_guard``); a rejection raises ``CommandRejected`` before
    anything is sent, and the caller's exit path holds the arm at the low profile.
    """
    first = schedule.first_tick(step)
    count = schedule.ticks_in_step(step)
    K0 = D0 = None  # noqa: N806
    sigma_norm = alpha = float("nan")
    ticks = 0
    for i in range(count):
        K, D = agent.gains(first + i)  # noqa: N806
        K, D = np.asarray(K, dtype=float), np.asarray(D, dtype=float)  # noqa: N806
        if i == 0:
            K0, D0 = K, D  # noqa: N806
            sigma_norm, alpha = _signal(agent)
        ticks += 1
        q_d = interpolate_target(previous_target, target, i, count)
        if guard is not None:
            guarded = guard.apply(q_d, robot.joint_position(), K, D)
            if guarded is None:
                raise CommandRejected(f"step {step} tick {i}: the command guard rejected "
                                      f"q_d={q_d!r}, K={K!r}, D={D!r}")
            q_d, K, D = guarded  # noqa: N806
        if robot.apply_tick(q_d, K, D):
            break
    return StepCommand(target, K0, D0, sigma_norm, alpha, ticks)


def run_episode(robot: Robot, agent: Agent, spec: TrialSpec, recorder=None,
                options: dict[str, Any] | None = None,
                on_step: Callable[[int, dict, StepCommand], None] | None = None,
                guard: CommandGuard | None = None) -> TrialResult:
    """One trial: reset the robot for ``spec``, then steps until it terminates or truncates.

    recorder: a ``pact.control.recorder.EpisodeRecorder`` (or None) that gets every row.
    on_step: optional callback(step, info at the step's start, command) for instrumentation.
    guard: the command guard every tick passes (``run_step``); its counts go into the result's
        ``details["command_guard"]``.
    """
    obs, info = robot.reset(seed=int(spec.seed),
                            options={"direction": spec.direction, **(options or {})})
    if guard is not None:
        guard.reset(robot.joint_position())
    agent.reset(obs)
    schedule = TickSchedule(robot.control_hz, robot.obs_hz)
    previous = np.asarray(robot.commanded_position, dtype=float)
    step, done = 0, False
    while not done:
        target = np.asarray(agent.act(step, obs), dtype=float)
        if target.shape != previous.shape or not np.all(np.isfinite(target)):
            raise ValueError(f"agent {type(agent).__name__}: step {step} target must be "
                             f"{previous.shape[0]} finite joint positions, got {target!r}")
        command = run_step(robot, agent, schedule, step, previous, target, guard)
        if recorder is not None:
            recorder.add(obs, info, command)
        if on_step is not None:
            on_step(step, info, command)
        obs, terminated, truncated, info = robot.end_step(target)
        previous = target
        done = terminated or truncated
        step += 1
    summary = getattr(agent, "summary", None)
    result = TrialResult.from_outcome(spec, robot.outcome(), summary() if summary else {})
    if guard is not None:
        result.details["command_guard"] = {**guard.counts, "ticks_acted": guard.ticks_acted}
    return result
