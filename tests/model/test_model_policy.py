"""The exported policy directory and the Policy inference API."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from model_test_utils import fake_stats, random_batch, tiny_config

from pact.data.stats import NormStats
from pact.model import PolicyNet, load_policy, save_policy
from pact.model.policy import Policy

torch.set_num_threads(1)


def raw_observation(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 256, size=(40, 48, 3), dtype=np.uint8)  # resized to 16 x 16
    return image, rng.normal(size=7) * 5.0


@pytest.mark.parametrize("kind", ["cvae", "deterministic"])
def test_export_load_round_trip_gives_same_outputs(tmp_path, kind):
    config = tiny_config(kind)
    torch.manual_seed(0)
    net = PolicyNet(config)
    stats = fake_stats(config)
    out = save_policy(net, stats, tmp_path / "policy")
    assert sorted(p.name for p in out.iterdir()) == ["config.json", "model.safetensors",
                                                     "stats.json"]
    loaded = load_policy(out)
    original = Policy(net, stats)
    image, torque = raw_observation()
    g1, g2 = torch.Generator().manual_seed(5), torch.Generator().manual_seed(5)
    np.testing.assert_allclose(loaded.sample(image, torque, 4, generator=g1),
                               original.sample(image, torque, 4, generator=g2), atol=1e-6)
    chunk = loaded.sample(image, torque, 1)[0]
    np.testing.assert_allclose(loaded.denormalize(chunk),
                               chunk * stats.action_std + stats.action_mean)
    # Exporting again over the same directory replaces it whole.
    save_policy(net, stats, out)
    assert load_policy(out).config == config


def test_sample_shape_and_stochasticity():
    config = tiny_config("cvae")
    policy = Policy(PolicyNet(config), fake_stats(config))
    image, torque = raw_observation()
    chunks = policy.sample(image, torque, num_samples=10)
    assert chunks.shape == (10, config.chunk_size, config.action_dim)
    assert chunks.dtype == np.float32
    assert np.std(chunks, axis=0).mean() > 0  # prior samples differ


def test_prior_mean_first_prepends_the_mean_chunk_and_keeps_the_sample_draws():
    config = tiny_config("cvae")
    policy = Policy(PolicyNet(config).eval(), fake_stats(config))
    image, torque = raw_observation()
    plain = policy.sample(image, torque, 5, generator=torch.Generator().manual_seed(3))
    both = policy.sample(image, torque, 5, generator=torch.Generator().manual_seed(3),
                         prior_mean_first=True)
    assert both.shape == (6, config.chunk_size, config.action_dim)
    np.testing.assert_allclose(both[1:], plain, atol=1e-6)  # the same M samples
    with torch.inference_mode():  # row 0 is the decoder at z = mu_p
        image_t, torque_t = policy.preprocess(image[None], torque[None])
        context = policy.net.encode(image_t, torque_t, 0.0)
        mean = policy.net.decode(context, policy.net.prior_distribution(context)[0])[0]
    np.testing.assert_allclose(both[0], mean.numpy(), atol=1e-6)
    assert not np.allclose(both[0], both[1])


def test_deterministic_policy_returns_identical_samples():
    config = tiny_config("deterministic")
    policy = Policy(PolicyNet(config), fake_stats(config))
    chunks = policy.sample(*raw_observation(), num_samples=10)
    assert chunks.shape == (10, config.chunk_size, config.action_dim)
    assert np.all(chunks == chunks[:1])


def test_batched_sampling_equals_per_sample_decoding():
    config = tiny_config("cvae")
    net = PolicyNet(config).eval()
    batch = random_batch(config, batch=2)
    noise = torch.randn(2, 6, config.latent_dim)
    with torch.no_grad():
        context = net.encode(batch["image"], batch["external_torque"])
        batched = net.sample_chunks(context, 6, noise=noise)
        mu, logvar = net.prior_distribution(context)
        for b in range(2):
            for m in range(6):
                z = mu[b] + torch.exp(0.5 * logvar[b]) * noise[b, m]
                one = net.decode(context[b:b + 1], z[None])[0]
                torch.testing.assert_close(batched[b, m], one, atol=1e-5, rtol=1e-5)


def test_policy_encodes_once_for_all_samples(monkeypatch):
    config = tiny_config("cvae")
    policy = Policy(PolicyNet(config), fake_stats(config))
    calls = []
    original = policy.net.encoder.forward
    monkeypatch.setattr(policy.net.encoder, "forward",
                        lambda *a, **k: calls.append(a[0].shape[0]) or original(*a, **k))
    decoder_batches = []
    original_decoder = policy.net.decoder.forward
    monkeypatch.setattr(policy.net.decoder, "forward",
                        lambda m: decoder_batches.append(m.shape[0]) or original_decoder(m))
    policy.sample(*raw_observation(), num_samples=10)
    assert calls == [1] and decoder_batches == [10]


def test_preprocess_z_scores_torque_and_resizes():
    config = tiny_config("cvae")
    stats = fake_stats(config)
    policy = Policy(PolicyNet(config), stats)
    image, torque = raw_observation()
    image_t, torque_t = policy.preprocess(image[None], torque[None])
    assert image_t.shape == (1, 3, 16, 16) and 0.0 <= float(image_t.min()) <= 1.0
    np.testing.assert_allclose(torque_t[0].numpy(), (torque - stats.torque_mean) /
                               stats.torque_std, rtol=1e-5)


def test_predict_prior_posterior_batched():
    config = tiny_config("cvae")
    stats = fake_stats(config)
    policy = Policy(PolicyNet(config), stats)
    rng = np.random.default_rng(0)
    n = 5
    images = rng.integers(0, 256, size=(n, 16, 16, 3), dtype=np.uint8)
    torques = rng.normal(size=(n, 7))
    actions = rng.normal(size=(n, config.chunk_size, config.action_dim))
    is_pad = np.zeros((n, config.chunk_size), dtype=bool)
    is_pad[1, 3:] = True
    out = policy.predict_prior_posterior(images, torques, actions, is_pad, batch_size=2)
    assert set(out) == {"prior_mu", "prior_logvar", "posterior_mu", "posterior_logvar"}
    assert all(v.shape == (n, config.latent_dim) for v in out.values())
    single = policy.predict_prior_posterior(images[1:2], torques[1:2], actions[1:2], is_pad[1:2])
    np.testing.assert_allclose(single["posterior_mu"][0], out["posterior_mu"][1], atol=1e-5)
    # Padded steps do not influence the posterior.
    changed = actions.copy()
    changed[1, 3:] += 100.0
    changed[0] += 1.0  # ...while valid steps do
    again = policy.predict_prior_posterior(images, torques, changed, is_pad)
    np.testing.assert_allclose(again["posterior_mu"][1], out["posterior_mu"][1], atol=1e-5)
    assert not np.allclose(again["posterior_mu"][0], out["posterior_mu"][0], atol=1e-4)
    # The prior never sees the actions.
    np.testing.assert_allclose(again["prior_mu"], out["prior_mu"], atol=1e-6)
    with pytest.raises(ValueError, match="deterministic policy has no latent"):
        det = tiny_config("deterministic")
        Policy(PolicyNet(det), stats).predict_prior_posterior(images, torques, actions)


def test_load_refuses_mismatched_stats(tmp_path):
    config = tiny_config("cvae")
    out = save_policy(PolicyNet(config), fake_stats(config), tmp_path / "policy")
    wrong = NormStats(np.zeros(6), np.ones(6), np.zeros(7), np.ones(7))
    wrong.save(out / "stats.json")
    with pytest.raises(ValueError, match="stats.json: action stats have 6 dims.*action_dim=3"):
        load_policy(out)


def test_load_errors_name_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="exported policy directory not found"):
        load_policy(tmp_path / "missing")
    config = tiny_config("cvae")
    out = save_policy(PolicyNet(config), fake_stats(config), tmp_path / "policy")
    (out / "model.safetensors").write_bytes(b"not a tensor file")
    with pytest.raises(ValueError, match="model.safetensors: not a valid safetensors file"):
        load_policy(out)
    out = save_policy(PolicyNet(config), fake_stats(config), tmp_path / "policy")
    raw = json.loads((out / "config.json").read_text())
    raw["model"]["d_model"] = 64
    (out / "config.json").write_text(json.dumps(raw))
    with pytest.raises(ValueError, match="weights do not fit"):
        load_policy(out)
    raw["model"]["colour"] = "red"
    (out / "config.json").write_text(json.dumps(raw))
    with pytest.raises(ValueError, match="config.json: unknown keys \\['colour'\\]"):
        load_policy(out)


def test_policy_sample_scales_the_torque_change_by_the_torque_std():
    config = tiny_config("deterministic", torque_change_token=True)
    policy = Policy(PolicyNet(config).eval(), fake_stats(config))
    change = np.linspace(-2.0, 2.0, 7)
    np.testing.assert_allclose(policy.torque_change_tensor(change[None]).numpy()[0],
                               change / policy.stats.torque_std, rtol=1e-6)
    image = np.zeros((20, 20, 3), dtype=np.uint8)
    chunk = policy.sample(image, np.zeros(7), 1, torque_change=change)
    assert chunk.shape == (1, config.chunk_size, config.action_dim)
    with pytest.raises(ValueError, match="torque_change_token"):
        policy.sample(image, np.zeros(7), 1)
