"""Tiny configs and synthetic batches shared by the tests under tests/model/."""

from __future__ import annotations

import numpy as np
import torch

from pact.data.stats import NormStats
from pact.model.config import ModelConfig


def tiny_config(kind: str = "cvae", **overrides) -> ModelConfig:
    """A network small enough to train for hundreds of steps on one CPU core in seconds."""
    config = dict(
        kind=kind, name=kind, image_size=16,
        vit=dict(patch_size=8, width=32, depth=1, heads=2, mlp_ratio=2.0),
        d_model=32, n_heads=2, n_encoder_layers=1, n_decoder_layers=1, dim_feedforward=64,
        dropout=0.0, chunk_size=6, action_dim=3, torque_dim=7, latent_dim=4,
        posterior_layers=1, posterior_heads=2, prior_layers=3,
    )
    config.update(overrides)
    return ModelConfig.from_dict(config)


def random_batch(config: ModelConfig, batch: int = 4, seed: int = 0) -> dict[str, torch.Tensor]:
    """A batch shaped like the data module's: image in [0, 1], z-scored torque and actions."""
    g = torch.Generator().manual_seed(seed)
    size, k1 = config.image_size, config.chunk_size
    is_pad = torch.zeros(batch, k1, dtype=torch.bool)
    is_pad[0, k1 // 2:] = True  # one chunk runs past its episode's end
    return {
        "image": torch.rand(batch, 3, size, size, generator=g),
        "external_torque": torch.randn(batch, config.torque_dim, generator=g),
        "action": torch.randn(batch, k1, config.action_dim, generator=g),
        "action_is_pad": is_pad,
    }


def fake_stats(config: ModelConfig, seed: int = 0) -> NormStats:
    rng = np.random.default_rng(seed)
    return NormStats(
        action_mean=rng.normal(size=config.action_dim),
        action_std=rng.uniform(0.5, 2.0, size=config.action_dim),
        torque_mean=rng.normal(size=config.torque_dim),
        torque_std=rng.uniform(0.5, 2.0, size=config.torque_dim),
    )
