"""``python -m pact.calibrate policy=<dir>``: sigma_min / sigma_max from validation trials.

The paper runs the policy offline over 10 validation trials (never seen in training), records the
EMA-smoothed action-deviation signal sigma_EMA at every inference event (every 4 observation
steps, M = 10 samples), and sets sigma_min = mean of per-trial minima x (1 - 0.10),
sigma_max = mean of per-trial maxima x (1 - 0.40). The result, with every per-trial trace, goes to
``calibration.json`` beside the policy; eval reads it.
"""

from __future__ import annotations

import logging
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from pact.common.errors import PactError
from pact.common.layout import CONFIG_NAME, resolve_policy_path
from pact.common.paper import SIGMA_THRESHOLDS as PAPER_THRESHOLDS
from pact.common.results import Calibration
from pact.common.thresholds import calibration_file
from pact.common.utils import (
    atomic_write_json,
    config_hash,
    git_commit,
    read_json,
    seed_everything,
    to_container,
)
from pact.control.deviation import calibrate_thresholds

log = logging.getLogger(__name__)


def select_validation_episodes(manifest: dict[str, Any], count: int) -> list[dict[str, Any]]:
    """``count`` validation episodes, taken round-robin over (stiffness, direction) conditions.

    Round-robin keeps every direction represented even when fewer than all 20 are used.
    """
    by_condition: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for entry in manifest["episodes"]:
        if entry["split"] == "val":
            by_condition[(entry["stiffness"], entry["direction"])].append(entry)
    if not by_condition:
        raise PactError("the dataset manifest lists no validation episodes to calibrate on")
    queues = [by_condition[key] for key in sorted(by_condition)]
    chosen: list[dict[str, Any]] = []
    while len(chosen) < count and any(queues):
        for queue in queues:
            if queue and len(chosen) < count:
                chosen.append(queue.pop(0))
    return chosen


def sigma_ema_trace(policy, record: dict[str, np.ndarray], controller: DictConfig,
                    rng_seed: int) -> list[float]:
    """sigma_EMA after each inference event of one recorded episode, as the runtime computes it.

    The record is replayed through the episode runner (``ReplayRobot``) with the closed loop's
    ``PolicyRuntime``, so the inference schedule is the runtime's own, not a copy of it.
    """
    import torch

    from pact.common.results import TrialSpec
    from pact.control.loop import run_episode
    from pact.control.replay import ReplayRobot
    from pact.control.runtime import PolicyRuntime, RuntimeConfig
    from pact.control.stiffness import gain_controller_from_config
    from pact.experiment.trials import RuntimeSampler
    from sim.env import urdf_joint_limits

    settings = to_container(controller)
    sampler = RuntimeSampler(policy, settings, torch.Generator().manual_seed(rng_seed))
    gains = gain_controller_from_config({**settings, "kind": "adaptive"})
    runtime = PolicyRuntime(sampler, policy.denormalize, gains, *urdf_joint_limits(),
                            RuntimeConfig.from_mapping(settings))
    trace: list[float] = []

    def after_step(step, info, command) -> None:
        if runtime.log[-1].applied_from_step is not None:
            trace.append(float(gains.sigma_ema))

    robot = ReplayRobot(record, settings["rates"]["control_hz"], settings["rates"]["obs_hz"])
    run_episode(robot, runtime, TrialSpec(0, "replay", 0), on_step=after_step)
    return trace


def calibration_hash(cfg: DictConfig, policy_path: Path) -> str:
    policy_config = read_json(policy_path / CONFIG_NAME, "policy config")
    keys = ("signal", "gamma", "w_start", "w_end", "eps", "num_samples", "inference_every")
    closed_loop = (to_container(cfg.sim), to_container(cfg.human), to_container(cfg.eval),
                   cfg.controller.execute) if cfg.calibrate.mode == "closed_loop" else None
    # (closed_loop: what decides the calibration trials)
    return config_hash(policy_config, {k: cfg.controller[k] for k in keys}, cfg.calibrate,
                       cfg.data.name, cfg.seed, *([closed_loop] if closed_loop else []))


def up_to_date(cfg: DictConfig) -> bool:
    policy_path = resolve_policy_path(cfg, "cvae")
    out_path = policy_path / calibration_file(cfg)
    if not (out_path.is_file() and (policy_path / CONFIG_NAME).is_file()):
        return False
    return read_json(out_path, "calibration").get("config_hash") == calibration_hash(cfg,
                                                                                     policy_path)


def run(cfg: DictConfig) -> Path:
    from pact.data import load_episode, read_manifest, store_dir_of
    from pact.model import load_policy

    if cfg.controller.kind != "adaptive":
        raise PactError(f"calibrate needs the adaptive controller's settings, got "
                        f"controller={cfg.controller.name}; use +exp=proposed")
    seed_everything(int(cfg.seed))
    policy_path = resolve_policy_path(cfg, "cvae")
    out_path = policy_path / calibration_file(cfg)
    if up_to_date(cfg):
        log.info("calibration up to date: %s", out_path)
        print(f"calibration: {out_path}")
        return out_path
    digest = calibration_hash(cfg, policy_path)

    policy = load_policy(policy_path)
    if not policy.is_stochastic:
        raise PactError(f"{policy_path}: calibration needs a stochastic (CVAE) policy")
    store = store_dir_of(cfg)
    traces: dict[str, list[float]] = {}
    extras: dict[str, Any] = {}
    if cfg.calibrate.mode == "closed_loop":
        from pact.experiment.closed_loop_calibration import closed_loop_traces

        traces, extras = closed_loop_traces(cfg, policy)
        episodes = []
    else:
        episodes = select_validation_episodes(read_manifest(store),
                                              int(cfg.calibrate.num_episodes))
    for i, entry in enumerate(episodes):
        record, _ = load_episode(store / entry["file"], context=f"manifest entry {entry['file']}")
        traces[entry["file"]] = sigma_ema_trace(policy, record, cfg.controller,
                                                rng_seed=int(cfg.seed) * 1000 + i)
        log.info("calibration trace %s: min %.4f max %.4f", entry["file"],
                 min(traces[entry["file"]]), max(traces[entry["file"]]))
    try:
        sigma_min, sigma_max = calibrate_thresholds(
            list(traces.values()), float(cfg.calibrate.min_margin), float(cfg.calibrate.max_margin)
        )
    except ValueError as err:
        raise PactError(f"calibration of {policy_path} failed: {err}") from None
    calibration = Calibration(
        sigma_min=sigma_min, sigma_max=sigma_max,
        min_margin=float(cfg.calibrate.min_margin), max_margin=float(cfg.calibrate.max_margin),
        mode=str(cfg.calibrate.mode), traces=traces, paper=PAPER_THRESHOLDS,
        meta={"dataset": str(store), "config_hash": digest, "commit": git_commit(), **extras},
    )
    atomic_write_json(out_path, calibration.to_json())
    print(f"sigma_min={sigma_min:.4f} sigma_max={sigma_max:.4f} "
          f"(paper {PAPER_THRESHOLDS['sigma_min']} / {PAPER_THRESHOLDS['sigma_max']})")
    print(f"calibration: {out_path}")
    return out_path
