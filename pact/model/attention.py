"""Training-time attention written out as matmuls, and dropout masks drawn from a uniform draw.

``trainer.attention_kernel=explicit`` (issue 31) trains the same networks with the same weights,
state-dict keys and initialisation; only how a training step computes attention and dropout
changes. Evaluation and inference always take torch's own path, so an exported policy runs
exactly as before.

Why (profiles of a small-preset step on a 2-core AVX-512 CPU, docs/results/speed.md):
- ``nn.MultiheadAttention`` with attention dropout leaves the fused SDPA kernel for its math
  path, whose dropout mask comes from ``bernoulli_``, about twice the cost of comparing one
  float32 uniform draw with p.
- Under bf16 autocast the CPU's fused SDPA backward is slower than two plain matmuls.

    A = softmax(Q K^T / sqrt(d_h) + mask),  out = (A * keep / (1 - p)) V,  keep = (U >= p),
    U ~ Uniform[0, 1): the same Bernoulli(1 - p) mask as torch's dropout, from another stream.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from pact.model import vit


def uniform_dropout(x: torch.Tensor, p: float) -> torch.Tensor:
    """x * keep / (1 - p), keep = (U >= p) with U a float32 uniform draw of x's shape."""
    keep = torch.rand(x.shape, device=x.device) >= p
    return x * (keep.to(x.dtype) * (1.0 / (1.0 - p)))


def explicit_attention(q: torch.Tensor, k: torch.Tensor, v: torch.Tensor,
                       additive_mask: torch.Tensor | None = None, dropout_p: float = 0.0
                       ) -> torch.Tensor:
    """q (B, h, L, d_h), k and v (B, h, S, d_h), a mask broadcast to (B, h, L, S) -> (B, h, L,
    d_h)."""
    scores = (q * q.shape[-1] ** -0.5) @ k.transpose(-2, -1)
    if additive_mask is not None:
        scores = scores + additive_mask
    weights = torch.softmax(scores, dim=-1)
    if dropout_p > 0.0:
        weights = uniform_dropout(weights, dropout_p)
    return weights @ v


def _additive(key_padding_mask: torch.Tensor | None, dtype: torch.dtype) -> torch.Tensor | None:
    """(B, S) bool (True: hidden) or float (-inf: hidden) -> (B, 1, 1, S) additive float mask."""
    if key_padding_mask is None:
        return None
    mask = key_padding_mask[:, None, None, :]
    if mask.dtype == torch.bool:
        return torch.zeros(mask.shape, dtype=dtype, device=mask.device).masked_fill(
            mask, float("-inf"))
    return mask.to(dtype)


class ExplicitMultiheadAttention(nn.MultiheadAttention):
    """nn.MultiheadAttention whose training forward is :func:`explicit_attention`.

    Made by re-classing an existing module (:func:`use_explicit_attention`), so parameters and
    their initialisation are those torch drew. Anything the explicit path does not cover (eval,
    no dropout, attention weights asked for, an attn_mask, separate k/v projections) goes to
    torch's own forward.
    """

    def forward(self, query, key, value, key_padding_mask=None, need_weights=True,
                attn_mask=None, average_attn_weights=True, is_causal=False):
        covered = (self.training and self.dropout > 0.0 and not need_weights and attn_mask is None
                   and not is_causal and self.batch_first and self._qkv_same_embed_dim
                   and self.in_proj_bias is not None and self.bias_k is None)
        if not covered:
            return super().forward(query, key, value, key_padding_mask=key_padding_mask,
                                   need_weights=need_weights, attn_mask=attn_mask,
                                   average_attn_weights=average_attn_weights, is_causal=is_causal)
        return self.explicit_forward(query, key, value, key_padding_mask, self.dropout), None

    def explicit_forward(self, query: torch.Tensor, key: torch.Tensor, value: torch.Tensor,
                         key_padding_mask: torch.Tensor | None, dropout_p: float) -> torch.Tensor:
        """query (B, L, E), key / value (B, S, E) -> (B, L, E)."""
        batch, length, width = query.shape
        heads = self.num_heads
        w_q, w_k, w_v = self.in_proj_weight.chunk(3)
        b_q, b_k, b_v = self.in_proj_bias.chunk(3)

        def split(x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor) -> torch.Tensor:
            return F.linear(x, weight, bias).view(batch, x.shape[1], heads, -1).transpose(1, 2)

        q, k, v = split(query, w_q, b_q), split(key, w_k, b_k), split(value, w_v, b_v)
        mask = _additive(key_padding_mask, q.dtype)
        out = explicit_attention(q, k, v, mask, dropout_p)
        return self.out_proj(out.transpose(1, 2).reshape(batch, length, width))


class ExplicitViTAttention(vit.Attention):
    """The ViT's self-attention (no dropout) as two matmuls in training, SDPA otherwise."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training:
            return super().forward(x)
        batch, tokens, width = x.shape
        qkv = self.qkv(x).reshape(batch, tokens, 3, self.heads, width // self.heads)
        q, k, v = qkv.permute(2, 0, 3, 1, 4)  # each (B, heads, N, width / heads)
        out = explicit_attention(q, k, v)
        return self.proj(out.transpose(1, 2).reshape(batch, tokens, width))


class UniformMaskDropout(nn.Dropout):
    """nn.Dropout whose mask is :func:`uniform_dropout`'s."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training or self.p == 0.0:
            return x
        return uniform_dropout(x, self.p)


# Exact classes only: a subclass someone wrote for another reason is left alone.
_EXPLICIT = {nn.MultiheadAttention: ExplicitMultiheadAttention,
             vit.Attention: ExplicitViTAttention, nn.Dropout: UniformMaskDropout}


def use_explicit_attention(net: nn.Module) -> int:
    """Re-class every attention and dropout module of ``net`` in place; returns how many.

    Re-classing (rather than building new modules) keeps the parameters, their initialisation
    and the state-dict keys, so the choice changes no weights and no checkpoint format.
    """
    changed = 0
    for module in net.modules():
        explicit = _EXPLICIT.get(type(module))
        if explicit is not None:
            module.__class__ = explicit
            changed += 1
    return changed
