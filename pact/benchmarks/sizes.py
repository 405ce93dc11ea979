"""The model sizes the bench measures: whatever each preset defines, read by composing the config.

A size is a preset name (``bench.sizes``: smoke, small, paper). Its model and trainer sections are
composed with Hydra's compose API exactly as ``python -m pact.train preset=<name>`` would see
them; the preset being run takes its sections from the run's own config, so command-line
overrides (``model.d_model=...``) apply to it.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from omegaconf import DictConfig

from pact.common.errors import PactError
from pact.common.utils import to_container
from pact.config.cli import CONF_DIR


def compose_preset(name: str) -> DictConfig:
    """The root config composed with ``preset=<name>`` (inside or outside a Hydra app)."""
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra
    from hydra.errors import HydraException

    import pact.config.registry  # noqa: F401  (registers the typed schema)

    overrides = [f"preset={name}"]
    try:
        if GlobalHydra.instance().is_initialized():  # inside hydra.main: same config tree
            return compose(config_name="config", overrides=overrides)
        with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
            return compose(config_name="config", overrides=overrides)
    except HydraException as err:
        raise PactError(f"bench.sizes lists {name!r}, which does not compose as a preset "
                        f"({err})") from None


def size_specs(cfg: DictConfig, names: list[str]) -> dict[str, dict[str, Any]]:
    """{size name: {"model": dict, "trainer": dict, "camera": (H, W)}} as plain values."""
    specs = {}
    for name in names:
        source = cfg if name == str(cfg.preset_name) else compose_preset(name)
        camera = source.sim.camera
        specs[name] = {
            "model": to_container(source.model),
            "trainer": to_container(source.trainer),
            "camera": (int(camera.height), int(camera.width)),
        }
    return specs


def model_config(model: dict[str, Any], kind: str | None = None, where: str = "model"):
    """A plain model dict (conf/model/*.yaml) -> ModelConfig, optionally of another kind."""
    from pact.model import ModelConfig

    data = dict(model)
    if kind is not None:
        data["kind"] = kind
    try:
        return ModelConfig.from_dict(data, source=where)
    except ValueError as err:
        raise PactError(str(err)) from None


def unit_stats(config, action_mean: np.ndarray | None = None, action_std: float = 1.0):
    """NormStats for a random-init policy: zero means, unit deviations (or the given actions)."""
    from pact.data.stats import NormStats

    mean = np.zeros(config.action_dim) if action_mean is None else np.asarray(action_mean, float)
    return NormStats(action_mean=mean, action_std=np.full(config.action_dim, float(action_std)),
                     torque_mean=np.zeros(config.torque_dim),
                     torque_std=np.ones(config.torque_dim))


def random_policy(config, device: str = "cpu", seed: int = 0, stats=None):
    """A :class:`pact.model.Policy` with freshly initialised weights (no training needed)."""
    import torch

    from pact.model import Policy, PolicyNet

    torch.manual_seed(seed)
    return Policy(PolicyNet(config), stats if stats is not None else unit_stats(config),
                  device=device)


def describe(config) -> dict[str, Any]:
    """The numbers that size a model, for the JSON and the table."""
    return {
        "kind": config.kind, "image_size": config.image_size, "d_model": config.d_model,
        "n_heads": config.n_heads, "n_encoder_layers": config.n_encoder_layers,
        "n_decoder_layers": config.n_decoder_layers, "dim_feedforward": config.dim_feedforward,
        "chunk_size": config.chunk_size,
        "vit": {"patch_size": config.vit.patch_size, "width": config.vit.width,
                "depth": config.vit.depth, "heads": config.vit.heads},
    }
