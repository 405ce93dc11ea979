"""Unit tests of the networks, losses and curriculum operators (fast, CPU)."""

from __future__ import annotations

import math

import pytest
import torch
from model_test_utils import random_batch, tiny_config

from pact.model.config import CurriculumConfig, ModelConfig
from pact.model.curriculum import (
    blur_feature,
    blur_image,
    corrupt,
    curriculum_scale,
    downsample_feature,
    downsample_image,
    gaussian_kernel_1d,
)
from pact.model.losses import kl_diag_gaussians, masked_l1
from pact.model.policy_net import PolicyNet

torch.set_num_threads(1)


# -- shapes -----------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["cvae", "deterministic"])
def test_shapes(kind):
    config = tiny_config(kind)
    net = PolicyNet(config)
    batch = random_batch(config, batch=5)
    context = net.encode(batch["image"], batch["external_torque"])
    assert context.shape == (5, 2, config.d_model)  # H^E (B, 2, d)
    out = net.compute_loss(batch, curriculum_scale=3.0)
    assert out["loss"].shape == () and torch.isfinite(out["loss"])
    net.eval()
    chunks = net.sample_chunks(context, num_samples=7)
    assert chunks.shape == (5, 7, config.chunk_size, config.action_dim)  # (B, M, K+1, d_a)
    if kind == "cvae":
        assert out["prior_var"].shape == (config.latent_dim,)
        assert out["posterior_var"].shape == (config.latent_dim,)
        mu, logvar = net.prior_distribution(context)
        assert mu.shape == logvar.shape == (5, config.latent_dim)
        z = torch.randn(5, config.latent_dim)
        assert net.decode(context, z).shape == (5, config.chunk_size, config.action_dim)
    else:
        assert float(out["kl"]) == 0.0 and "prior_var" not in out
        assert net.decode(context).shape == (5, config.chunk_size, config.action_dim)


def test_paper_size_config_builds():
    """The default config (paper: ViT-B/16 at 224, d_model 512, 4/6 layers) is consistent."""
    config = ModelConfig()
    assert (config.vit.width, config.vit.depth, config.d_model) == (768, 12, 512)
    assert (config.chunk_size, config.latent_dim, config.beta) == (100, 16, 1.0)


def test_config_errors_name_the_key():
    with pytest.raises(ValueError, match="unknown keys \\['d_modle'\\]"):
        ModelConfig.from_dict({"d_modle": 3})
    with pytest.raises(ValueError, match="model.kind='vae'"):
        ModelConfig.from_dict({"kind": "vae"})
    with pytest.raises(ValueError, match="image_size=20 is not a multiple"):
        ModelConfig.from_dict({"image_size": 20})
    with pytest.raises(ValueError, match="curriculum.schedule"):
        ModelConfig.from_dict({"curriculum": {"schedule": "sigmoid"}})


# -- losses -----------------------------------------------------------------------------------
def test_kl_matches_torch_distributions():
    g = torch.Generator().manual_seed(1)
    mu_q, mu_p = torch.randn(6, 16, generator=g), torch.randn(6, 16, generator=g)
    logvar_q, logvar_p = torch.randn(6, 16, generator=g), torch.randn(6, 16, generator=g)
    q = torch.distributions.Normal(mu_q, torch.exp(0.5 * logvar_q))
    p = torch.distributions.Normal(mu_p, torch.exp(0.5 * logvar_p))
    expected = torch.distributions.kl_divergence(q, p).sum(-1)
    torch.testing.assert_close(kl_diag_gaussians(mu_q, logvar_q, mu_p, logvar_p), expected)
    assert torch.all(kl_diag_gaussians(mu_q, logvar_q, mu_q, logvar_q).abs() < 1e-6)


def test_masked_l1_ignores_padding():
    target = torch.zeros(2, 4, 3)
    predicted = torch.ones(2, 4, 3)
    is_pad = torch.tensor([[False, False, True, True], [False, False, False, False]])
    predicted[0, 2:] = 1000.0  # garbage past the episode end must not count
    assert float(masked_l1(predicted, target, is_pad, "mean")) == pytest.approx(1.0)
    # sum_steps: summed over the 2 + 4 valid steps, averaged over d_a and the batch of 2.
    assert float(masked_l1(predicted, target, is_pad, "sum_steps")) == pytest.approx(3.0)
    predicted.requires_grad_(True)
    masked_l1(predicted, target, is_pad).backward()
    assert torch.all(predicted.grad[0, 2:] == 0) and torch.all(predicted.grad[1] != 0)
    with pytest.raises(ValueError, match="every action step"):
        masked_l1(predicted, target, torch.ones(2, 4, dtype=torch.bool))


