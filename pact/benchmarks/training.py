"""Training speed: seconds per optimiser step and samples per second at a preset's size.

A Lightning Trainer from ``pact.training.build_trainer`` runs ``PolicyModule.training_step`` on
synthetic batches held in memory (so data loading is not measured), with the preset's optimiser,
precision and accelerator. A callback times each step from batch start to batch end: forward,
backward and the AdamW step. On a CPU the paper size's batch is capped
(``bench.max_cpu_train_batch``, default 8): its batch of 128 at ViT-B size takes minutes a step
there; samples per second is the figure that carries over.
"""

from __future__ import annotations

import logging
import tempfile
import time
import warnings
from typing import Any

from pact.benchmarks.sizes import describe, model_config, unit_stats
from pact.benchmarks.timing import peak_rss_mb, set_threads, summarise
from pact.training.precision import resolve_precision


def synthetic_batch(config, batch_size: int, seed: int) -> dict[str, Any]:
    """A batch shaped like pact.data's: image (B, 3, S, S) in [0, 1], z-scored torque/actions
    (and z-scored joint positions / the scaled torque change (B, 7) when the preset has
    model.joint_position_token / model.torque_change_token)."""
    import torch

    generator = torch.Generator().manual_seed(seed)
    size, k1 = config.image_size, config.chunk_size
    is_pad = torch.zeros(batch_size, k1, dtype=torch.bool)
    is_pad[0, k1 // 2:] = True  # one chunk runs past its episode's end, as real batches do
    batch = {
        "image": torch.rand(batch_size, 3, size, size, generator=generator),
        "external_torque": torch.randn(batch_size, config.torque_dim, generator=generator),
        "action": torch.randn(batch_size, k1, config.action_dim, generator=generator),
        "action_is_pad": is_pad,
    }
    if config.joint_position_token:  # z-scored q_t, as pact.data's batches carry it
        batch["joint_position"] = torch.randn(batch_size, config.action_dim, generator=generator)
    if config.torque_change_token:  # the scaled torque change, likewise
        batch["torque_change"] = torch.randn(batch_size, config.torque_dim, generator=generator)
    return batch


# Issue 31: ways to a faster step, each timed on the same batches after the baseline in the same
# process: bf16 autocast (Lightning's bf16-mixed), pact/model/attention.py's explicit attention and
# uniform-draw dropout masks, both together, and the step without dropout (what dropout costs: its
# masks were 29 % of a profiled step's self time; an upper bound, not an option).
TRAINING_CANDIDATES = {
    "bf16_mixed": ({}, {"precision": "bf16-mixed"}),
    "explicit_attention": ({}, {"attention_kernel": "explicit"}),
    "bf16_mixed_explicit_attention": ({}, {"precision": "bf16-mixed",
                                           "attention_kernel": "explicit"}),
    "no_dropout": ({"dropout": 0.0}, {}),
    # trainer.precision=auto / attention_kernel=auto, the defaults (pact/training/precision.py)
    "defaults": ({}, {"precision": "auto", "attention_kernel": "auto"}),
}
# The baseline every candidate is timed against: the paper's float32 step with torch's kernels.
BASELINE = {"precision": "32-true", "attention_kernel": "fused"}


def _time_steps(model_cfg: dict[str, Any], trainer_cfg: dict[str, Any], stats, batches: list,
                seed: int, cuda: bool) -> tuple[list[float], int]:
    """Wall seconds of every optimiser step of one fit over ``batches``, and the parameters."""
    import lightning.pytorch as pl
    import torch
    from lightning.pytorch.callbacks import ModelSummary
    from torch.utils.data import DataLoader

    from pact.training import build_module, build_trainer

    pl.seed_everything(seed, verbose=False)
    module = build_module(model_cfg, trainer_cfg, stats, seed=seed)
    durations: list[float] = []

    class StepTimer(pl.Callback):
        def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
            if cuda:
                torch.cuda.synchronize()
            self.start = time.perf_counter()

        def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
            if cuda:
                torch.cuda.synchronize()
            durations.append(time.perf_counter() - self.start)

    with tempfile.TemporaryDirectory(prefix="pact-bench-train-") as run_dir:
        fit = build_trainer(trainer_cfg, run_dir, logger=False, extra_callbacks=[StepTimer()])
        # The model summary is noise here (and counts FLOPs with an extra forward pass).
        fit.callbacks[:] = [c for c in fit.callbacks if not isinstance(c, ModelSummary)]
        fit.fit(module, train_dataloaders=DataLoader(batches, batch_size=None, shuffle=False))
    return durations, int(sum(p.numel() for p in module.parameters()))


def bench_training(model: dict[str, Any], trainer: dict[str, Any], steps: int, warmup: int,
                   max_cpu_batch: int | None, threads: int = 1, seed: int = 0
                   ) -> dict[str, Any]:
    import torch

    set_threads(threads)
    logging.getLogger("lightning.pytorch").setLevel(logging.WARNING)
    warnings.filterwarnings("ignore", module="lightning")
    cuda = torch.cuda.is_available() and trainer.get("accelerator", "auto") in ("auto", "gpu",
                                                                                "cuda")
    preset_batch = int(trainer["batch_size"])
    batch_size = preset_batch
    if not cuda and max_cpu_batch:
        batch_size = min(preset_batch, int(max_cpu_batch))
    config = model_config(model)
    total = max(0, warmup) + steps
    trainer_cfg = {**trainer, "max_steps": total, "checkpoint_every_n_steps": None,
                   "plot_samples": False, "progress_bar": False, "val_check_interval": None,
                   "log_every_n_steps": max(1, total), "batch_size": batch_size,
                   "devices": 1 if cuda else trainer.get("devices", "auto"),
                   "strategy": "auto"}
    batches = [synthetic_batch(config, batch_size, seed + i) for i in range(total)]
    stats = unit_stats(config)

    def timed(model_over: dict[str, Any], trainer_over: dict[str, Any]) -> tuple[dict, int]:
        durations, parameters = _time_steps({**config.to_dict(), **model_over},
                                            {**trainer_cfg, **trainer_over}, stats, batches,
                                            seed, cuda)
        kept = durations[max(0, warmup):]
        if not kept:
            raise RuntimeError(f"training ran {len(durations)} steps, none after {warmup} "
                               "warm-up")
        return summarise(kept, scale=1.0, unit="s"), parameters

    if cuda:
        torch.cuda.reset_peak_memory_stats()
    step, parameters = timed({}, BASELINE)
    out = {
        "model": describe(config), "parameters": parameters,
        "device": "cuda" if cuda else "cpu", "precision": BASELINE["precision"],
        "defaults": dict(zip(("precision", "attention_kernel"), resolve_precision(
            "auto", "auto", "gpu" if cuda else "cpu"))),
        "batch_size": batch_size, "preset_batch_size": preset_batch,
        "seconds_per_step": step,
        "samples_per_s": batch_size / step["median"],
        "peak_rss_mb": peak_rss_mb(),
    }
    if cuda:
        out["cuda_max_memory_allocated_mb"] = torch.cuda.max_memory_allocated() / 2**20
    if not cuda:  # the candidates are CPU questions (issue 31)
        out["candidates"] = {name: timed(m, {**BASELINE, **t})[0]
                             for name, (m, t) in TRAINING_CANDIDATES.items()}
    return out
