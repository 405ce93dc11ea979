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


def multirun_job_dir() -> Path | None:
    """The Hydra job directory when running inside a multirun sweep (``-m``), else None.

    Sweep jobs must not share the preset's single-run directories, so each writes into its own.
    """
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        hydra_cfg = HydraConfig.get()
    except (ImportError, ValueError):  # not running under a Hydra app
        return None
    if hydra_cfg.mode == RunMode.MULTIRUN:
        return Path(hydra_cfg.runtime.output_dir)
    return None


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
