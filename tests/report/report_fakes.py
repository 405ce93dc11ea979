"""Synthetic pipeline outputs for the report tests: eval runs, traces, calibration, a dataset
manifest, a fake episode loader and a fake policy (same methods as pact.model.Policy)."""

from __future__ import annotations

import json
import zlib
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from pact.data.stats import NormStats

DIRECTIONS_CYCLE = ("right", "forward", "left", "backward")  # the paper's trial order
TRIALS_PER_DIRECTION = 3
STEPS = 60
FRAME_HW = (48, 64)
# Phase of each step: approach 0-9, lift 10-19, pause 20-29, determination 30-39,
# transport 40-54, hold 55-59.
PHASES = np.repeat(np.arange(6), [10, 10, 10, 10, 15, 5]).astype(np.int8)
# Successes per direction (right, forward, left, backward): Proposed > Ablation > FACTR.
SUCCESSES = {
    "proposed": {"right": 3, "forward": 3, "left": 3, "backward": 2},
    "ablation": {"right": 2, "forward": 2, "left": 3, "backward": 2},
    "factr": {"right": 2, "forward": 0, "left": 1, "backward": 2},
}
CHUNK = 10
LATENT = 16


def make_cfg(root: Path, logger_kind: str = "csv", **report: object) -> DictConfig:
    return OmegaConf.create({
        "seed": 0,
        "preset_name": "unit",
        "policy": None,
        "exp_name": "none",
        "paths": {"output_dir": str(root), "data_dir": "${paths.output_dir}/data",
                  "runs_dir": "${paths.output_dir}/runs",
                  "report_dir": "${paths.output_dir}/report"},
        "data": {"name": "unit"},
        "model": {"kind": "cvae"},
        "logger": {"kind": logger_kind, "project": "pact", "mode": "offline",
                   "dir": "${paths.output_dir}/logs", "tags": []},
        "report": {"sweep": None, "video": True, "latent_stride": 3, "chunk_every": 25,
                   "chunk_samples": 4, **report},
    })


def make_trace(rng: np.random.Generator, success: bool, with_frames: bool) -> dict[str, np.ndarray]:
    t = np.arange(STEPS)
    sigma = np.where(PHASES == 3, 0.8, 0.2) + 0.05 * rng.standard_normal(STEPS)
    sigma[:4] = np.nan  # before the first inference
    torque = rng.standard_normal((STEPS, 7)) * 2.0
    if not success:
        torque[:, 1] += np.linspace(0, 20, STEPS)
    trace = {
        "step": t,
        "phase": PHASES.copy(),
        "external_torque": torque.astype(np.float32),
        "joint_position": rng.standard_normal((STEPS, 7)).astype(np.float32),
        "joint_target": rng.standard_normal((STEPS, 7)).astype(np.float32),
        "sigma_norm": sigma,
        "alpha": np.clip(1.0 - np.nan_to_num(sigma, nan=0.0), 0, 1),
        "stiffness": np.full((STEPS, 7), 100.0, np.float32),
        "damping": np.full((STEPS, 7), 10.0, np.float32),
        "box_position": rng.standard_normal((STEPS, 3)).astype(np.float32),
        "box_displacement": np.linspace(0, 0.25 if success else 0.05, STEPS),
        "human_force": rng.standard_normal((STEPS, 3)).astype(np.float32) * 10,
    }
    if with_frames:
        trace["frames"] = rng.integers(0, 255, (STEPS, *FRAME_HW, 3), dtype=np.uint8)
    return trace


def write_eval_run(root: Path, exp: str, seed: int = 0) -> Path:
    """runs/unit/eval_<exp>/results.json + traces, in the docs/architecture.md format."""
    rng = np.random.default_rng(seed)
    out = root / "runs" / "unit" / f"eval_{exp}"
    (out / "traces").mkdir(parents=True, exist_ok=True)
    trials, seen = [], {d: 0 for d in DIRECTIONS_CYCLE}
    for index in range(TRIALS_PER_DIRECTION * len(DIRECTIONS_CYCLE)):
        direction = DIRECTIONS_CYCLE[index % len(DIRECTIONS_CYCLE)]
        success = seen[direction] < SUCCESSES[exp][direction]
        first = seen[direction] == 0
        seen[direction] += 1
        trace = make_trace(rng, success, with_frames=first)
        name = f"traces/trial_{index:03d}.npz"
        np.savez_compressed(out / name, **trace)
        trials.append({
            "index": index, "direction": direction, "seed": 100_000 + index,
            "success": success, "failure_reason": None if success else "torque_limit",
            "box_displacement": 0.21 if success else 0.05,
            "box_displacement_xyz": [0.0, 0.21, 0.0],
            "peak_abs_external_torque": np.abs(trace["external_torque"]).max(0).tolist(),
            "duration_s": 2.0, "steps": STEPS, "events": {"inference": 15}, "trace": name,
        })
    by_direction = {d: {"successes": SUCCESSES[exp][d], "trials": TRIALS_PER_DIRECTION}
                    for d in DIRECTIONS_CYCLE}
    results = {
        "exp_name": exp, "preset": "unit", "policy": "fake", "controller": {},
        "calibration": None, "human_model": "v1", "seed": 0,
        "config_hash": f"hash-{exp}", "commit": "abc123", "trials": trials,
        "by_direction": by_direction,
        "inference_latency_ms": {"median": 40.0 + seed, "p90": 55.0 + seed},
    }
    (out / "results.json").write_text(json.dumps(results))
    return out / "results.json"


