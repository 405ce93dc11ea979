"""Helpers of the data tests: a small config around the fake trial function."""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig, OmegaConf

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


def make_cfg(output_dir: Path, data: dict | None = None, sim: dict | None = None,
             seed: int = 0) -> DictConfig:
    """The data section's defaults + a tiny fake simulator: 2 trials x 8 conditions, 30 steps."""
    from pact.config.stages import DataConfig

    data_cfg = OmegaConf.structured(DataConfig)
    data_cfg.merge_with({
        "name": "unit",
        "trials_per_condition": 2,
        "store_image_size": 32,
        "progress": False,
        **(data or {}),
    })
    return OmegaConf.create({
        "seed": seed,
        "paths": {"output_dir": str(output_dir), "data_dir": "${paths.output_dir}/data"},
        "data": data_cfg,
        "sim": {"fake_steps": 30, "fake_camera_hw": [48, 64], **(sim or {})},
        "human": {"name": "fake_partner"},
    })


def store_files(store: Path) -> dict[str, bytes]:
    """Every visible file of a store (the lock file and temporaries start with a dot)."""
    return {p.name: p.read_bytes() for p in sorted(store.iterdir()) if not p.name.startswith(".")}
