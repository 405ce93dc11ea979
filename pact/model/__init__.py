"""pact's learned policies: ViT/torque CVAE (Proposed) and the deterministic FACTR baseline.

Inference needs only this package: ``load_policy(dir).sample(image, torque, num_samples=M)``.
The torch parts load on first use, so reading the config (``pact.model.config``, which the Hydra
schema in ``pact.config.registry`` imports) does not import torch.
"""

from __future__ import annotations

import importlib
from typing import Any

from pact.model.config import CurriculumConfig, ModelConfig, ViTConfig

_LAZY = {
    "Policy": "pact.model.policy",
    "load_policy": "pact.model.policy",
    "save_policy": "pact.model.policy",
    "PolicyNet": "pact.model.policy_net",
}

__all__ = [
    "CurriculumConfig",
    "ModelConfig",
    "Policy",
    "PolicyNet",
    "ViTConfig",
    "load_policy",
    "save_policy",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'pact.model' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