def write_calibration(root: Path) -> Path:
    policy = root / "runs" / "unit" / "train_proposed" / "policy"
    policy.mkdir(parents=True, exist_ok=True)
    (policy / "config.json").write_text(json.dumps({"format_version": 1, "model": {},
                                                    "config_hash": "hash-train", "commit": "c0"}))
    traces = {f"val_{i}.zip": list(0.1 + 0.1 * np.sin(np.arange(30) / 5 + i)) for i in range(3)}
    data = {"sigma_min": 0.05, "sigma_max": 0.15, "min_margin": 0.1, "max_margin": 0.4,
            "traces": traces, "episodes": list(traces),
            "paper": {"sigma_min": 0.061, "sigma_max": 0.216},
            "config_hash": "hash-cal", "commit": "c1"}
    path = policy / "calibration.json"
    path.write_text(json.dumps(data))
    return path


def write_manifest(root: Path) -> Path:
    store = root / "data" / "unit"
    store.mkdir(parents=True, exist_ok=True)
    episodes = []
    for i, (direction, split) in enumerate([("right", "train"), ("forward", "val"),
                                            ("left", "val"), ("backward", "val")]):
        episodes.append({"file": f"low_{direction}_{i:03d}.zip", "stiffness": "low",
                         "direction": direction, "trial_index": i, "split": split, "seed": i,
                         "attempts": 1, "human_model": "v1", "success": True, "length": STEPS,
                         "sha256": "0" * 64})
    manifest = {"format": "pact-episode-store", "version": 1, "name": "unit",
                "config_hash": "hash-data", "planned_episodes": len(episodes), "complete": True,
                "episodes": episodes}
    (store / "manifest.json").write_text(json.dumps(manifest))
    return store


def fake_load_episode(path: Path) -> tuple[dict[str, np.ndarray], dict]:
    """A deterministic fake episode per file name (docs/architecture.md record keys)."""
    rng = np.random.default_rng(zlib.crc32(Path(path).name.encode()))
    record = {
        "image": rng.integers(0, 255, (STEPS, 32, 32, 3), dtype=np.uint8),
        "external_torque": rng.standard_normal((STEPS, 7)).astype(np.float32),
        "joint_target": np.cumsum(rng.standard_normal((STEPS, 7)) * 0.01, 0).astype(np.float32),
        "phase": PHASES.copy(),
    }
    return record, {"direction": "forward", "length": STEPS}


class FakePolicy:
    """pact.model.Policy's report-facing methods; variances rise in the determination phase."""

    chunk_size = CHUNK
    is_stochastic = True

    def __init__(self) -> None:
        self.stats = NormStats(np.zeros(7), np.full(7, 0.5), np.zeros(7), np.ones(7))
        self.calls: list[int] = []

    def sample(self, image, torque, num_samples=10, generator=None):
        import torch

        assert image.dtype == np.uint8 and image.ndim == 3 and torque.shape == (7,)
        noise = torch.randn(num_samples, CHUNK, 7, generator=generator).numpy()
        return 0.1 * noise + float(image.mean()) / 255.0

    def denormalize(self, chunk):
        return self.stats.denormalize_action(chunk)

    def predict_prior_posterior(self, images, torques, actions, is_pad=None):
        n = len(images)
        assert actions.shape == (n, CHUNK, 7) and is_pad.shape == (n, CHUNK)
        self.calls.append(n)
        level = np.linspace(-2, 0, n)[:, None] + np.zeros((n, LATENT))
        return {"prior_mu": np.zeros((n, LATENT)), "prior_logvar": level,
                "posterior_mu": np.zeros((n, LATENT)), "posterior_logvar": level - 4}


def write_all(root: Path) -> None:
    for i, exp in enumerate(("proposed", "ablation", "factr")):
        write_eval_run(root, exp, seed=i)
    write_calibration(root)
    write_manifest(root)
