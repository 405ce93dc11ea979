"""``python -m pact.eval +exp=proposed|ablation|factr|expert``: closed-loop trials in the harness.

Protocol (paper): trials in a right, forward, left, backward cycle, ``eval.trials_per_direction``
per direction, a fresh partner draw per trial from the named human model, and the same trial
seeds for every condition, so each condition meets the same partners.

- Learned policies (``policy=<dir>``, default: the preset's trained policy of ``model.kind``):
  :class:`pact.control.runtime.PolicyRuntime` runs the paper's loop (M samples every 4 steps,
  temporal ensembling, 12-step dispatch, 500 Hz gains from ``controller``). Proposed reads
  sigma_min / sigma_max from ``calibration.json`` beside the policy.
- Scripted policies (``+exp=expert policy=expert|hold|wrong``) run
``pact.experiment.agents.ScriptedAgent``.

Every trial is one ``pact.control.loop.run_episode`` call (``pact.experiment.trials``).

Each finished trial is written at once to ``trials/trial_NNN.json`` (+ its trace), so a killed
eval re-run skips what is done; ``results.json`` and ``results.md`` summarise the run.
"""

from __future__ import annotations

import logging
import multiprocessing
import time
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from pact.common.errors import PactError
from pact.common.layout import (
    RESULTS_MD_NAME,
    RESULTS_NAME,
    TRIALS_DIRNAME,
    eval_dir,
    exported_policy,
    multirun_job_dir,
    policy_fingerprint,
    preset_label,
    resolve_policy_path,
    trace_name,
    trial_name,
)
from pact.common.results import EvalResults, TrialResult, TrialSpec
from pact.common.utils import (
    atomic_write_json,
    atomic_write_text,
    config_hash,
    git_commit,
    read_json,
    to_container,
)
from pact.control.runtime_config import LATENCY_EXTRAS, latency_settings
from pact.experiment.faults import PROBABILITY_KEYS
from pact.experiment.protocol import trial_plan

log = logging.getLogger(__name__)
SCRIPTED_POLICIES = ("expert", "hold", "wrong")


def output_dir_of(cfg: DictConfig) -> Path:
    """A multirun job writes into its own Hydra sub-directory; a single run into the layout."""
    return multirun_job_dir() or eval_dir(cfg)


# --------------------------------------------------------------------------- workers
_WORKER: dict[str, Any] = {}


def _init_worker(settings: dict[str, Any]) -> None:
    import torch

    torch.set_num_threads(1)
    _WORKER["settings"] = settings
    if settings["policy_path"] is not None:
        from pact.model import load_policy

        controller = settings["controller"]
        runtime = str(controller["inference_runtime"])  # never auto: _settings resolved it
        policy = load_policy(settings["policy_path"], runtime=runtime)
        # a graph runtime compiles here, before the first trial, not inside it
        policy.prepare(int(controller["num_samples"]), controller["execute"] == "prior_mean")
        _WORKER["policy"] = policy


def _run_one(job: dict[str, Any]) -> tuple[TrialResult, dict[str, np.ndarray]]:
    from pact.experiment.trials import run_policy_trial, scripted_eval_trial

    settings = dict(_WORKER["settings"])
    settings["save_frames"] = job["save_frames"]
    spec = TrialSpec(job["index"], job["direction"], job["seed"])
    if settings["policy_path"] is None:
        return scripted_eval_trial(spec, settings)
    return run_policy_trial(_WORKER["policy"], spec, settings)


