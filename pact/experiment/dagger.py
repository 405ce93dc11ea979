"""DAgger relabelling (Ross, Gordon & Bagnell, AISTATS 2011): a learned policy drives, the
scripted expert labels every step. Issue 15's fix for the closed-loop gap (cause 5: the policy
visits states the expert's demonstrations never show, and compounds its errors there).

``python -m pact.collect data.name=<new store> data.dagger.policy=<policy dir>`` records a store
with the expert store's plan (stiffness x direction x trials), but each episode is a rollout of
the policy through ``PolicyRuntime`` at the plan's fixed Table I profile. At every 30 Hz step the
expert (``sim.expert.ScriptedController``, a feedback controller: it reads q, tau_ext, the box's
start pose and its own kinematics, never the partner's direction) computes the target it would
command from the state the policy reached; that target is the episode's ``joint_target``, the
label training reads. What the policy commanded is kept beside it as ``executed_target``.
A chunk label at step t is then the expert's targets at t .. t+k along the policy's own
trajectory: where the expert would have put the robot at each state the policy led it to.

Train on both stores with ``data.aggregate=[<dagger store>]`` (pact.data.datamodule).

Choices, and why:
- The expert's plan follows the measured state (``data.dagger.follow_measured``, default on;
  ``sim.expert``): DAgger needs the expert's action *at the visited state*, and the scripted
  expert keeps plan state of its own (its travel along the lead, its IK warm start). Without
  re-anchoring, measured on the first round (issue 15): the labels sat 5-15 cm (Cartesian) from
  the visited pad in determination and transport, against 1-3 cm in the demonstrations, because
  the policy had already carried the box where the expert's slower integrator had not; trained
  on them the policy pulled the box back and dropped it (phase oracle 25/60, 22 drops).
- beta = 0 (the policy alone drives): the expert store is DAgger's first round (beta_1 = 1);
  Ross et al. report that beta_i = I(i = 1) works as well as a decaying mixture, and mixing
  per step would interleave two plans inside one ensembled chunk.
- A rollout is kept whatever its outcome: the states where the policy fails are the ones whose
  labels it lacks. The episode's ``success`` is the rollout's, honestly. It is re-run with the
  next attempt seed (``data.max_reseeds``, as a failed demonstration is) when the expert
  committed to another direction than the partner's, or to none: then its labels carry the box
  the wrong way or nowhere. Measured on round 1: the expert misread 7 of 35 policy-driven
  rollouts (4 of them right read as forward), where it reads every one it drives itself. This
  is the demonstrations' success filter applied to the labels, and like it, it reads the
  trial's instructed direction, which no policy ever sees.
- The gains are the plan's fixed profiles (low, high), the ones the demonstrations were
  recorded at, so the relabelled states cover both compliances, as the expert store does.
- Fresh partners: each round (``data.dagger.round``) draws its own trial seeds
  (``dagger_profile_key``), disjoint from the expert store's and from every other round's.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from pact.control.runtime_config import LATENCY_EXTRAS


def dagger_profile_key(stiffness: str, round_number: int) -> str:
    """The name a DAgger round's trial seeds are derived from (``trial_seed``'s stiffness key):
    another key than the expert store's ``stiffness``, so the partners are fresh draws."""
    return f"dagger{int(round_number)}/{stiffness}"


def fixed_controller(base: Mapping[str, Any], gains: Mapping[str, Any]) -> dict[str, Any]:
    """The runtime's controller mapping for a rollout at fixed ``gains`` ({K, D[, name]}).

    base: the run's resolved ``controller`` (its sampling, execution, ensembling and safety
    settings are kept: the rollout runs the policy as eval does); only the gains become fixed.
    """
    from pact.control.config import profile_config

    drop = ("alpha0", "low", "high", "hysteresis_low", "alpha_map")
    name = str(gains.get("name", "custom"))
    mapping = {k: v for k, v in dict(base).items() if k not in drop}
    fail_safe = profile_config("low")
    mapping.update({
        "name": f"fixed_{name}", "kind": "fixed", "signal": "action_deviation",
        "gains": {"name": name, "k": list(gains["K"]), "d": list(gains["D"])},
        "fail_safe": {"name": fail_safe.name, "k": list(fail_safe.k), "d": list(fail_safe.d)},
    })
    return mapping


class ExpertLabelledAgent:
    """``driver``'s targets and gains drive the robot; ``expert`` labels each step.

    Both see the same observation; the expert's ``act`` changes nothing in the world (its
    kinematics are pure computation), so the rollout is the driver's alone.
    ``labels()`` -> (T, 7): the expert's target at each step.
    """

    def __init__(self, driver, expert) -> None:
        self.driver = driver
        self.expert = expert
        self._labels: list[np.ndarray] = []

    def reset(self, obs: Mapping[str, Any]) -> None:
        self.driver.reset(obs)
        self.expert.reset(obs)
        self._labels = []

    def act(self, step: int, obs: Mapping[str, Any]) -> np.ndarray:
        label = np.asarray(self.expert.act(step, obs), dtype=float)
        if label.shape != (7,) or not np.all(np.isfinite(label)):
            raise ValueError(f"expert label at step {step} must be 7 finite joint positions, "
                             f"got {label!r}")
        self._labels.append(label)
        return self.driver.act(step, obs)

    def gains(self, tick: int) -> tuple[np.ndarray, np.ndarray]:
        return self.driver.gains(tick)

    def signal(self) -> tuple[float, float]:
        return self.driver.signal()

    def labels(self) -> np.ndarray:
        return np.stack(self._labels).astype(np.float32)

    def summary(self) -> dict[str, Any]:
        summary = dict(self.driver.summary())
        expert = self.expert.summary().get("details", {})
        summary["details"] = {**summary.get("details", {}),
                              "expert_committed_direction": expert.get("committed_direction")}
        return summary


