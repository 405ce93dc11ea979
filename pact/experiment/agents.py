"""Agents the episode runner (``pact.control.loop.run_episode``) drives, besides PolicyRuntime.

- ``ScriptedAgent``: the harness's scripted controllers (``sim.expert``: expert, hold, wrong)
  at gains from any gain controller of ``pact.control`` (fixed Table I profiles here).
- ``FaultInjectingAgent``: wraps a ``PolicyRuntime`` and corrupts what it sees
  (``pact.experiment.faults.FaultInjector``): the fault overlays of eval.
- ``PhaseOracleGains``: any agent's targets, with gains from the harness's true phase (low from
  the partner's direction onset until the transport starts, high otherwise). Privileged: an
  upper bound of what a perfect ambiguity signal could do, never a deployable condition.
- ``resolve_gains``: a Table I profile name or an explicit {K, D} -> (name, K, D).

Every agent has ``reset(obs)``, ``act(step, obs) -> q_target (7,)``, ``gains(tick) -> (K, D)``,
and, for the record, ``signal() -> (sigma_norm, alpha)`` and ``summary() -> dict``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from pact.control.profiles import NUM_JOINTS, PROFILES
from pact.control.stiffness import FixedGains


def resolve_gains(gains: Any) -> tuple[str, np.ndarray, np.ndarray]:
    """Profile name ('low', 'fixed_high', ...) or {K, D[, name]} -> (name, K (7,), D (7,))."""
    if isinstance(gains, str):
        name = gains.removeprefix("fixed_")
        if name not in PROFILES:
            raise ValueError(f"gains={gains!r}: expected one of {tuple(PROFILES)} (optionally "
                             "prefixed 'fixed_') or a mapping with K and D")
        K, D = PROFILES[name]  # noqa: N806
        return name, np.array(K, dtype=float), np.array(D, dtype=float)
    if isinstance(gains, Mapping) and "K" in gains and "D" in gains:
        K = np.asarray(gains["K"], dtype=float)  # noqa: N806
        D = np.asarray(gains["D"], dtype=float)  # noqa: N806
        if (K.shape != (NUM_JOINTS,) or D.shape != (NUM_JOINTS,) or np.any(K < 0)
                or np.any(D < 0)):
            raise ValueError(f"gains: K and D must be {NUM_JOINTS} non-negative numbers each, "
                             f"got {dict(gains)!r}")
        return str(gains.get("name", "custom")), K, D
    raise TypeError(f"gains must be a profile name or a mapping with K and D, got {gains!r}")


class ScriptedAgent:
    """``sim.expert.ScriptedController`` (expert | hold | wrong) as an episode-runner agent.

    The scripted controllers are privileged demonstrators: they know the box's start pose and use
    the simulated robot's kinematics, so this agent binds to a ``sim.env.TransportEnv``.
    """

    def __init__(self, kind: str, env, gain_controller, **plan: float) -> None:
        """plan: ``lateness_s`` / ``wrong_for_s`` / ``misread_return_m`` of
        ``sim.expert.ScriptedController``, or ``still_after_onset_s``: its ``act_not_before_s``
        that long after the partner's onset (privileged)."""
        from sim.expert import CONTROLLERS

        if kind not in CONTROLLERS:
            raise ValueError(f"controller={kind!r}: expected one of {CONTROLLERS}")
        self.kind = kind
        self.env = env
        self.gain_controller = gain_controller
        self.plan = dict(plan)
        self.controller = None

    @classmethod
    def at_fixed_gains(cls, kind: str, env, gains: Any, **plan: float) -> ScriptedAgent:
        _, K, D = resolve_gains(gains)  # noqa: N806
        return cls(kind, env, FixedGains(K, D), **plan)

    def reset(self, obs: Mapping[str, Any]) -> None:
        from sim.expert import ScriptedController

        env = self.env
        plan = dict(self.plan)
        if "still_after_onset_s" in plan:  # privileged: the partner's onset (the gate's probes)
            plan["act_not_before_s"] = (env.partner.timeline.push_onset
                                        + plan.pop("still_after_onset_s"))
        self.controller = ScriptedController(self.kind, env.world.robot, env.sim_cfg,
                                             env.box_start, **plan)
        self.gain_controller.reset()
        self.reads_wrist_ft = self.controller.force_sensor == "wrist_ft"

    def act(self, step: int, obs: Mapping[str, Any]) -> np.ndarray:
        t = step / self.env.obs_hz
        torque = (self.env.world.robot.contact_torque.copy() if self.reads_wrist_ft
                  else obs["external_torque"])  # a demonstrator's F/T sensor, or tau_ext
        return self.controller.act(t, np.asarray(obs["joint_position"], dtype=float),
                                   np.asarray(torque, dtype=float))

    def gains(self, tick: int) -> tuple[np.ndarray, np.ndarray]:
        return self.gain_controller.tick()

    def signal(self) -> tuple[float, float]:
        return math.nan, float(self.gain_controller.alpha)

    def summary(self) -> dict[str, Any]:
        return {"details": {"committed_direction": self.controller.committed_direction}}


