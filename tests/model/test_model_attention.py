"""trainer.attention_kernel=explicit (pact/model/attention.py): the same math as torch's kernels,
the same weights, the same inference; only the training step's kernels and mask stream differ."""

from __future__ import annotations

import pytest
import torch
from model_test_utils import random_batch, tiny_config
from torch import nn

from pact.model import vit
from pact.model.attention import (
    ExplicitMultiheadAttention,
    UniformMaskDropout,
    explicit_attention,
    uniform_dropout,
    use_explicit_attention,
)
from pact.model.policy_net import PolicyNet


def _mha(dropout: float = 0.1) -> nn.MultiheadAttention:
    torch.manual_seed(0)
    return nn.MultiheadAttention(16, 4, dropout=dropout, batch_first=True)


@pytest.mark.parametrize("mask_kind", ["none", "bool", "float"])
def test_explicit_attention_matches_torch_without_dropout(mask_kind):
    mha = _mha().eval()
    query, memory = torch.randn(3, 5, 16), torch.randn(3, 7, 16)
    hidden = torch.zeros(3, 7, dtype=torch.bool)
    hidden[0, 4:] = True
    mask = {"none": None, "bool": hidden,
            "float": torch.zeros(3, 7).masked_fill(hidden, float("-inf"))}[mask_kind]
    expected, _ = mha(query, memory, memory, key_padding_mask=mask, need_weights=False)
    use_explicit_attention(mha)
    assert type(mha) is ExplicitMultiheadAttention
    got = mha.explicit_forward(query, memory, memory, mask, dropout_p=0.0)
    torch.testing.assert_close(got, expected, rtol=1e-5, atol=1e-6)


def test_explicit_vit_attention_matches_sdpa():
    torch.manual_seed(0)
    attention = vit.Attention(16, 2)
    x = torch.randn(2, 9, 16)
    expected = attention(x)
    use_explicit_attention(attention)
    torch.testing.assert_close(attention.train()(x), expected, rtol=1e-5, atol=1e-6)


def test_uniform_dropout_keeps_the_rate_and_the_mean():
    torch.manual_seed(0)
    x = torch.ones(200_000)
    dropped = uniform_dropout(x, 0.1)
    assert abs(float((dropped == 0).float().mean()) - 0.1) < 0.005
    assert abs(float(dropped.mean()) - 1.0) < 0.01
    values = dropped.unique()
    assert values.tolist()[0] == 0.0 and len(values) == 2
    assert float(values[1]) == pytest.approx(1 / 0.9)


def test_attention_dropout_is_unbiased_in_training():
    mha = _mha(dropout=0.3)
    query = torch.randn(1, 4, 16)
    expected, _ = mha.eval()(query, query, query, need_weights=False)
    use_explicit_attention(mha)
    mha.train()
    torch.manual_seed(1)
    draws = torch.stack([mha(query, query, query, need_weights=False)[0] for _ in range(4000)])
    assert not torch.allclose(draws[0], expected)  # dropout acts in training
    torch.testing.assert_close(draws.mean(0), expected, rtol=0, atol=0.02)


def test_policy_keeps_weights_and_inference():
    config = tiny_config(dropout=0.1)
    torch.manual_seed(0)
    net = PolicyNet(config).eval()
    batch = random_batch(config)
    noise = torch.randn(batch["image"].shape[0], 3, config.latent_dim)
    before_state = {k: v.clone() for k, v in net.state_dict().items()}
    before = net.sample_chunks(net.encode_batch(batch), 3, noise)

    changed = use_explicit_attention(net)
    # every nn.MultiheadAttention, the ViT's attention and every nn.Dropout
    expected = sum(type(m) in (nn.MultiheadAttention, nn.Dropout, vit.Attention)
                   for m in PolicyNet(config).modules())
    assert changed == expected > 0
    assert all(type(m) is not nn.Dropout for m in net.modules())
    assert any(type(m) is UniformMaskDropout for m in net.modules())
    after_state = net.state_dict()
    assert after_state.keys() == before_state.keys()
    assert all(torch.equal(after_state[k], v) for k, v in before_state.items())
    assert torch.equal(net.sample_chunks(net.encode_batch(batch), 3, noise), before)

    net.train()
    loss = net.compute_loss(batch)["loss"]
    loss.backward()
    assert torch.isfinite(loss)
    assert all(p.grad is not None for p in net.decoder.parameters())


def test_unknown_kernel_is_refused():
    from pact.config.stages import TrainerConfig

    with pytest.raises(ValueError, match=r"trainer.attention_kernel='flash'"):
        TrainerConfig(attention_kernel="flash")


def test_explicit_attention_shapes():
    q, k = torch.randn(2, 3, 5, 4), torch.randn(2, 3, 7, 4)
    assert explicit_attention(q, k, k).shape == (2, 3, 5, 4)
