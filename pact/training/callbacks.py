"""Lightning callbacks: FACTR's curriculum, and a plot of sampled chunks at each validation."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import lightning.pytorch as pl
import torch

from pact.model.curriculum import curriculum_scale


class CurriculumCallback(pl.Callback):
    """Sets ``module.curriculum_scale`` before every training step from the schedule.

    The scale is a function of (global_step, max_steps) only, so a resumed run continues the
    schedule exactly; the last value is also saved in the checkpoint for inspection. Validation
    and inference always use scale 0 (the network ignores the scale outside training mode).
    """

    def __init__(self) -> None:
        self.last_scale = 0.0

    def on_train_batch_start(self, trainer: pl.Trainer, pl_module: pl.LightningModule,
                             batch: Any, batch_idx: int) -> None:
        if trainer.max_steps is None or trainer.max_steps <= 0:
            raise ValueError("CurriculumCallback needs trainer.max_steps > 0")
        config = pl_module.model_config.curriculum
        self.last_scale = curriculum_scale(config, trainer.global_step, trainer.max_steps)
        pl_module.curriculum_scale = self.last_scale

    def state_dict(self) -> dict[str, Any]:
        return {"last_scale": self.last_scale}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        self.last_scale = float(state_dict.get("last_scale", 0.0))


class SampledChunkPlotCallback(pl.Callback):
    """After each validation: M prior samples vs the ground truth chunk, for one val example.

    The figure goes to wandb when the trainer's logger is a WandbLogger, and as a PNG into
    ``save_dir`` when one is given. The deterministic policy draws its single prediction.
    """

    def __init__(self, num_samples: int = 10, save_dir: str | Path | None = None,
                 max_joints: int = 7) -> None:
        self.num_samples = num_samples
        self.save_dir = Path(save_dir) if save_dir is not None else None
        self.max_joints = max_joints
        self._example: dict[str, torch.Tensor] | None = None

    def on_validation_batch_end(self, trainer: pl.Trainer, pl_module: pl.LightningModule,
                                outputs: Any, batch: Any, batch_idx: int,
                                dataloader_idx: int = 0) -> None:
        if batch_idx == 0 and dataloader_idx == 0:
            self._example = {k: v[:1].detach() for k, v in batch.items()
                             if isinstance(v, torch.Tensor)}

    def on_validation_epoch_end(self, trainer: pl.Trainer, pl_module: pl.LightningModule
                                ) -> None:
        if self._example is None or trainer.sanity_checking or not trainer.is_global_zero:
            return
        example, self._example = self._example, None
        net = pl_module.net
        with torch.no_grad():
            context = net.encode_batch(example)
            samples = net.sample_chunks(context, self.num_samples)[0].float().cpu().numpy()
        figure = plot_sampled_chunks(samples, example["action"][0].float().cpu().numpy(),
                                     example["action_is_pad"][0].cpu().numpy(), self.max_joints,
                                     title=f"step {trainer.global_step}")
        try:
            self._publish(trainer, figure)
        finally:
            import matplotlib.pyplot as plt

            plt.close(figure)

    def _publish(self, trainer: pl.Trainer, figure: Any) -> None:
        if self.save_dir is not None:
            self.save_dir.mkdir(parents=True, exist_ok=True)
            figure.savefig(self.save_dir / f"sampled_chunks_{trainer.global_step:07d}.png",
                           dpi=80)
        from lightning.pytorch.loggers import WandbLogger

        for logger in trainer.loggers:
            if isinstance(logger, WandbLogger):
                import wandb

                logger.experiment.log({"val/sampled_chunks": wandb.Image(figure),
                                       "trainer/global_step": trainer.global_step})


def plot_sampled_chunks(samples: Any, truth: Any, is_pad: Any, max_joints: int = 7,
                        title: str = "") -> Any:
    """samples (M, K+1, d_a), truth (K+1, d_a), is_pad (K+1,) -> a matplotlib Figure."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    joints = min(samples.shape[-1], max_joints)
    figure, axes = plt.subplots(joints, 1, figsize=(6, 1.4 * joints), sharex=True, squeeze=False)
    valid = ~is_pad.astype(bool)
    steps = range(samples.shape[1])
    for j, ax in enumerate(axes[:, 0]):
        for sample in samples:
            ax.plot(steps, sample[:, j], color="tab:blue", alpha=0.4, linewidth=0.8)
        ax.plot([s for s in steps if valid[s]], truth[valid, j], color="black", linewidth=1.5)
        ax.set_ylabel(f"q{j + 1}")
    axes[0, 0].set_title(f"{samples.shape[0]} sampled chunks (blue) vs ground truth {title}")
    axes[-1, 0].set_xlabel("chunk step")
    figure.tight_layout()
    return figure
