"""Where each stage's artefacts live (docs/architecture.md, "Artefact layout").

One function per artefact, so every stage and the report agree on paths without passing them
around. Everything sits under ``paths.output_dir``.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

# The policy kind decides the training run: Proposed and Ablation share the CVAE.
TRAIN_RUN_OF_MODEL_KIND = {"cvae": "train_proposed", "deterministic": "train_factr"}
MODEL_KIND_OF_EXP = {"proposed": "cvae", "ablation": "cvae", "factr": "deterministic"}


def runs_dir(cfg: DictConfig) -> Path:
    return Path(str(cfg.paths.runs_dir)).expanduser().resolve() / str(cfg.preset_name)


def train_dir(cfg: DictConfig, model_kind: str | None = None) -> Path:
    kind = model_kind or str(cfg.model.kind)
    try:
        return runs_dir(cfg) / TRAIN_RUN_OF_MODEL_KIND[kind]
    except KeyError:
        raise ValueError(
            f"model.kind={kind!r}: expected one of {list(TRAIN_RUN_OF_MODEL_KIND)}"
        ) from None


def policy_dir(cfg: DictConfig, model_kind: str | None = None) -> Path:
    return train_dir(cfg, model_kind) / "policy"


def eval_dir(cfg: DictConfig, exp_name: str | None = None) -> Path:
    return runs_dir(cfg) / f"eval_{exp_name or cfg.exp_name}"


def report_dir(cfg: DictConfig) -> Path:
    return Path(str(cfg.paths.report_dir)).expanduser().resolve() / str(cfg.preset_name)


def resolve_policy_path(cfg: DictConfig, model_kind: str | None = None) -> Path:
    """``policy=`` if given, else the preset's trained policy of this model kind."""
    if cfg.policy not in (None, "", "auto"):
        return Path(str(cfg.policy)).expanduser().resolve()
    return policy_dir(cfg, model_kind)
