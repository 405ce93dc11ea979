"""One trial in the harness, for any agent: the glue between sim, agents and the episode runner.

- ``run_scripted_trial``: the scripted expert (or hold / wrong) at fixed gains; what the collector
  records demonstrations with (``pact.experiment.collection.trial_function``) and what
  ``+exp=expert`` evaluates.
- ``run_policy_trial``: a learned policy through ``PolicyRuntime`` (with the eval's fault
  overlay); what ``pact.eval`` and the benchmarks run.

Both build a ``sim.env.TransportEnv``, an agent, an ``EpisodeRecorder``, and call
``pact.control.loop.run_episode``: the one loop, the one recorder.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pact.common.results import TrialResult, TrialSpec
from pact.control.command_guard import CommandGuard, GuardLimits
from pact.control.loop import run_episode
from pact.control.observation import Observation
from pact.control.recorder import EpisodeRecorder
from pact.experiment.agents import (
    FaultInjectingAgent,
    PhaseOracleGains,
    ScriptedAgent,
    resolve_gains,
)
from pact.reporting.measures import measures_of_env


def harness_episode(sim_cfg: dict, human_cfg: dict, spec: TrialSpec,
                    make_agent: Callable[[Any], Any], recorder: EpisodeRecorder | None = None,
                    render: bool = False, inspect: Callable[[Any], Any] | None = None
                    ) -> tuple[TrialResult, Any]:
    """One episode in a fresh ``sim.env.TransportEnv``, closed afterwards.

    make_agent(env) -> the agent (scripted agents bind to the env); inspect(env) -> anything
    read from the world after the episode and before it closes (None without it).
    Returns (result, what inspect returned).
    """
    import sim.env  # looked up at call time, so a test can substitute a checked env class

    env = sim.env.TransportEnv(sim_cfg, human_cfg, render=render)
    try:
        # the robot bridge's rule in the harness too (pact.control.command_guard, issue 43)
        guard = (CommandGuard(GuardLimits(tuple(env.joint_lower), tuple(env.joint_upper),
                                          control_hz=env.control_hz))
                 if env.sim_cfg.robot.command_guard else None)
        result = run_episode(env, make_agent(env), spec, recorder, guard=guard)
        if isinstance(recorder, EpisodeRecorder) and len(recorder):  # measures (issue 29)
            result.details["measures"] = measures_of_env(env, recorder.trace_arrays())
        return result, (inspect(env) if inspect is not None else None)
    finally:
        env.close()


def run_scripted_trial(
    sim_cfg: dict,
    human_cfg: dict,
    direction: str,
    gains: Any,
    seed: int,
    controller: str = "expert",
    record: bool = True,
    render: bool = True,
) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """One scripted trial -> (record, meta): the collector's trial function.

    gains: a profile name ("low", "medium", "high", "fixed_high", ...) or {K: (7,), D: (7,)}.
    record: the episode table of docs/architecture.md ({} when record=False; no "image" key when
        render=False).
    meta: direction, stiffness_profile, seed, human_model, controller, success, failure_reason,
        box_displacement, box_perpendicular, peak_abs_external_torque, duration_s, wall_time_s,
        length, committed_direction, human_params.
    """
    from sim.task import DIRECTIONS

    if direction not in DIRECTIONS:
        raise ValueError(f"direction={direction!r}: expected one of {DIRECTIONS}")
    profile_name, _, _ = resolve_gains(gains)
    started = time.perf_counter()
    recorder = EpisodeRecorder(frames=render) if record else None
    result, _ = harness_episode(
        sim_cfg, human_cfg, TrialSpec(0, direction, int(seed)),
        lambda env: ScriptedAgent.at_fixed_gains(controller, env, gains), recorder, render)
    meta = {
        "direction": direction,
        "stiffness_profile": profile_name,
        "seed": int(seed),
        "human_model": result.details["human_model"],
        "controller": controller,
        "success": bool(result.success),
        "failure_reason": result.failure_reason,
        "box_displacement": result.box_displacement,
        "box_perpendicular": result.box_perpendicular,
        "peak_abs_external_torque": result.peak_abs_external_torque,
        "duration_s": result.duration_s,
        "wall_time_s": time.perf_counter() - started,
        "length": result.steps,
        "committed_direction": result.details["committed_direction"],
        "human_params": result.details["human_params"],
    }
    return (recorder.episode_arrays() if recorder is not None else {}), meta


def scripted_eval_trial(spec: TrialSpec, settings: dict[str, Any]) -> tuple[TrialResult, dict]:
    """An eval trial of a scripted controller (``+exp=expert policy=expert|hold|wrong``)."""
    recorder = EpisodeRecorder(frames=bool(settings["save_frames"]))  # the measures read it
    result, _ = harness_episode(
        settings["sim"], settings["human"], spec,
        lambda env: ScriptedAgent.at_fixed_gains(settings["policy"], env, settings["gains"]),
        recorder, render=settings["save_frames"])
    return result, (recorder.trace_arrays() if settings["save_frames"] else {})


class RuntimeSampler:
    """A ``PolicyRuntime``'s ``sample_fn(observation) -> (M[+1], K+1, d_a)``: the policy's chunks
    for the step's ``Observation`` (image, tau_ext, and the measured q and torque change for a
    policy that reads them).

    controller: the resolved controller mapping (num_samples, execute).
    """

    def __init__(self, policy, controller: dict[str, Any], generator) -> None:
        self.policy = policy
        self.num_samples = int(controller["num_samples"])
        self.prior_mean_first = controller["execute"] == "prior_mean"
        self.generator = generator

    def __call__(self, observation: Observation) -> np.ndarray:
        return self.policy.sample(observation.image, observation.external_torque,
                                  num_samples=self.num_samples, generator=self.generator,
                                  joint_position=observation.joint_position,
                                  torque_change=observation.torque_change,
                                  prior_mean_first=self.prior_mean_first)


def policy_agent(policy, seed: int, settings: dict[str, Any], joint_lower: np.ndarray,
                 joint_upper: np.ndarray) -> FaultInjectingAgent:
    """``PolicyRuntime`` for a learned policy, behind the eval's fault overlay.

    settings: controller (resolved mapping), calibration ({sigma_min, sigma_max} or None),
    faults (``eval.faults``), and the `latency_settings` keys.
    """
    import torch

    from pact.control.runtime import PolicyRuntime, RuntimeConfig
    from pact.control.stiffness import gain_controller_from_config
    from pact.experiment.faults import FaultInjector

    controller = settings["controller"]
    calibration = settings["calibration"] or {}
    gains = gain_controller_from_config(controller, calibration.get("sigma_min"),
                                        calibration.get("sigma_max"))
    injector = FaultInjector(settings["faults"], seed=seed)
    sampler = RuntimeSampler(policy, controller, torch.Generator().manual_seed(int(seed)))
    runtime = PolicyRuntime(
        injector.wrap_sample_fn(sampler), policy.denormalize, gains, joint_lower, joint_upper,
        RuntimeConfig.from_settings(controller, settings),
    )
    return FaultInjectingAgent(runtime, injector)


def run_policy_trial(policy, spec: TrialSpec, settings: dict[str, Any]
                     ) -> tuple[TrialResult, dict[str, np.ndarray]]:
    """One closed-loop trial of a learned policy -> (result, trace arrays).

    settings: sim, human (resolved mappings), save_frames, and what ``policy_agent`` reads.
    """
    def make_agent(env):
        agent = policy_agent(policy, spec.seed, settings, env.joint_lower, env.joint_upper)
        # eval.phase_oracle (privileged): the policy's targets at gains from the true phase.
        return PhaseOracleGains(agent, env) if settings.get("phase_oracle") else agent

    recorder = EpisodeRecorder(frames=bool(settings["save_frames"]))
    result, _ = harness_episode(settings["sim"], settings["human"], spec, make_agent, recorder,
                                render=True)
    return result, recorder.trace_arrays()