# --------------------------------------------------------------------------- the stage
def _settings(cfg: DictConfig) -> dict[str, Any]:
    scripted = str(cfg.policy) in SCRIPTED_POLICIES
    settings: dict[str, Any] = {
        "sim": to_container(cfg.sim), "human": to_container(cfg.human),
        "controller": to_container(cfg.controller), "faults": to_container(cfg.eval.faults),
        **latency_settings(cfg.eval), "calibration": None,
        "phase_oracle": bool(cfg.eval.phase_oracle),
        "policy": str(cfg.policy) if scripted else None, "policy_path": None, "gains": None,
    }
    if scripted:
        if any(settings["faults"].get(key, 0) for key in PROBABILITY_KEYS):
            # The faults act on the policy runtime's inputs; the scripted controller runs
            # without it, so its results would silently be fault-free.
            raise PactError(f"eval.faults={settings['faults']} applies to learned policies "
                            f"only; policy={cfg.policy} runs the scripted controller without "
                            "the policy runtime. Drop eval.faults (eval=default) or pass "
                            "policy=<exported policy dir>")
        if cfg.controller.kind != "fixed":
            raise PactError(f"policy={cfg.policy} runs at fixed gains; pick "
                            "controller=fixed_low|fixed_medium|fixed_high (or +exp=expert)")
        gains = cfg.controller.gains
        settings["gains"] = {"name": str(gains.name), "K": list(gains.k), "D": list(gains.d)}
        return settings
    policy_path = resolve_policy_path(cfg)
    exported_policy(policy_path)
    from pact.model import load_policy

    try:
        # Load once here: a bad file is one clear error, not an exception in every worker's
        # initializer (a Pool re-spawns a worker whose initializer fails, for ever).
        policy = load_policy(policy_path)
    except (OSError, ValueError) as err:
        raise PactError(str(err)) from None
    settings["policy_path"] = str(policy_path)
    controller = settings["controller"]
    if controller.get("inference_runtime", "auto") == "auto":  # resolved once, before hashing
        runtime, why = resolved_runtime(policy, controller, policy_fingerprint(policy_path))
        controller["inference_runtime"] = runtime
        settings["inference_runtime_choice"] = why
    from pact.common.thresholds import policy_thresholds

    settings["calibration"] = policy_thresholds(policy_path, cfg)
    return settings


_PRINTED_CHOICES: set[tuple[str, str]] = set()


def resolved_runtime(policy, controller: dict[str, Any], key: Any) -> tuple[str, str]:
    """controller.inference_runtime=auto for ``policy`` (pact.model.graph.choose_runtime),
    printed the first time this process makes each choice."""
    from pact.model.graph import choose_runtime

    runtime, why = choose_runtime(policy, int(controller["num_samples"]),
                                  controller["execute"] == "prior_mean", key=key)
    if (str(key), runtime) not in _PRINTED_CHOICES:
        _PRINTED_CHOICES.add((str(key), runtime))
        print(f"sampling on {runtime} ({why})", flush=True)
    return runtime, why


def _policy_fingerprint(settings: dict[str, Any]) -> Any:
    if settings["policy_path"] is None:
        return settings["policy"]
    return policy_fingerprint(settings["policy_path"])


def eval_hash(settings: dict[str, Any]) -> str:
    """What decides the trials' outcomes (the trial seeds are checked per trial)."""
    controller = dict(settings["controller"])
    latency = {k: settings[k] for k in LATENCY_EXTRAS if k in settings}  # harness v4
    # torch hashes as before the option existed; a scripted policy samples nothing
    if controller.get("inference_runtime") == "torch" or settings["policy_path"] is None:
        controller.pop("inference_runtime", None)
    return config_hash(settings["sim"], settings["human"], controller,
                       settings["faults"], settings["calibration"], settings["delay_by_latency"],
                       settings.get("inference_latency_s"),
                       _policy_fingerprint(settings), settings["gains"], settings["policy"],
                       *(["phase_oracle"] if settings.get("phase_oracle") else []),
                       *([latency] if latency else []))


def up_to_date(cfg: DictConfig) -> bool:
    """results.json holds every planned trial, run under this config."""
    path = output_dir_of(cfg) / RESULTS_NAME
    if not path.is_file():
        return False
    try:
        digest = eval_hash(_settings(cfg))
    except PactError:
        return False
    results = read_json(path, "eval results")
    planned = [(s["index"], s["seed"]) for s in trial_plan(cfg)]
    done = [(t.get("index"), t.get("seed")) for t in results.get("trials", [])]
    return results.get("config_hash") == digest and done == planned


