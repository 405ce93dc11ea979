"""Simulation speed: 500 Hz physics ticks per second in contact, and whole trials in real time.

- ``contact``: an expert trial without a camera; every ``World.tick`` (impedance torque, partner
  force, physics step, tau_ext estimate) is timed while the box is carried (phases LIFT to HOLD:
  box squeezed between pad and palm).
- ``scripted_trial``: a whole expert trial with the camera rendered at 30 Hz.
- ``policy_trial``: a whole evaluation trial of a random-init policy through
  ``pact.experiment.trials.run_policy_trial`` (rendering at 30 Hz, M samples every 4 steps, the
  adaptive loop). Its action statistics centre the policy's chunks on the home pose (std 0.01 rad),
  so the arm holds still rather than flailing into the torque reflex.

Real-time factor = simulated seconds / wall seconds (> 1: faster than real time).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pact.benchmarks.timing import summarise

HOLD_STD_RAD = 0.01  # a random-init policy's chunks spread this little around the home pose


def _timed(function: Callable, log: list[float]) -> Callable:
    """``function`` that appends its wall duration (s) to ``log`` on every call."""

    def wrapper(*args, **kwargs):
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            log.append(time.perf_counter() - start)

    return wrapper


def _carry_phases() -> set[int]:
    from sim.task import Phase

    return {int(Phase.LIFT), int(Phase.PAUSE), int(Phase.DETERMINATION), int(Phase.TRANSPORT),
            int(Phase.HOLD)}


def _expert_trial(sim_cfg: dict, human_cfg: dict, direction: str, seed: int, render: bool
                  ) -> dict[str, Any]:
    """An expert trial through the episode runner, instrumented: per-tick, per-step and
    per-frame wall times (``World.tick`` and ``World.render`` timed on this world only)."""
    from pact.common.results import TrialSpec
    from pact.control.loop import run_episode
    from pact.experiment.agents import ScriptedAgent
    from sim.env import TransportEnv

    started = time.perf_counter()
    env = TransportEnv(sim_cfg, human_cfg, render=render)
    tick_log: list[float] = []
    render_log: list[float] = []
    carry_ticks: list[float] = []
    carry = _carry_phases()
    timing = {"renderer": None, "step_started": 0.0, "first_tick": 0, "carry_step_s": 0.0,
              "carry_step_ticks": 0}
    reset = env.reset

    def instrumented_reset(**kwargs):
        out = reset(**kwargs)
        world = env.world
        world.tick = _timed(world.tick, tick_log)  # instance attribute: this world only
        if render:
            world.render = _timed(world.render, render_log)
        timing["renderer"] = world.camera.renderer_name if world.camera is not None else None
        return out

    def after_ticks(step: int, info: dict, command) -> None:
        # Called after the step's ticks, before end_step: the ticks since the last call.
        ticks = tick_log[timing["first_tick"]:]
        if int(info["phase"]) in carry:
            carry_ticks.extend(ticks)
            # run_step as a whole: gains, q_d interpolation, ticks (not the agent's act)
            timing["carry_step_s"] += time.perf_counter() - timing["step_started"]
            timing["carry_step_ticks"] += len(ticks)
        timing["first_tick"] = len(tick_log)

    env.reset = instrumented_reset
    try:
        agent = ScriptedAgent.at_fixed_gains("expert", env, "high")
        act = agent.act

        def timed_act(step, obs):
            target = act(step, obs)
            timing["step_started"] = time.perf_counter()
            return target

        agent.act = timed_act
        trial = run_episode(env, agent, TrialSpec(0, direction, seed), on_step=after_ticks)
        result = {
            "wall_s": time.perf_counter() - started, "sim_s": trial.duration_s,
            "steps": trial.steps, "ticks": len(tick_log), "success": bool(trial.success),
            "failure_reason": trial.failure_reason, "carry_ticks": carry_ticks,
            "carry_step_s": timing["carry_step_s"],
            "carry_step_ticks": timing["carry_step_ticks"],
            "render_s": render_log, "renderer": timing["renderer"],
        }
    finally:
        env.close()
    return result


def bench_contact(sim_cfg: dict, human_cfg: dict, seed: int, direction: str = "right"
                  ) -> dict[str, Any]:
    trial = _expert_trial(sim_cfg, human_cfg, direction, seed, render=False)
    ticks = trial["carry_ticks"]
    if not ticks:
        raise RuntimeError(f"the expert trial (seed {seed}, {direction}) ended after "
                           f"{trial['steps']} steps, before the carry phase: nothing to time")
    tick_us = summarise(ticks, scale=1e6, unit="us")
    return {
        "direction": direction, "seed": seed, "carry_ticks": len(ticks),
        "world_tick_us": tick_us,
        "ticks_per_s": 1e6 / tick_us["median"],  # from the median tick
        "ticks_per_s_mean": len(ticks) / float(np.sum(ticks)),
        # pact.control.loop.run_step over the same steps: gains, q_d interpolation, ticks.
        "loop_ticks_per_s": trial["carry_step_ticks"] / trial["carry_step_s"],
        "realtime_budget_ticks_per_s": float(sim_cfg.get("control_hz", 500)),
        "trial_success": trial["success"], "trial_failure_reason": trial["failure_reason"],
    }


def bench_scripted_trial(sim_cfg: dict, human_cfg: dict, seed: int, direction: str = "right"
                         ) -> dict[str, Any]:
    trial = _expert_trial(sim_cfg, human_cfg, direction, seed, render=True)
    render = trial["render_s"]
    return {
        "direction": direction, "seed": seed, "steps": trial["steps"], "sim_s": trial["sim_s"],
        "wall_s": trial["wall_s"], "realtime_factor": trial["sim_s"] / trial["wall_s"],
        "frames": len(render), "render_ms": summarise(render) if render else None,
        "render_share": float(np.sum(render)) / trial["wall_s"] if render else 0.0,
        "camera": [int(sim_cfg["camera"]["height"]), int(sim_cfg["camera"]["width"])],
        "renderer": trial["renderer"],
        "success": trial["success"], "failure_reason": trial["failure_reason"],
    }


def bench_policy_trial(sim_cfg: dict, human_cfg: dict, controller_cfg: dict,
                       model: dict[str, Any], seed: int, direction: str = "right"
                       ) -> dict[str, Any]:
    from pact.benchmarks.sizes import describe, model_config, random_policy, unit_stats
    from pact.common.results import TrialSpec
    from pact.experiment.trials import run_policy_trial

    config = model_config(model, "cvae")
    home_q = np.asarray(sim_cfg["robot"]["home_q"], dtype=float)
    policy = random_policy(config, stats=unit_stats(config, home_q, HOLD_STD_RAD))
    settings = {"controller": controller_cfg, "calibration": None, "sim": sim_cfg,
                "human": human_cfg, "faults": {}, "delay_by_latency": False,
                "save_frames": False}
    started = time.perf_counter()
    trial, _ = run_policy_trial(policy, TrialSpec(0, direction, seed), settings)
    wall = time.perf_counter() - started
    latencies = trial.latencies_ms
    inference_s = float(np.sum(latencies)) / 1e3
    return {
        "direction": direction, "seed": seed, "model": describe(config),
        "steps": trial.steps, "sim_s": trial.duration_s, "wall_s": wall,
        "realtime_factor": trial.duration_s / wall,
        "inference_events": len(latencies),
        "inference_ms": summarise(latencies, scale=1.0) if latencies else None,
        "inference_share": inference_s / wall,
        "num_samples": int(controller_cfg["num_samples"]),
        "inference_every": int(controller_cfg["inference_every"]),
        # A random-init policy does not carry the box, so the trial may end early (drop):
        # the factor is over the steps it ran.
        "success": trial.success, "failure_reason": trial.failure_reason,
        "events": trial.events,
    }


def bench_simulation(sim_cfg: dict, human_cfg: dict, controller_cfg: dict, model: dict,
                     seed: int) -> dict[str, Any]:
    return {
        "contact": bench_contact(sim_cfg, human_cfg, seed),
        "scripted_trial": bench_scripted_trial(sim_cfg, human_cfg, seed),
        "policy_trial": bench_policy_trial(sim_cfg, human_cfg, controller_cfg, model, seed),
    }
