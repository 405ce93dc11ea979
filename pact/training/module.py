"""The LightningModule that trains a :class:`PolicyNet` (CVAE or deterministic FACTR baseline).

Optimiser (paper / FACTR, numbers in ``pact.common.paper``): AdamW, lr 3e-4, weight decay 0.05,
linear warm-up then cosine decay.
The curriculum scale is set each step by :class:`~pact.training.callbacks.CurriculumCallback`.
The CVAE's KL weight ramps linearly from 0 to beta over ``kl_warmup_steps`` (0 disables): started
at full weight, the KL term collapses the posterior onto the prior before the decoder has learned
to read z (measured on the toy bimodal task of tests/model/test_model_bimodal.py).
"""

from __future__ import annotations

import math
from typing import Any

import lightning.pytorch as pl
import torch

from pact.common import paper
from pact.config.stages import ATTENTION_KERNELS, SCHEDULERS
from pact.data.sampler import mixed_seed
from pact.data.stats import NormStats
from pact.model.attention import use_explicit_attention
from pact.model.config import ModelConfig
from pact.model.losses import masked_l1
from pact.model.policy import check_stats_match
from pact.model.policy_net import PolicyNet
from pact.model.vit import load_pretrained


def warmup_cosine_factor(step: int, warmup_steps: int, max_steps: int) -> float:
    """lr(step) / lr: linear warm-up over warmup_steps, then 1/2 (1 + cos(pi u)) down to 0."""
    if warmup_steps > 0 and step < warmup_steps:
        return (step + 1) / warmup_steps
    u = (step - warmup_steps) / max(1, max_steps - warmup_steps)
    return 0.5 * (1.0 + math.cos(math.pi * min(max(u, 0.0), 1.0)))