def run(cfg: DictConfig) -> Path:
    settings = _settings(cfg)
    out_dir = output_dir_of(cfg)
    (out_dir / TRIALS_DIRNAME).mkdir(parents=True, exist_ok=True)
    digest = eval_hash(settings)
    plan = trial_plan(cfg)
    first_of_direction = {d: min(s["index"] for s in plan if s["direction"] == d)
                          for d in cfg.eval.directions}
    done: dict[int, TrialResult] = {}
    todo = []
    for spec in plan:
        path = out_dir / trial_name(spec["index"])
        if path.exists():
            trial = TrialResult.from_json(read_json(path, "trial record"), path)
            if trial.config_hash == digest and trial.seed == spec["seed"]:
                done[spec["index"]] = trial
                continue
        save_frames = bool(cfg.eval.render) and spec["index"] == first_of_direction[
            spec["direction"]]
        todo.append({**spec, "save_frames": save_frames})
    log.info("eval %s: %d trials planned, %d already done", cfg.exp_name, len(plan), len(done))

    started = time.perf_counter()
    for trial, trace in _map_trials(todo, settings, int(cfg.eval.num_workers)):
        trial.config_hash = digest
        if trace and cfg.eval.save_traces:
            trace_path = out_dir / trace_name(trial.index)
            trace_path.parent.mkdir(exist_ok=True)
            tmp = trace_path.with_name(f".{trace_path.stem}.tmp.npz")
            np.savez_compressed(tmp, **trace)
            tmp.replace(trace_path)
            trial.trace = trace_name(trial.index)
        atomic_write_json(out_dir / trial_name(trial.index), trial.to_json())
        done[trial.index] = trial
        status = "success" if trial.success else trial.failure_reason
        print(f"[{len(done)}/{len(plan)}] trial {trial.index} {trial.direction:8s} "
              f"seed {trial.seed}: {status}  (box {trial.box_displacement:+.3f} m, "
              f"peak |tau_ext| {max(trial.peak_abs_external_torque):.1f} N m)", flush=True)

    results = EvalResults(str(cfg.exp_name), [done[s["index"]] for s in plan],
                          list(cfg.eval.directions), meta={
        "preset": preset_label(cfg),
        "policy": settings["policy_path"] or settings["policy"],
        "controller": settings["controller"], "calibration": settings["calibration"],
        "inference_runtime": settings["controller"].get("inference_runtime"),
        "inference_runtime_choice": settings.get("inference_runtime_choice"),
        "human_model": str(cfg.human.name), "faults": settings["faults"],
        "seed": int(cfg.seed), "config_hash": digest, "commit": git_commit(),
        "wall_s_this_run": time.perf_counter() - started,
    })
    atomic_write_json(out_dir / RESULTS_NAME, results.to_json())
    atomic_write_text(out_dir / RESULTS_MD_NAME, results_markdown(results))
    print(results_markdown(results))
    print(f"results: {out_dir / RESULTS_NAME}")
    return out_dir


def _map_trials(todo: list[dict[str, Any]], settings: dict[str, Any], workers: int):
    if not todo:
        return
    if workers <= 1:
        _init_worker(settings)
        for job in todo:
            yield _run_one(job)
        return
    context = multiprocessing.get_context("spawn")
    with context.Pool(min(workers, len(todo)), initializer=_init_worker,
                      initargs=(settings,)) as pool:
        yield from pool.imap(_run_one, todo)


def results_markdown(results: EvalResults) -> str:
    summary = results.summary()
    directions = list(summary.by_direction)
    header = "| condition | " + " | ".join(directions) + " | average | Wilson 95 % |"
    rule = "|---" * (len(directions) + 3) + "|"
    cells = [count.fraction() for count in summary.by_direction.values()]
    lo, hi = summary.average.wilson95
    row = (f"| {results.exp_name} | " + " | ".join(cells)
           + f" | {summary.average.rate:.2f} | [{lo:.2f}, {hi:.2f}] |")
    reasons = ", ".join(f"{k}: {v}" for k, v in sorted(summary.failure_reasons.items()))
    return "\n".join([header, rule, row, "", f"failures: {reasons or 'none'}", ""])