def test_cvae_loss_is_rec_plus_beta_kl():
    config = tiny_config("cvae", beta=0.5)
    out = PolicyNet(config).compute_loss(random_batch(config))
    torch.testing.assert_close(out["loss"], out["rec"] + 0.5 * out["kl"])
    assert float(out["kl"].detach()) >= 0.0


# -- curriculum -------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("schedule", "step", "expected"),
    [
        ("linear", 0, 7.0), ("linear", 600, 7.0), ("linear", 800, 3.5), ("linear", 1000, 0.0),
        ("cos", 600, 7.0), ("cos", 800, 3.5), ("cos", 700, 7.0 * 0.5 * (1 + math.cos(math.pi / 4))),
        ("cos", 1000, 0.0),
        ("exp", 600, 7.0), ("exp", 1000, 0.0),
        ("exp", 800, 7.0 * (math.exp(-2.5) - math.exp(-5)) / (1 - math.exp(-5))),
        ("step", 600, 7.0), ("step", 610, 7.0), ("step", 640, 6.3), ("step", 999, 0.7),
        ("step", 1000, 0.0),
        ("const", 1000, 7.0), ("none", 0, 0.0),
    ],
)
def test_curriculum_scale_at_chosen_steps(schedule, step, expected):
    config = CurriculumConfig(start_scale=7.0, schedule=schedule, hold_fraction=0.6)
    assert curriculum_scale(config, step, 1000) == pytest.approx(expected, abs=1e-9)


def test_curriculum_default_holds_two_thirds():
    config = CurriculumConfig()  # paper: latent blur, start 7, linear, hold 2/3
    assert curriculum_scale(config, 666, 999) == 7.0
    assert 0 < curriculum_scale(config, 800, 999) < 7.0
    assert curriculum_scale(config, 999, 999) == 0.0


def test_blur_of_a_delta_is_the_gaussian_kernel():
    sigma = 2.0
    feature = torch.zeros(1, 41)
    feature[0, 20] = 1.0
    blurred = blur_feature(feature, sigma)[0]
    offsets = torch.arange(-6, 7, dtype=torch.float64)
    kernel = torch.exp(-0.5 * (offsets / sigma) ** 2)
    kernel = (kernel / kernel.sum()).float()
    torch.testing.assert_close(blurred[14:27], kernel)
    assert torch.all(blurred[:14] == 0) and torch.all(blurred[27:] == 0)
    assert float(blurred.sum()) == pytest.approx(1.0)
    assert gaussian_kernel_1d(7.0, torch.float32, torch.device("cpu")).numel() == 2 * 21 + 1


def test_blur_image_preserves_constant_images_and_smooths_edges():
    image = torch.full((2, 3, 10, 10), 0.4)
    torch.testing.assert_close(blur_image(image, 3.0), image)  # replicate padding: no dark rim
    step = torch.zeros(1, 1, 8, 8)
    step[..., 4:] = 1.0
    blurred = blur_image(step, 1.0)
    assert 0.0 < float(blurred[0, 0, 0, 3]) < 0.5 < float(blurred[0, 0, 0, 4]) < 1.0


def test_downsample_operators():
    feature = torch.arange(8.0).view(1, 8)
    torch.testing.assert_close(downsample_feature(feature, 2.0),
                               torch.tensor([[0.5, 0.5, 2.5, 2.5, 4.5, 4.5, 6.5, 6.5]]))
    image = torch.rand(1, 3, 8, 8)
    down = downsample_image(image, 4.0)
    assert down.shape == image.shape
    torch.testing.assert_close(down[0, :, 0, 0], image[0, :, :4, :4].mean(dim=(1, 2)))


@pytest.mark.parametrize("operator", ["blur", "downsample"])
@pytest.mark.parametrize("space", ["latent", "pixel"])
def test_scale_zero_is_identity(operator, space):
    x = torch.rand(2, 3, 8, 8) if space == "pixel" else torch.rand(2, 32)
    assert corrupt(x, operator, space, 0.0) is x
    assert not torch.equal(corrupt(x, operator, space, 2.0), x)


