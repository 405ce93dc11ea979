"""Export a trained module as a policy directory that :func:`pact.model.load_policy` reads."""

from __future__ import annotations

from pathlib import Path

from pact.model.policy import save_policy
from pact.training.module import PolicyModule


def export_policy(module: PolicyModule, out_dir: str | Path) -> Path:
    """Write model.safetensors, config.json and stats.json into ``out_dir`` atomically."""
    return save_policy(module.net, module.stats, out_dir)