def effective_warmup(warmup_steps: int, max_steps: int) -> int:
    """Warm-up clipped for short runs: min(warmup_steps, max_steps // 10)."""
    return min(int(warmup_steps), max(0, max_steps // 10))


class PolicyModule(pl.LightningModule):
    def __init__(self, model: dict[str, Any], stats: dict[str, Any], lr: float = paper.LR,
                 weight_decay: float = paper.WEIGHT_DECAY,
                 warmup_steps: int = paper.WARMUP_STEPS, scheduler: str = "cosine",
                 kl_warmup_steps: int = 0, seed: int = 0, load_pretrained_vit: bool = True,
                 attention_kernel: str = "fused"):
        super().__init__()
        self.save_hyperparameters()
        if scheduler not in SCHEDULERS:
            raise ValueError(f"trainer.scheduler={scheduler!r}: expected one of {SCHEDULERS}")
        if attention_kernel not in ATTENTION_KERNELS[1:]:  # auto is resolved by build_module
            raise ValueError(f"trainer.attention_kernel={attention_kernel!r}: expected one of "
                             f"{ATTENTION_KERNELS[1:]}")
        self.model_config = ModelConfig.from_dict(model)
        self.stats = NormStats.from_dict(stats, source="PolicyModule stats")
        check_stats_match(self.model_config, self.stats, "PolicyModule stats")
        self.net = PolicyNet(self.model_config)
        vit_path = self.model_config.vit.pretrained_path
        if vit_path and load_pretrained_vit:
            load_pretrained(self.net.encoder.vit, vit_path)
        if attention_kernel == "explicit":  # training steps only; eval and export unchanged
            use_explicit_attention(self.net)
        self.curriculum_scale = 0.0  # written by CurriculumCallback before every training step

    # -- losses -------------------------------------------------------------------------------
    def kl_weight(self, step: int) -> float:
        """beta_t = beta min(1, step / kl_warmup_steps): the KL warm-up."""
        warmup = self.hparams.kl_warmup_steps
        ramp = 1.0 if warmup <= 0 else min(1.0, step / warmup)
        return self.model_config.beta * ramp

    def _noise(self, batch_size: int) -> torch.Tensor | None:
        """eps of the reparameterisation, a function of (seed, step): resuming replays it."""
        if not self.net.is_cvae:
            return None
        generator = torch.Generator().manual_seed(mixed_seed(self.hparams.seed, self.global_step))
        noise = torch.randn(batch_size, self.model_config.latent_dim, generator=generator)
        return noise.to(self.device)

    def training_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> torch.Tensor:
        # Dropout draws from the global generator, whose state a checkpoint does not hold: a
        # generator forked and seeded from (seed, step) makes the masks replay on resume. The
        # masks are stored for backward, so only the forward pass needs the fork.
        devices = [self.device.index or 0] if self.device.type == "cuda" else []
        with torch.random.fork_rng(devices=devices):
            # Negative counters: never the eps generator's seed (counter = step >= 0).
            torch.manual_seed(mixed_seed(self.hparams.seed, -1 - self.global_step))
            out = self.net.compute_loss(batch, curriculum_scale=self.curriculum_scale,
                                        noise=self._noise(batch["action"].shape[0]),
                                        kl_weight=self.kl_weight(self.global_step))
        batch_size = batch["action"].shape[0]
        metrics = {"train/loss": out["loss"], "train/rec": out["rec"], "train/kl": out["kl"],
                   "train/curriculum_scale": float(self.curriculum_scale),
                   "train/kl_weight": self.kl_weight(self.global_step)}
        if self.trainer is not None and self.trainer.optimizers:
            metrics["train/lr"] = self.trainer.optimizers[0].param_groups[0]["lr"]
        metrics.update(self._latent_metrics(out, "train"))
        self.log_dict(metrics, batch_size=batch_size, prog_bar=False)
        self.log("loss", out["loss"], batch_size=batch_size, prog_bar=True, logger=False)
        return out["loss"]

    def validation_step(self, batch: dict[str, torch.Tensor], batch_idx: int) -> None:
        # Lightning puts the net in eval mode here: curriculum scale 0, posterior mean as z.
        out = self.net.compute_loss(batch)
        metrics = {"val/loss": out["loss"], "val/rec": out["rec"], "val/kl": out["kl"]}
        if self.net.is_cvae:
            # What inference sees: the decoder fed the prior mean instead of the posterior.
            context = self.net.encode_batch(batch)
            mu_p, _ = self.net.prior_distribution(context)
            metrics["val/rec_prior_mean"] = masked_l1(
                self.net.decode(context, mu_p), batch["action"], batch["action_is_pad"],
                self.model_config.rec_reduction)
        metrics.update(self._latent_metrics(out, "val"))
        self.log_dict(metrics, batch_size=batch["action"].shape[0], sync_dist=True)

    @staticmethod
    def _latent_metrics(out: dict[str, torch.Tensor], stage: str) -> dict[str, torch.Tensor]:
        metrics: dict[str, torch.Tensor] = {}
        for key in ("prior_var", "posterior_var"):
            if key in out:
                for dim, value in enumerate(out[key]):
                    metrics[f"{stage}/{key}/{dim:02d}"] = value
                metrics[f"{stage}/{key}/mean"] = out[key].mean()
        return metrics

    # -- optimiser ----------------------------------------------------------------------------
    def configure_optimizers(self) -> dict[str, Any]:
        max_steps = self.trainer.max_steps if self.trainer is not None else -1
        if max_steps is None or max_steps <= 0:
            raise ValueError("PolicyModule needs trainer.max_steps > 0 for its LR schedule")
        decay, no_decay = [], []
        for param in self.net.parameters():
            if param.requires_grad:
                # Biases and LayerNorm gains are not decayed (the usual AdamW convention).
                (decay if param.ndim >= 2 else no_decay).append(param)
        optimizer = torch.optim.AdamW(
            [{"params": decay, "weight_decay": self.hparams.weight_decay},
             {"params": no_decay, "weight_decay": 0.0}], lr=self.hparams.lr)
        if self.hparams.scheduler == "constant":
            return {"optimizer": optimizer}
        warmup = effective_warmup(self.hparams.warmup_steps, max_steps)
        schedule = torch.optim.lr_scheduler.LambdaLR(
            optimizer, lambda step: warmup_cosine_factor(step, warmup, max_steps))
        return {"optimizer": optimizer,
                "lr_scheduler": {"scheduler": schedule, "interval": "step", "frequency": 1}}

    # -- checkpoints --------------------------------------------------------------------------
    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["pact_norm_stats"] = self.stats.to_dict()
        checkpoint["pact_model_config"] = self.model_config.to_dict()
        checkpoint["pact_curriculum_scale"] = float(self.curriculum_scale)

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        # A resumed run keeps the statistics it started with, even if the dataset was rebuilt.
        if "pact_norm_stats" in checkpoint:
            self.stats = NormStats.from_dict(checkpoint["pact_norm_stats"], source="checkpoint")
        self.curriculum_scale = float(checkpoint.get("pact_curriculum_scale", 0.0))