@pytest.mark.parametrize("space", ["latent", "pixel"])
def test_curriculum_only_acts_in_training_mode(space):
    config = tiny_config("deterministic", curriculum={"space": space, "start_scale": 7.0})
    net = PolicyNet(config)
    batch = random_batch(config)
    net.train()
    clean = net.encode(batch["image"], batch["external_torque"], 0.0)
    blurred = net.encode(batch["image"], batch["external_torque"], 7.0)
    assert not torch.allclose(clean, blurred)
    net.eval()
    torch.testing.assert_close(net.encode(batch["image"], batch["external_torque"], 7.0),
                               net.encode(batch["image"], batch["external_torque"], 0.0))
    torch.testing.assert_close(net.encode(batch["image"], batch["external_torque"], 7.0), clean)


@pytest.mark.parametrize("name", ["cvae", "deterministic"])
def test_model_options_compose_to_valid_configs(name):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    import pact.config.registry  # noqa: F401  (registers the typed schema)
    from pact.common import paper
    from pact.config.cli import CONF_DIR
    from pact.training.trainer import check_trainer_config

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=[f"model={name}", "preset=paper"])
    config = ModelConfig.from_dict(OmegaConf.to_container(cfg.model))
    assert config.kind == name and config.curriculum.start_scale == 7.0
    assert (config.d_model, config.n_encoder_layers, config.n_decoder_layers) == (512, 4, 6)
    assert config == ModelConfig(name=name, kind=name)  # paper preset = the dataclass defaults

    trainer = OmegaConf.to_container(cfg.trainer)
    check_trainer_config(trainer)
    assert (trainer["lr"], trainer["weight_decay"], trainer["warmup_steps"]) == (
        paper.LR, paper.WEIGHT_DECAY, paper.WARMUP_STEPS) == (3e-4, 0.05, 250)


# -- model.joint_position_token ----------------------------------------------------------------
@pytest.mark.parametrize("kind", ["cvae", "deterministic"])
def test_joint_position_token_is_a_third_context_token_the_output_depends_on(kind):
    config = tiny_config(kind, joint_position_token=True)
    net = PolicyNet(config).eval()
    batch = random_batch(config, batch=3)
    q = torch.randn(3, config.action_dim)
    context = net.encode(batch["image"], batch["external_torque"], 0.0, q)
    assert context.shape == (3, 3, config.d_model)  # vision, force, joint position
    moved = net.encode(batch["image"], batch["external_torque"], 0.0, q + 1.0)
    assert not torch.allclose(context, moved)
    out = net.compute_loss({**batch, "joint_position": q})
    assert torch.isfinite(out["loss"])
    with pytest.raises(ValueError, match="joint_position_token"):
        net.encode(batch["image"], batch["external_torque"])


def test_joint_position_token_off_ignores_q_and_keeps_the_papers_parameters():
    torch.manual_seed(0)
    paper = PolicyNet(tiny_config("cvae"))
    torch.manual_seed(0)
    again = PolicyNet(tiny_config("cvae", joint_position_token=False))
    for (name, a), (_, b) in zip(paper.state_dict().items(), again.state_dict().items()):
        assert torch.equal(a, b), name  # same parameters, same initial values
    batch = random_batch(tiny_config("cvae"), batch=2)
    paper.eval()
    with_q = paper.encode(batch["image"], batch["external_torque"], 0.0, torch.randn(2, 3))
    assert torch.equal(with_q, paper.encode(batch["image"], batch["external_torque"]))


# -- model.torque_change_token ----------------------------------------------------------------
@pytest.mark.parametrize("joint_position_token", [False, True])
def test_torque_change_token_is_one_more_context_token_the_output_depends_on(
        joint_position_token):
    config = tiny_config("cvae", torque_change_token=True,
                         joint_position_token=joint_position_token)
    net = PolicyNet(config).eval()
    batch = random_batch(config, batch=3)
    q = torch.randn(3, config.action_dim) if joint_position_token else None
    change = torch.randn(3, config.torque_dim)
    context = net.encode(batch["image"], batch["external_torque"], 0.0, q, change)
    assert context.shape == (3, 3 + int(joint_position_token), config.d_model)
    moved = net.encode(batch["image"], batch["external_torque"], 0.0, q, change + 1.0)
    assert not torch.allclose(context, moved)
    full = {**batch, "torque_change": change, **({"joint_position": q} if q is not None else {})}
    assert torch.isfinite(net.compute_loss(full)["loss"])
    torch.testing.assert_close(net.encode_batch(full), context)
    with pytest.raises(ValueError, match="torque_change_token"):
        net.encode(batch["image"], batch["external_torque"], 0.0, q)