class FaultInjectingAgent:
    """A ``PolicyRuntime`` whose inputs and inference pass through a ``FaultInjector``."""

    def __init__(self, runtime, injector) -> None:
        self.runtime = runtime
        self.injector = injector

    def reset(self, obs: Mapping[str, Any]) -> None:
        self.runtime.reset(obs)

    def act(self, step: int, obs: Mapping[str, Any]) -> np.ndarray:
        injector, runtime = self.injector, self.runtime
        image, torque = injector.observation(obs.get("image"), obs["external_torque"])
        usable_results = runtime.events["inference"]
        runtime.on_observation(step, image, torque,
                               extra_delay_steps=injector.extra_delay_steps(),
                               joint_position=obs.get("joint_position"))
        injector.count_late(runtime.events["inference"] > usable_results)
        return runtime.joint_target(step)

    def gains(self, tick: int) -> tuple[np.ndarray, np.ndarray]:
        return self.runtime.gains(tick)

    def signal(self) -> tuple[float, float]:
        return self.runtime.signal()

    def summary(self) -> dict[str, Any]:
        return {**self.runtime.summary(), "faults_injected": dict(self.injector.injected)}


class PhaseOracleGains:
    """``inner``'s targets at gains from the true phase (privileged; see the module docstring).

    alpha_target is 0 from the partner's direction onset (``partner.timeline.push_onset``) until
    the harness sees the transport start (the box moved ``transport_onset_distance`` along the
    instructed direction), 1 otherwise; the slew limit and the blend are the adaptive
    controller's (``pact.control.stiffness.ScheduledGains``). ``inner``'s own gains are unused.
    """

    def __init__(self, inner, env, low: Any = "low", high: Any = "high",
                 dalpha_max: float | None = None) -> None:
        from pact.common import paper
        from pact.control.stiffness import ScheduledGains

        _, k_low, d_low = resolve_gains(low)
        _, k_high, d_high = resolve_gains(high)
        self.inner = inner
        self.env = env
        self.gain_controller = ScheduledGains(k_low, d_low, k_high, d_high,
                                              dalpha_max or paper.DALPHA_MAX)

    def reset(self, obs: Mapping[str, Any]) -> None:
        self.inner.reset(obs)
        self.gain_controller.reset()

    def act(self, step: int, obs: Mapping[str, Any]) -> np.ndarray:
        env = self.env
        ambiguous = env.time >= env.partner.timeline.push_onset and not env.transport_started
        self.gain_controller.set_alpha_target(0.0 if ambiguous else 1.0)
        return self.inner.act(step, obs)

    def gains(self, tick: int) -> tuple[np.ndarray, np.ndarray]:
        return self.gain_controller.tick()

    def signal(self) -> tuple[float, float]:
        sigma_norm = self.inner.signal()[0] if hasattr(self.inner, "signal") else math.nan
        return sigma_norm, float(self.gain_controller.alpha)

    def summary(self) -> dict[str, Any]:
        return self.inner.summary() if hasattr(self.inner, "summary") else {}
