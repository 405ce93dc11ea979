"""``python -m pact.eval +exp=proposed|ablation|factr|expert``: closed-loop trials in the harness.

Protocol (paper): trials in a right, forward, left, backward cycle, ``eval.trials_per_direction``
per direction, a fresh partner draw per trial from the named human model, and the same trial
seeds for every condition, so each condition meets the same partners.

- Learned policies (``policy=<dir>``, default: the preset's trained policy of ``model.kind``):
  :class:`pact.control.runtime.PolicyRuntime` runs the paper's loop (M samples every 4 steps,
  temporal ensembling, 12-step dispatch, 500 Hz gains from ``controller``). Proposed reads
  sigma_min / sigma_max from ``calibration.json`` beside the policy.
- Scripted policies (``+exp=expert policy=expert|hold|wrong``) run ``sim.rollout.run_trial``.

Each finished trial is written at once to ``trials/trial_NNN.json`` (+ its trace), so a killed
eval re-run skips what is done; ``results.json`` and ``results.md`` summarise the run.
"""

from __future__ import annotations

import logging
import multiprocessing
import time
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from pact.cli import PactError, entry_point
from pact.faults import PROBABILITY_KEYS
from pact.layout import eval_dir, multirun_job_dir, resolve_policy_path
from pact.utils import (
    atomic_write_json,
    atomic_write_text,
    config_hash,
    git_commit,
    read_json,
    to_container,
)

log = logging.getLogger(__name__)
SCRIPTED_POLICIES = ("expert", "hold", "wrong")


# --------------------------------------------------------------------------- the trial plan
def trial_plan(cfg: DictConfig) -> list[dict[str, Any]]:
    """[{index, direction, seed}] in the paper's cycle; seeds shared by every condition."""
    directions = list(cfg.eval.directions)
    total = int(cfg.eval.trials_per_direction) * len(directions)
    base = int(cfg.eval.seed_offset) + 1000 * int(cfg.seed)
    return [{"index": i, "direction": directions[i % len(directions)], "seed": base + i}
            for i in range(total)]


def output_dir_of(cfg: DictConfig) -> Path:
    """A multirun job writes into its own Hydra sub-directory; a single run into the layout."""
    return multirun_job_dir() or eval_dir(cfg)


# --------------------------------------------------------------------------- one learned trial
class _GainRecorder:
    """The env's per-tick gain source: asks the runtime, remembers the last K, D for the trace."""

    def __init__(self, runtime):
        self.runtime = runtime
        self.K = self.D = None

    def __call__(self, tick: int):
        self.K, self.D = self.runtime.tick()
        return self.K, self.D