@functools.lru_cache(maxsize=2)
def _policy(policy_dir: str):
    """One loaded policy per worker process (collect's workers run many trials each)."""
    import torch

    from pact.model import load_policy

    torch.set_num_threads(1)  # measured: one torch thread beats two on the shared cores
    return load_policy(policy_dir)


def run_relabelled_trial(sim_cfg: dict, human_cfg: dict, direction: str, gains: Any, seed: int,
                         controller: str = "expert", record: bool = True, render: bool = True,
                         *, dagger: Mapping[str, Any]) -> tuple[dict[str, np.ndarray], dict]:
    """One DAgger episode -> (record, meta), with ``pact.experiment.trials.run_scripted_trial``'s
    contract.

    dagger: ``collection_plan.dagger_options``' mapping (policy, controller, delay_by_latency,
        inference_latency_s, follow_measured).
    gains: the plan's profile {K, D}; controller: who labels.
    record: joint_target = the expert's labels; executed_target = what the policy commanded.
    meta: success / failure_reason of the policy's rollout, plus the expert's committed direction.
    """
    from pact.common.results import TrialSpec
    from pact.control.recorder import EpisodeRecorder
    from pact.experiment.agents import ScriptedAgent, resolve_gains
    from pact.experiment.trials import harness_episode, policy_agent

    profile_name, k_gains, d_gains = resolve_gains(gains)
    policy = _policy(str(dagger["policy"]))
    settings = {
        "controller": fixed_controller(dagger["controller"], {"name": profile_name,
                                                              "K": k_gains, "D": d_gains}),
        "calibration": None, "faults": {},
        "delay_by_latency": bool(dagger["delay_by_latency"]),
        **{k: dagger[k] for k in ("inference_latency_s", *LATENCY_EXTRAS) if k in dagger},
    }
    agents: list[ExpertLabelledAgent] = []

    def make_agent(env):
        driver = policy_agent(policy, int(seed), settings, env.joint_lower, env.joint_upper)
        agents.append(ExpertLabelledAgent(driver, ScriptedAgent.at_fixed_gains(
            controller, env, gains, follow_measured=bool(dagger["follow_measured"]))))
        return agents[-1]

    recorder = EpisodeRecorder(frames=render) if record else None
    result, _ = harness_episode(sim_cfg, human_cfg, TrialSpec(0, direction, int(seed)),
                                make_agent, recorder, render)
    arrays: dict[str, np.ndarray] = {}
    if recorder is not None:
        arrays = recorder.episode_arrays()
        arrays["executed_target"] = arrays["joint_target"]
        arrays["joint_target"] = agents[-1].labels()
    details = result.details
    meta = {
        "direction": direction, "stiffness_profile": profile_name, "seed": int(seed),
        "human_model": details.get("human_model", "unknown"), "controller": controller,
        "labelled_by": controller, "driven_by": str(dagger["policy"]),
        "success": bool(result.success), "failure_reason": result.failure_reason,
        "box_displacement": result.box_displacement,
        "box_perpendicular": result.box_perpendicular,
        "peak_abs_external_torque": result.peak_abs_external_torque,
        "duration_s": result.duration_s, "length": result.steps,
        "expert_committed_direction": details.get("expert_committed_direction"),
        "labels_valid": details.get("expert_committed_direction") == direction,
        "rejected_because": f"expert_read_{details.get('expert_committed_direction')}",
        "human_params": details.get("human_params"),
    }
    return arrays, meta


def driving_policy_dir(cfg) -> Path | None:
    """``data.dagger.policy`` as a directory (None: an expert store). ``auto``: the preset's
    trained policy of ``model.kind`` under ``paths.runs_dir`` (``pact.common.layout.policy_dir``),
    so a DAgger round can name the previous round's runs folder instead of a path."""
    from pact.common.layout import policy_dir

    dagger = cfg.data.get("dagger")
    if dagger is None or dagger.get("policy") in (None, ""):
        return None
    if str(dagger.policy) == "auto":
        return policy_dir(cfg)
    return Path(str(dagger.policy)).expanduser().resolve()


def check_policy_dir(policy_dir: str, key: str = "data.dagger.policy") -> str:
    """The training record's config hash of an exported policy (what a DAgger store depends on)."""
    from pact.common.layout import exported_policy, policy_fingerprint

    exported_policy(policy_dir, key)
    return policy_fingerprint(policy_dir)  # as given: a hand-made policy's stores keep their hash
