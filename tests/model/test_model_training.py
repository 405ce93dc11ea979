"""PolicyModule through a real Lightning Trainer on CPU: train, resume exactly, export, load."""

from __future__ import annotations

import math

import lightning.pytorch as pl
import numpy as np
import pytest
import torch
from model_test_utils import fake_stats, tiny_config
from torch.utils.data import DataLoader, Dataset

from pact.data.stats import NormStats
from pact.model import load_policy
from pact.model.policy import Policy
from pact.training import (
    CurriculumCallback,
    PolicyModule,
    build_module,
    build_trainer,
    export_policy,
)
from pact.training.module import effective_warmup, warmup_cosine_factor

torch.set_num_threads(1)


class SyntheticChunks(Dataset):
    """Fixed random samples shaped like the data module's items."""

    def __init__(self, n: int, chunk: int, action_dim: int, seed: int):
        g = torch.Generator().manual_seed(seed)
        self.image = torch.rand(n, 3, 16, 16, generator=g)
        self.torque = torch.randn(n, 7, generator=g)
        self.action = torch.randn(n, chunk, action_dim, generator=g)
        self.is_pad = torch.zeros(n, chunk, dtype=torch.bool)
        self.is_pad[::3, chunk // 2:] = True

    def __len__(self) -> int:
        return len(self.image)

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        return {"image": self.image[i], "external_torque": self.torque[i],
                "action": self.action[i], "action_is_pad": self.is_pad[i]}


class SyntheticDataModule(pl.LightningDataModule):
    def __init__(self, chunk: int, action_dim: int, batch_size: int = 4):
        super().__init__()
        self.train_set = SyntheticChunks(12, chunk, action_dim, seed=1)  # 3 batches per epoch
        self.val_set = SyntheticChunks(4, chunk, action_dim, seed=2)
        self.batch_size = batch_size

    def train_dataloader(self) -> DataLoader:
        return DataLoader(self.train_set, batch_size=self.batch_size, shuffle=False)

    def val_dataloader(self) -> DataLoader:
        return DataLoader(self.val_set, batch_size=self.batch_size)


TRAINER = dict(max_steps=6, lr=1e-3, weight_decay=0.05, warmup_steps=250, scheduler="cosine",
               kl_warmup_steps=10, precision="32-true", accelerator="cpu", devices=1,
               val_check_interval=3, log_every_n_steps=1, checkpoint_every_n_steps=3,
               plot_samples=True, progress_bar=False)


class StopAt(pl.Callback):
    def __init__(self, step: int):
        self.step = step

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        if trainer.global_step >= self.step:
            trainer.should_stop = True


def make_module(kind: str, trainer_cfg: dict = TRAINER, **model
                ) -> tuple[PolicyModule, NormStats]:
    config = tiny_config(kind, curriculum={"start_scale": 7.0, "space": "latent"}, **model)
    stats = fake_stats(config)
    pl.seed_everything(0, verbose=False)
    return build_module(config.to_dict(), trainer_cfg, stats, seed=3), stats


def fit(kind: str, run_dir, stop_at: int | None = None, ckpt_path=None,
        trainer_cfg: dict = TRAINER, **model) -> PolicyModule:
    module, _ = make_module(kind, trainer_cfg, **model)
    extra = [StopAt(stop_at)] if stop_at else []
    trainer = build_trainer(trainer_cfg, run_dir, logger=False, extra_callbacks=extra)
    trainer.fit(module, datamodule=SyntheticDataModule(module.model_config.chunk_size,
                                                       module.model_config.action_dim),
                ckpt_path=ckpt_path)
    return module


@pytest.mark.parametrize("kind", ["cvae", "deterministic"])
def test_train_resume_reproduces_and_export_loads(tmp_path, kind):
    straight = fit(kind, tmp_path / "straight")
    assert straight.trainer.global_step == 6
    metrics = straight.trainer.logged_metrics
    assert math.isfinite(float(metrics["train/loss"])) and "val/rec" in metrics
    # Step 5 of 6 is halfway through the decay phase (hold 2/3): the curriculum scale is 3.5.
    assert float(metrics["train/curriculum_scale"]) == pytest.approx(3.5, abs=0.05)
    if kind == "cvae":
        assert "train/prior_var/00" in metrics and "val/rec_prior_mean" in metrics
        assert list((tmp_path / "straight" / "plots").glob("sampled_chunks_*.png"))

    fit(kind, tmp_path / "interrupted", stop_at=3)
    checkpoint = tmp_path / "interrupted" / "checkpoints" / "step0000003.ckpt"
    assert checkpoint.is_file()
    saved = torch.load(checkpoint, map_location="cpu", weights_only=False)
    assert saved["pact_norm_stats"] == straight.stats.to_dict()
    assert saved["global_step"] == 3
    resumed = fit(kind, tmp_path / "resumed", ckpt_path=checkpoint)
    assert resumed.trainer.global_step == 6
    for (name, a), (_, b) in zip(straight.net.state_dict().items(),
                                 resumed.net.state_dict().items()):
        torch.testing.assert_close(a, b, atol=1e-6, rtol=1e-5, msg=f"{name} differs")

    # The exported directory loads without Lightning and predicts what the module predicts.
    policy_dir = export_policy(straight, tmp_path / "policy")
    policy = load_policy(policy_dir)
    image = np.random.default_rng(0).integers(0, 256, size=(24, 24, 3), dtype=np.uint8)
    torque = np.linspace(-3, 3, 7)
    g1, g2 = torch.Generator().manual_seed(1), torch.Generator().manual_seed(1)
    np.testing.assert_allclose(policy.sample(image, torque, 3, generator=g1),
                               Policy(straight.net, straight.stats).sample(image, torque, 3,
                                                                           generator=g2),
                               atol=1e-6)
    # So does the Lightning checkpoint, stats included.
    reloaded = PolicyModule.load_from_checkpoint(checkpoint, map_location="cpu")
    assert reloaded.stats.to_dict() == straight.stats.to_dict()


def test_explicit_attention_kernel_trains_and_resumes_bit_exactly(tmp_path):
    # Its dropout masks come from the global generator too, which training_step forks per step.
    trainer_cfg = {**TRAINER, "attention_kernel": "explicit", "plot_samples": False}
    straight = fit("cvae", tmp_path / "straight", trainer_cfg=trainer_cfg, dropout=0.1)
    assert any(type(m).__name__ == "ExplicitMultiheadAttention" for m in straight.net.modules())
    fit("cvae", tmp_path / "interrupted", stop_at=3, trainer_cfg=trainer_cfg, dropout=0.1)
    resumed = fit("cvae", tmp_path / "resumed", trainer_cfg=trainer_cfg, dropout=0.1,
                  ckpt_path=tmp_path / "interrupted" / "checkpoints" / "step0000003.ckpt")
    for (name, a), (_, b) in zip(straight.net.state_dict().items(),
                                 resumed.net.state_dict().items()):
        torch.testing.assert_close(a, b, atol=1e-6, rtol=1e-5, msg=f"{name} differs")
    # The same seed with torch's kernels trains other weights (another mask stream).
    fused = fit("cvae", tmp_path / "fused", trainer_cfg={**trainer_cfg, "attention_kernel":
                                                         "fused"}, dropout=0.1)
    assert not torch.equal(fused.net.decoder.head[0].weight, straight.net.decoder.head[0].weight)


def test_lr_schedule_and_warmup_clipping():
    assert effective_warmup(250, 20000) == 250
    assert effective_warmup(250, 100) == 10  # short runs: max_steps // 10
    assert warmup_cosine_factor(0, 10, 100) == pytest.approx(0.1)
    assert warmup_cosine_factor(9, 10, 100) == pytest.approx(1.0)
    assert warmup_cosine_factor(55, 10, 100) == pytest.approx(0.5)
    assert warmup_cosine_factor(100, 10, 100) == pytest.approx(0.0)


def test_kl_warmup_and_config_errors():
    module, _ = make_module("cvae")
    assert module.hparams.kl_warmup_steps == 1  # clipped to max_steps // 5 = 1
    assert module.kl_weight(0) == 0.0 and module.kl_weight(1) == 1.0
    with pytest.raises(ValueError, match="unknown keys \\['max_stpes'\\]"):
        build_module(tiny_config().to_dict(), {"max_stpes": 3}, fake_stats(tiny_config()))
    with pytest.raises(ValueError, match="scheduler='linear'"):
        PolicyModule(tiny_config().to_dict(), fake_stats(tiny_config()).to_dict(),
                     scheduler="linear")
    wrong = NormStats(np.zeros(5), np.ones(5), np.zeros(7), np.ones(7))
    with pytest.raises(ValueError, match="action stats have 5 dims"):
        PolicyModule(tiny_config().to_dict(), wrong.to_dict())


def test_curriculum_callback_state_round_trip():
    callback = CurriculumCallback()
    callback.last_scale = 4.2
    restored = CurriculumCallback()
    restored.load_state_dict(callback.state_dict())
    assert restored.last_scale == 4.2
