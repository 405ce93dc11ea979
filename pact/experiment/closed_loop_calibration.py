"""``calibrate.mode=closed_loop``: sigma_min / sigma_max from the CVAE policy's own trials.

The paper calibrates offline: it replays validation demonstrations and takes the spread the policy
shows on the expert's states. In closed loop the policy visits other states (and at low gains the
arm deflects, which feeds back), so on harness v1 sigma_norm stayed near 0.78 through transport,
above the offline sigma_max (issue 15). This mode runs ``calibrate.num_episodes`` harness trials
of the policy itself at fixed medium gains (the Ablation condition's, so the thresholds do not
depend on the thresholds), on seeds ``calibrate.seed_offset + 1000 seed + i`` that must be
disjoint from the demonstrations' and the evaluation's (checked), and applies the paper's rule to
their sigma_EMA traces: the mean of per-trial minima and maxima, less the 10 % / 40 % margins.
Besides the traces it records per-phase statistics of sigma_EMA (the harness's phase labels),
so the report can show where the spread rises.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from omegaconf import DictConfig

from pact.common.errors import PactError
from pact.common.utils import to_container


def closed_loop_seeds(cfg: DictConfig) -> list[int]:
    """The trials' partner seeds, checked disjoint from the eval plan and the store's seeds."""
    from pact.data import read_manifest, store_dir_of
    from pact.experiment.protocol import trial_plan

    count = int(cfg.calibrate.num_episodes)
    base = int(cfg.calibrate.seed_offset) + 1000 * int(cfg.seed)
    seeds = [base + i for i in range(count)]
    evaluation = {int(t["seed"]) for t in trial_plan(cfg)}
    demonstrations = {int(e["seed"]) for e in read_manifest(store_dir_of(cfg))["episodes"]}
    for name, used in (("eval", evaluation), ("demonstration", demonstrations)):
        clash = sorted(set(seeds) & used)
        if clash:
            raise PactError(f"calibrate.seed_offset={cfg.calibrate.seed_offset}: closed-loop "
                            f"calibration seeds {clash[:3]} are also {name} seeds; pick an "
                            "offset whose range is unused")
    return seeds


def fixed_medium_controller(adaptive: dict[str, Any]) -> dict[str, Any]:
    """The adaptive controller's signal and loop settings at Table I's medium gains."""
    from pact.control.profiles import MEDIUM_D, MEDIUM_K

    return {**adaptive, "kind": "fixed", "name": "fixed_medium",
            "gains": {"k": MEDIUM_K.tolist(), "d": MEDIUM_D.tolist()},
            "fail_safe": adaptive["low"]}


def closed_loop_traces(cfg: DictConfig, policy) -> tuple[dict[str, list[float]], dict[str, Any]]:
    """{trial name: sigma_EMA after each applied result} and {per_phase, trials} extras."""
    from pact.common.results import TrialSpec
    from pact.control.runtime_config import latency_settings
    from pact.experiment.trials import harness_episode, policy_agent
    from sim.task import Phase

    settings = {"sim": to_container(cfg.sim), "human": to_container(cfg.human),
                "controller": fixed_medium_controller(to_container(cfg.controller)),
                "faults": {}, "calibration": None, "save_frames": False,
                **latency_settings(cfg.eval)}
    directions = list(cfg.eval.directions)
    traces: dict[str, list[float]] = {}
    by_phase: dict[str, list[float]] = {p.name.lower(): [] for p in Phase}
    trials = []
    for i, seed in enumerate(closed_loop_seeds(cfg)):
        spec = TrialSpec(i, directions[i % len(directions)], seed)
        holder: dict[str, Any] = {}
        trace: list[float] = []

        def make_agent(env, spec=spec, holder=holder):
            holder["agent"] = policy_agent(policy, spec.seed, settings, env.joint_lower,
                                           env.joint_upper)
            return holder["agent"]

        class _SignalProbe:  # the recorder slot: after each step, the signal if it moved
            def add(self, obs, info, command, holder=holder, trace=trace) -> None:
                runtime = holder["agent"].runtime
                if runtime.log[-1].applied_from_step is not None:
                    value = float(runtime.gain_controller.signal.sigma_ema)
                    trace.append(value)
                    by_phase[Phase(int(info["phase"])).name.lower()].append(value)

        result, _ = harness_episode(settings["sim"], settings["human"], spec, make_agent,
                                    _SignalProbe(), render=True)
        name = f"closed_loop_{i:03d}_{spec.direction}_{seed}"
        traces[name] = trace
        trials.append({"name": name, "success": result.success,
                       "failure_reason": result.failure_reason})
    per_phase = {phase: {"count": len(v), "median": float(np.median(v)),
                         "min": float(np.min(v)), "max": float(np.max(v))}
                 for phase, v in by_phase.items() if v}
    return traces, {"per_phase": per_phase, "trials": trials}