def run_policy_trial(policy, spec: dict[str, Any], settings: dict[str, Any]) -> dict[str, Any]:
    """One closed-loop trial of a learned policy; returns the trial entry and its trace arrays."""
    import torch

    from pact.control.runtime import PolicyRuntime, RuntimeConfig
    from pact.control.stiffness import gain_controller_from_config
    from pact.faults import FaultInjector
    from sim.env import TransportEnv

    controller = settings["controller"]
    calibration = settings["calibration"] or {}
    env = TransportEnv(settings["sim"], settings["human"], render=True)
    try:
        obs, info = env.reset(seed=spec["seed"], options={"direction": spec["direction"],
                                                          "record": False})
        robot = env.world.robot
        gains = gain_controller_from_config(controller, calibration.get("sigma_min"),
                                            calibration.get("sigma_max"))
        injector = FaultInjector(settings["faults"], seed=spec["seed"])
        generator = torch.Generator().manual_seed(int(spec["seed"]))
        num_samples = int(controller["num_samples"])

        def sample_fn(image, torque):
            return policy.sample(image, torque, num_samples=num_samples, generator=generator)

        runtime = PolicyRuntime(
            injector.wrap_sample_fn(sample_fn), policy.denormalize, gains,
            robot.joint_lower, robot.joint_upper,
            RuntimeConfig.from_mapping(controller, delay_by_latency=settings["delay_by_latency"]),
        )
        runtime.reset(obs["joint_position"].astype(np.float64))
        gain_source = _GainRecorder(runtime)
        env.set_gain_source(gain_source)
        rows: dict[str, list] = {k: [] for k in TRACE_KEYS}
        frames: list[np.ndarray] = []
        sigma_norm = float("nan")
        step, done = 0, False
        while not done:
            image, torque = injector.observation(obs.get("image"), obs["external_torque"])
            usable_results = runtime.events["inference"]
            record = runtime.on_observation(step, image, torque,
                                            extra_delay_steps=injector.extra_delay_steps())
            injector.count_late(runtime.events["inference"] > usable_results)
            if record.applied_from_step is not None:
                sigma_norm = record.sigma_norm
            q_target = runtime.joint_target(step)
            if settings["save_frames"]:
                frames.append(obs["image"])
            obs, _, terminated, truncated, info = env.step(q_target)
            done = terminated or truncated
            box_position = np.asarray(info["box_pose"][:3], dtype=np.float64)
            for key, value in (
                ("step", step), ("phase", int(info["phase"])),
                ("external_torque", obs["external_torque"]), ("joint_position",
                                                              obs["joint_position"]),
                ("joint_target", q_target), ("sigma_norm", sigma_norm),
                ("alpha", runtime.gains.alpha), ("stiffness", gain_source.K),
                ("damping", gain_source.D), ("box_position", box_position),
                ("box_displacement", info["box_displacement"][0]),
                ("human_force", info["human_force"]),
            ):
                rows[key].append(value)
            step += 1
        trace = {k: np.asarray(v, dtype=TRACE_DTYPES.get(k, np.float32)) for k, v in rows.items()}
        if frames:
            trace["frames"] = np.stack(frames)
        along, perpendicular = info["box_displacement"]
        entry = {
            **spec,
            "success": bool(env.success),
            "failure_reason": env.failure_reason,
            "box_displacement": float(along),
            "box_perpendicular": float(perpendicular),
            "box_displacement_xyz": (box_position - env.box_start).tolist(),
            "peak_abs_external_torque": robot.peak_external_torque.astype(float).tolist(),
            "duration_s": float(env.time),
            "steps": int(env.step_index),
            "events": dict(runtime.events),
            "faults_injected": dict(injector.injected),
            "latencies_ms": [1000.0 * x for x in runtime.latencies_s],
        }
    finally:
        env.close()
    return {"entry": entry, "trace": trace}


TRACE_KEYS = ("step", "phase", "external_torque", "joint_position", "joint_target", "sigma_norm",
              "alpha", "stiffness", "damping", "box_position", "box_displacement", "human_force")
TRACE_DTYPES = {"step": np.int32, "phase": np.int8}


def run_scripted_trial(spec: dict[str, Any], settings: dict[str, Any]) -> dict[str, Any]:
    from sim.rollout import run_trial

    record, meta = run_trial(settings["sim"], settings["human"], spec["direction"],
                             settings["gains"], spec["seed"], controller=settings["policy"],
                             record=settings["save_frames"], render=settings["save_frames"])
    entry = {**spec, **{k: meta[k] for k in (
        "success", "failure_reason", "box_displacement", "box_perpendicular",
        "peak_abs_external_torque", "duration_s")}, "steps": int(meta["length"])}
    trace = {}
    if record:
        trace = {"step": np.arange(len(record["phase"]), dtype=np.int32),
                 "phase": record["phase"], "external_torque": record["external_torque"],
                 "joint_position": record["joint_position"],
                 "joint_target": record["joint_target"], "stiffness": record["stiffness"],
                 "damping": record["damping"], "box_position": record["box_pose"][:, :3],
                 "human_force": record["human_force"], "frames": record["image"]}
    return {"entry": entry, "trace": trace}


# --------------------------------------------------------------------------- workers
_WORKER: dict[str, Any] = {}


def _init_worker(settings: dict[str, Any]) -> None:
    import torch

    torch.set_num_threads(1)
    _WORKER["settings"] = settings
    if settings["policy_path"] is not None:
        from pact.model import load_policy

        _WORKER["policy"] = load_policy(settings["policy_path"])


