"""``python -m pact.diagnose policy=<dir>``: how well a trained policy fits its demonstrations.

Issue 15's first diagnosis: is the closed-loop gap a fitting problem (train and validation L1
both high), an overfitting one (train low, validation high), a curriculum one (low L1 only at the
training blur) or a closed-loop one (both low offline)? For the train and the validation split of
the store the policy was trained on, every ``stride``-th window, without augmentation:

- ``l1_rad``: mean |q_hat - q| over the chunk's valid steps and the 7 joints, in rad, of the chunk
  decoded from the prior mean (what inference's centre is), at curriculum scale 0 (the clean
  features the policy sees in closed loop) and at ``blur_scale`` (the training's start scale);
- ``l1_first_rad``: the same for the chunk's first 4 steps only (what is executed before the next
  inference);
- ``sigma``: the median spread of M prior samples (the gain signal's input, rad).

Writes ``diagnose.json`` beside the policy and prints a table. Deterministic (seeded).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig

from pact.common.layout import exported_policy, resolve_policy_path
from pact.common.utils import atomic_write_json


def _split_fit(policy, dataset, stride: int, scales: list[float], num_samples: int,
               seed: int) -> dict[str, Any]:
    import torch

    net, stats = policy.net, policy.stats
    std = torch.as_tensor(stats.action_std, dtype=torch.float32)
    rows: dict[str, list[float]] = {f"l1_rad@{s:g}": [] for s in scales}
    rows |= {f"l1_first_rad@{s:g}": [] for s in scales}
    spreads: list[float] = []
    generator = torch.Generator().manual_seed(seed)
    indices = list(range(0, len(dataset), stride))
    with torch.inference_mode():
        for start in range(0, len(indices), 32):
            batch = [dataset[i] for i in indices[start:start + 32]]
            image = torch.stack([b["image"] for b in batch])
            torque = torch.stack([b["external_torque"] for b in batch])
            action = torch.stack([b["action"] for b in batch])
            valid = ~torch.stack([b["action_is_pad"] for b in batch])
            q = (torch.stack([b["joint_position"] for b in batch])
                 if net.config.joint_position_token else None)
            change = (torch.stack([b["torque_change"] for b in batch])
                      if net.config.torque_change_token else None)
            clean = None  # the scale-0 context, which the spread below reuses
            for scale in scales:
                context = net.encoder(image, torque, scale, q, change)  # the blur even in eval mode
                clean = context if scale == 0.0 else clean
                z = net.prior_distribution(context)[0] if net.is_cvae else None
                error = (net.decode(context, z) - action).abs() * std  # (B, K+1, d_a) rad
                per_step = error.mean(dim=-1)
                rows[f"l1_rad@{scale:g}"] += (
                    (per_step * valid).sum(1) / valid.sum(1).clamp(min=1)).tolist()
                head = valid[:, :4]
                rows[f"l1_first_rad@{scale:g}"] += (
                    (per_step[:, :4] * head).sum(1) / head.sum(1).clamp(min=1)).tolist()
            if net.is_cvae:
                noise = torch.randn(len(batch), num_samples, net.config.latent_dim,
                                    generator=generator)
                chunks = net.sample_chunks(clean, num_samples, noise=noise)  # (B, M, K+1, d_a)
                spread = (chunks.std(dim=1, unbiased=True) * std).mean(dim=(-1, -2))
                spreads += spread.tolist()
    out = {key: float(np.mean(values)) for key, values in rows.items()}
    out["windows"] = len(indices)
    out["sigma_median_rad"] = float(np.median(spreads)) if spreads else float("nan")
    return out


def run(cfg: DictConfig) -> Path:
    import torch

    from pact.data.datamodule import EpisodeDataModule, EpisodeDataset
    from pact.model import load_policy

    policy_path = resolve_policy_path(cfg, "cvae")
    exported_policy(policy_path)
    torch.manual_seed(int(cfg.seed))
    policy = load_policy(policy_path)
    datamodule = EpisodeDataModule(cfg)
    # Windows and frames as this policy was trained on them, whatever the preset says.
    datamodule.chunk_size = int(policy.config.chunk_size)
    datamodule.image_size = int(policy.config.image_size)
    datamodule.setup("validate")  # the validation split only: train is rebuilt unaugmented
    start_scale = float(cfg.model.curriculum.start_scale)
    scales = [0.0, start_scale] if cfg.model.curriculum.schedule != "none" else [0.0]
    stride = int(cfg.diagnose.stride)
    result = {"policy": str(policy_path), "store": str(datamodule.store_dir), "stride": stride}
    clean_train = EpisodeDataset(
        datamodule.store_dir, "train", datamodule.chunk_size, datamodule.image_size,
        augment=None, stats=datamodule.stats, cache_in_ram=False,
        verify_checksums=datamodule.verify_checksums)
    for split, dataset in (("train", clean_train), ("val", datamodule.val_set)):
        result[split] = _split_fit(policy, dataset, stride, scales,
                                   int(cfg.controller.num_samples), int(cfg.seed))
    atomic_write_json(policy_path / "diagnose.json", result)
    keys = [k for k in result["train"] if k != "windows"]
    print("| split | windows | " + " | ".join(keys) + " |")
    print("|---|---|" + "---|" * len(keys))
    for split in ("train", "val"):
        row = result[split]
        print(f"| {split} | {row['windows']} | " + " | ".join(f"{row[k]:.4f}" for k in keys)
              + " |")
    print(f"diagnose: {policy_path / 'diagnose.json'}")
    return policy_path / "diagnose.json"
