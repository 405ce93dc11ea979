"""Typed schema of the config tree.

Registered in Hydra's ConfigStore as ``config_schema`` and listed first in ``conf/config.yaml``'s
defaults, so YAML values and command-line overrides are type-checked while composing: a bad
override (``seed=abc``, ``eval.trials_per_direction=many``) fails with Hydra's message naming the
key, before any run starts. Sections whose keys belong to one group file stay open mappings here
and are checked by the code that reads them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig

from pact.cli import PactError


@dataclass
class PathsSchema:
    output_dir: str = "outputs"
    data_dir: str = "${paths.output_dir}/data"
    runs_dir: str = "${paths.output_dir}/runs"
    report_dir: str = "${paths.output_dir}/report"


@dataclass
class LoggerSchema:
    kind: str = "none"  # wandb | csv | none
    project: str = "pact"
    mode: str = "offline"
    dir: str = "${paths.output_dir}/logs"
    tags: list[str] = field(default_factory=list)


@dataclass
class EvalSchema:
    name: str = "default"
    trials_per_direction: int = 15
    directions: list[str] = field(default_factory=lambda: ["right", "forward", "left", "backward"])
    seed_offset: int = 100_000
    render: bool = True
    save_traces: bool = True
    delay_by_latency: bool = False
    num_workers: int = 1
    faults: dict[str, Any] = field(default_factory=dict)


@dataclass
class ConfigSchema:
    seed: int = 0
    preset_name: str = "small"
    policy: Any = None  # exported policy dir, or a scripted policy name (hold, wrong)
    exp_name: str = "none"
    ckpt_path: Any = None
    sweep: Any = None
    paths: PathsSchema = field(default_factory=PathsSchema)
    logger: LoggerSchema = field(default_factory=LoggerSchema)
    eval: EvalSchema = field(default_factory=EvalSchema)
    data: dict[str, Any] = field(default_factory=dict)
    sim: dict[str, Any] = field(default_factory=dict)
    human: dict[str, Any] = field(default_factory=dict)
    controller: dict[str, Any] = field(default_factory=dict)
    model: dict[str, Any] = field(default_factory=dict)
    trainer: dict[str, Any] = field(default_factory=dict)
    calibrate: dict[str, Any] = field(default_factory=dict)
    report: dict[str, Any] = field(default_factory=dict)
    pipeline: dict[str, Any] = field(default_factory=dict)
    bench: dict[str, Any] = field(default_factory=dict)


ConfigStore.instance().store(name="config_schema", node=ConfigSchema)

LOGGER_KINDS = ("wandb", "csv", "none")


def validate_config(cfg: DictConfig) -> None:
    """Checks the schema cannot express (allowed choices), with the key named."""
    if cfg.logger.kind not in LOGGER_KINDS:
        raise PactError(f"logger.kind={cfg.logger.kind!r}: expected one of {LOGGER_KINDS}")
    if cfg.eval.trials_per_direction < 1:
        raise PactError(f"eval.trials_per_direction={cfg.eval.trials_per_direction}: must be >= 1")
