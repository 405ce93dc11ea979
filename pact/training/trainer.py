"""Build the PolicyModule and the Lightning Trainer from the ``model`` and ``trainer`` configs.

``pact.train`` composes these; they take plain dicts
(``pact.common.utils.to_container(cfg.trainer)``).
A key the dict leaves out takes its default from ``pact.config.stages.TrainerConfig``, the typed
``trainer`` section (numbers from ``pact.common.paper``).
"""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any

import lightning.pytorch as pl

from pact.config.stages import TrainerConfig
from pact.data.stats import NormStats
from pact.training.callbacks import CurriculumCallback, SampledChunkPlotCallback
from pact.training.module import PolicyModule
from pact.training.precision import resolved_trainer

# Keys of the trainer section (batch_size and num_workers go to the data module).
TRAINER_KEYS = {f.name for f in fields(TrainerConfig)}
DEFAULTS = TrainerConfig()


def check_trainer_config(trainer_cfg: dict[str, Any]) -> None:
    unknown = sorted(set(trainer_cfg) - TRAINER_KEYS)
    if unknown:
        raise ValueError(f"trainer config: unknown keys {unknown}; expected some of "
                         f"{sorted(TRAINER_KEYS)}")
    if int(trainer_cfg.get("max_steps", 0)) <= 0:
        raise ValueError(f"trainer.max_steps={trainer_cfg.get('max_steps')!r}: must be > 0")


def build_module(model_cfg: dict[str, Any], trainer_cfg: dict[str, Any], stats: NormStats,
                 seed: int = 0) -> PolicyModule:
    check_trainer_config(trainer_cfg)
    trainer_cfg = resolved_trainer(trainer_cfg)  # trainer.precision / attention_kernel=auto
    max_steps = int(trainer_cfg["max_steps"])
    # KL warm-up clipped like the LR warm-up, so short runs still end at the full beta; none
    # when fine-tuning, whose prior and posterior are already trained together.
    kl_warmup = 0 if trainer_cfg.get("init_from") else min(
        int(trainer_cfg.get("kl_warmup_steps", DEFAULTS.kl_warmup_steps)), max_steps // 5)
    return PolicyModule(
        model=model_cfg, stats=stats.to_dict(), lr=float(trainer_cfg.get("lr", DEFAULTS.lr)),
        weight_decay=float(trainer_cfg.get("weight_decay", DEFAULTS.weight_decay)),
        warmup_steps=int(trainer_cfg.get("warmup_steps", DEFAULTS.warmup_steps)),
        scheduler=str(trainer_cfg.get("scheduler", DEFAULTS.scheduler)),
        kl_warmup_steps=kl_warmup, seed=seed,
        attention_kernel=str(trainer_cfg.get("attention_kernel", DEFAULTS.attention_kernel)))


def build_trainer(trainer_cfg: dict[str, Any], run_dir: str | Path, logger: Any = False,
                  extra_callbacks: list[pl.Callback] | None = None) -> pl.Trainer:
    """A Trainer with the curriculum, step checkpoints (``run_dir/checkpoints``), sample plots."""
    check_trainer_config(trainer_cfg)
    trainer_cfg = resolved_trainer(trainer_cfg)
    from lightning.pytorch.callbacks import ModelCheckpoint

    run_dir = Path(run_dir)
    callbacks: list[pl.Callback] = [CurriculumCallback()]
    every = trainer_cfg.get("checkpoint_every_n_steps", DEFAULTS.checkpoint_every_n_steps)
    if every:
        callbacks.append(ModelCheckpoint(dirpath=run_dir / "checkpoints", save_last=True,
                                         every_n_train_steps=int(every), save_top_k=-1,
                                         filename="step{step:07d}", auto_insert_metric_name=False))
    if trainer_cfg.get("plot_samples", DEFAULTS.plot_samples):
        callbacks.append(SampledChunkPlotCallback(save_dir=run_dir / "plots"))
    progress = trainer_cfg.get("progress_bar", DEFAULTS.progress_bar)
    if progress:
        from lightning.pytorch.callbacks import RichProgressBar

        callbacks.append(RichProgressBar())
    callbacks += extra_callbacks or []
    val_every = trainer_cfg.get("val_check_interval", DEFAULTS.val_check_interval)
    max_steps = int(trainer_cfg["max_steps"])
    return pl.Trainer(
        max_steps=max_steps,
        accelerator=trainer_cfg.get("accelerator", DEFAULTS.accelerator),
        devices=trainer_cfg.get("devices", DEFAULTS.devices),
        strategy=trainer_cfg.get("strategy", DEFAULTS.strategy),
        num_nodes=int(trainer_cfg.get("num_nodes", DEFAULTS.num_nodes)),
        precision=trainer_cfg.get("precision", DEFAULTS.precision),
        # The training stream has no epochs (pact.data.sampler): validation every N optimiser
        # steps, and at the end when no interval is set.
        val_check_interval=min(int(val_every or max_steps), max_steps),
        check_val_every_n_epoch=None,
        # Each process reads its own block of the stream; a DistributedSampler would need a length.
        use_distributed_sampler=False,
        # Validation batches per check (null: all); CPU presets look at a few.
        limit_val_batches=trainer_cfg.get("limit_val_batches", DEFAULTS.limit_val_batches) or 1.0,
        log_every_n_steps=int(trainer_cfg.get("log_every_n_steps", DEFAULTS.log_every_n_steps)),
        gradient_clip_val=trainer_cfg.get("gradient_clip_val", DEFAULTS.gradient_clip_val),
        deterministic=trainer_cfg.get("deterministic", DEFAULTS.deterministic),
        logger=logger,
        callbacks=callbacks,
        enable_checkpointing=bool(every),
        enable_progress_bar=bool(progress),
        default_root_dir=str(run_dir),
        max_epochs=-1,
    )
