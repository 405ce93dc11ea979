"""The ``logger`` group: wandb (offline by default), csv, or none.

Training uses the Lightning logger; the other stages log their tables and figures through
:class:`StageLogger`, which writes to the same backend so a synced wandb project shows one
dashboard per stage.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from pact.common.utils import to_container


def _wandb_env(cfg: DictConfig) -> None:
    # The env var wins over the config so CI / users can force offline without editing YAML.
    os.environ.setdefault("WANDB_MODE", str(cfg.logger.mode))
    os.environ.setdefault("WANDB_SILENT", "true")
    os.environ.setdefault("WANDB_DISABLE_GIT", "true")


def lightning_logger(cfg: DictConfig, name: str, save_dir: Path):
    """A Lightning logger for ``cfg.logger.kind``, or False for none. It writes under
    ``save_dir`` (training passes its run folder): ``<save_dir>/wandb/offline-run-*`` offline,
    ``<save_dir>/csv/``; ``logger.dir`` holds only the :class:`StageLogger` runs."""
    kind = cfg.logger.kind
    save_dir = Path(save_dir)
    save_dir.mkdir(parents=True, exist_ok=True)
    if kind == "none":
        return False
    if kind == "csv":
        from lightning.pytorch.loggers import CSVLogger

        return CSVLogger(save_dir=str(save_dir), name="csv", version="")
    from lightning.pytorch.loggers import WandbLogger

    _wandb_env(cfg)
    return WandbLogger(
        project=cfg.logger.project,
        name=name,
        save_dir=str(save_dir),
        offline=os.environ.get("WANDB_MODE", "offline") != "online",
        tags=list(cfg.logger.tags),
        config=to_container(cfg),
        settings=_wandb_settings(),
    )


def _wandb_settings():
    import wandb

    return wandb.Settings(init_timeout=30, silent=True)


class StageLogger:
    """Scalars, tables and images of a non-training stage, to wandb or CSV; a no-op for none."""

    def __init__(self, cfg: DictConfig, name: str, save_dir: Path):
        self.kind = cfg.logger.kind
        self.save_dir = Path(save_dir)
        self._run = None
        if self.kind == "wandb":
            import wandb

            _wandb_env(cfg)
            self.save_dir.mkdir(parents=True, exist_ok=True)
            self._run = wandb.init(
                project=cfg.logger.project,
                name=name,
                dir=str(self.save_dir),
                mode=os.environ.get("WANDB_MODE", "offline"),
                config=to_container(cfg),
                tags=list(cfg.logger.tags),
                settings=_wandb_settings(),
                reinit="finish_previous",
            )

    def log(self, metrics: dict[str, Any]) -> None:
        if self._run is not None:
            self._run.log(metrics)
        elif self.kind == "csv":
            import csv

            self.save_dir.mkdir(parents=True, exist_ok=True)
            path = self.save_dir / "metrics.csv"
            new = not path.exists()
            with path.open("a", newline="") as f:
                writer = csv.writer(f)
                if new:
                    writer.writerow(["key", "value"])
                for k, v in metrics.items():
                    if isinstance(v, (int, float, str)):
                        writer.writerow([k, v])

    def log_image(self, key: str, path: Path) -> None:
        if self._run is not None:
            import wandb

            self._run.log({key: wandb.Image(str(path))})

    def log_table(self, key: str, columns: list[str], rows: list[list[Any]]) -> None:
        if self._run is not None:
            import wandb

            self._run.log({key: wandb.Table(columns=columns, data=rows)})

    def finish(self) -> None:
        if self._run is not None:
            self._run.finish()
            self._run = None