def _run_one(spec: dict[str, Any]) -> dict[str, Any]:
    settings = dict(_WORKER["settings"])
    settings["save_frames"] = spec.pop("save_frames")
    if settings["policy_path"] is None:
        return run_scripted_trial(spec, settings)
    return run_policy_trial(_WORKER["policy"], spec, settings)


# --------------------------------------------------------------------------- the stage
def _settings(cfg: DictConfig) -> dict[str, Any]:
    scripted = str(cfg.policy) in SCRIPTED_POLICIES
    settings: dict[str, Any] = {
        "sim": to_container(cfg.sim), "human": to_container(cfg.human),
        "controller": to_container(cfg.controller), "faults": to_container(cfg.eval.faults),
        "delay_by_latency": bool(cfg.eval.delay_by_latency), "calibration": None,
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
    if not (policy_path / "config.json").is_file():
        raise PactError(f"policy {policy_path}: no exported policy there (config.json missing); "
                        "train one with python -m pact.train or pass policy=<dir>")
    from pact.model import load_policy

    try:
        # Load once here: a bad file is one clear error, not an exception in every worker's
        # initializer (a Pool re-spawns a worker whose initializer fails, for ever).
        load_policy(policy_path)
    except (OSError, ValueError) as err:
        raise PactError(str(err)) from None
    settings["policy_path"] = str(policy_path)
    from pact.calibrate import CALIBRATION_NAME, load_calibration

    if (policy_path / CALIBRATION_NAME).is_file():
        calibration = load_calibration(policy_path)
        settings["calibration"] = {k: calibration[k] for k in ("sigma_min", "sigma_max")}
    elif cfg.controller.kind == "adaptive":
        raise PactError(f"{policy_path / CALIBRATION_NAME} is missing: the adaptive controller "
                        f"needs sigma_min / sigma_max; run python -m pact.calibrate "
                        f"policy={policy_path}")
    return settings


def _policy_fingerprint(settings: dict[str, Any]) -> Any:
    if settings["policy_path"] is None:
        return settings["policy"]
    path = Path(settings["policy_path"])
    info = path / "train.json"
    return read_json(info, "training record")["config_hash"] if info.exists() else str(path)


def eval_hash(settings: dict[str, Any]) -> str:
    """What decides the trials' outcomes (the trial seeds are checked per trial)."""
    return config_hash(settings["sim"], settings["human"], settings["controller"],
                       settings["faults"], settings["calibration"], settings["delay_by_latency"],
                       _policy_fingerprint(settings), settings["gains"], settings["policy"])


def up_to_date(cfg: DictConfig) -> bool:
    """results.json holds every planned trial, run under this config."""
    path = output_dir_of(cfg) / "results.json"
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
    trials_dir = out_dir / "trials"
    trials_dir.mkdir(parents=True, exist_ok=True)
    digest = eval_hash(settings)
    plan = trial_plan(cfg)
    first_of_direction = {d: min(s["index"] for s in plan if s["direction"] == d)
                          for d in cfg.eval.directions}
    done: dict[int, dict[str, Any]] = {}
    todo = []
    for spec in plan:
        path = trials_dir / f"trial_{spec['index']:03d}.json"
        if path.exists():
            entry = read_json(path, "trial record")
            if entry.get("config_hash") == digest and entry.get("seed") == spec["seed"]:
                done[spec["index"]] = entry
                continue
        save_frames = bool(cfg.eval.render) and spec["index"] == first_of_direction[
            spec["direction"]]
        todo.append({**spec, "save_frames": save_frames})
    log.info("eval %s: %d trials planned, %d already done", cfg.exp_name, len(plan), len(done))

    started = time.perf_counter()
    for result in _map_trials(todo, settings, int(cfg.eval.num_workers)):
        entry = result["entry"]
        entry["config_hash"] = digest
        if result["trace"] and cfg.eval.save_traces:
            trace_path = out_dir / "traces" / f"trial_{entry['index']:03d}.npz"
            trace_path.parent.mkdir(exist_ok=True)
            tmp = trace_path.with_name(f".{trace_path.stem}.tmp.npz")
            np.savez_compressed(tmp, **result["trace"])
            tmp.replace(trace_path)
            entry["trace"] = f"traces/{trace_path.name}"
        atomic_write_json(trials_dir / f"trial_{entry['index']:03d}.json", entry)
        done[entry["index"]] = entry
        status = "success" if entry["success"] else entry["failure_reason"]
        print(f"[{len(done)}/{len(plan)}] trial {entry['index']} {entry['direction']:8s} "
              f"seed {entry['seed']}: {status}  (box {entry['box_displacement']:+.3f} m, "
              f"peak |tau_ext| {max(entry['peak_abs_external_torque']):.1f} N m)", flush=True)

    trials = [done[s["index"]] for s in plan]
    results = summarise(trials, list(cfg.eval.directions))
    results.update({
        "exp_name": str(cfg.exp_name), "preset": str(cfg.preset_name),
        "policy": settings["policy_path"] or settings["policy"],
        "controller": settings["controller"], "calibration": settings["calibration"],
        "human_model": str(cfg.human.name), "faults": settings["faults"],
        "seed": int(cfg.seed), "config_hash": digest, "commit": git_commit(),
        "wall_s_this_run": time.perf_counter() - started,
    })
    atomic_write_json(out_dir / "results.json", results)
    atomic_write_text(out_dir / "results.md", results_markdown(results))
    print(results_markdown(results))
    print(f"results: {out_dir / 'results.json'}")
    return out_dir


def _map_trials(todo: list[dict[str, Any]], settings: dict[str, Any], workers: int):
    if not todo:
        return
    if workers <= 1:
        _init_worker(settings)
        for spec in todo:
            yield _run_one(dict(spec))
        return
    context = multiprocessing.get_context("spawn")
    with context.Pool(min(workers, len(todo)), initializer=_init_worker,
                      initargs=(settings,)) as pool:
        yield from pool.imap(_run_one, [dict(s) for s in todo])


# --------------------------------------------------------------------------- summaries
def summarise(trials: list[dict[str, Any]], directions: list[str]) -> dict[str, Any]:
    from pact.reporting.stats import wilson_interval

    def block(subset: list[dict[str, Any]]) -> dict[str, Any]:
        n, k = len(subset), sum(bool(t["success"]) for t in subset)
        return {"successes": k, "trials": n, "rate": k / n if n else float("nan"),
                "wilson95": list(wilson_interval(k, n)) if n else [float("nan")] * 2}

    latencies = [x for t in trials for x in t.get("latencies_ms", [])]
    return {
        "trials": trials,
        "by_direction": {d: block([t for t in trials if t["direction"] == d]) for d in directions},
        "average": block(trials),
        "failure_reasons": dict(Counter(t["failure_reason"] for t in trials
                                        if t["failure_reason"] is not None)),
        "events": dict(sum((Counter(t.get("events", {})) for t in trials), Counter())),
        "inference_latency_ms": {
            "median": float(np.median(latencies)) if latencies else None,
            "p90": float(np.percentile(latencies, 90)) if latencies else None,
            "count": len(latencies),
        },
    }


def results_markdown(results: dict[str, Any]) -> str:
    directions = list(results["by_direction"])
    header = "| condition | " + " | ".join(directions) + " | average | Wilson 95 % |"
    rule = "|---" * (len(directions) + 3) + "|"
    cells = [f"{b['successes']}/{b['trials']}" for b in results["by_direction"].values()]
    avg = results["average"]
    lo, hi = avg["wilson95"]
    row = (f"| {results['exp_name']} | " + " | ".join(cells)
           + f" | {avg['rate']:.2f} | [{lo:.2f}, {hi:.2f}] |")
    reasons = ", ".join(f"{k}: {v}" for k, v in sorted(results["failure_reasons"].items()))
    return "\n".join([header, rule, row, "", f"failures: {reasons or 'none'}", ""])


main = entry_point(run)

if __name__ == "__main__":
    main()
