"""The training loss L = L_rec + beta L_KL (paper, Training Procedure)."""

from __future__ import annotations

import torch

REC_REDUCTIONS = ("mean", "sum_steps")


def masked_l1(predicted: torch.Tensor, target: torch.Tensor, is_pad: torch.Tensor,
              reduction: str = "mean") -> torch.Tensor:
    """L_rec = 1 / ((k+1) d_a) sum_i ||q_hat_i - q_i||_1 over the valid (unpadded) steps.

    predicted, target (B, K+1, d_a); is_pad (B, K+1) bool, True past the episode end. Padded
    steps carry no gradient and do not dilute the mean.
    reduction "mean": the paper's equation, mean over valid steps, action dims and batch.
    reduction "sum_steps": the paper's implementation note ("averaged over the action
    dimensions and mini-batch"): summed over the chunk's steps, i.e. (k+1) times "mean" for an
    unpadded chunk. It sets how much reconstruction a nat of KL is worth: with "mean" and
    beta = 1, encoding which of two futures follows costs more KL (~ln 2 nats) than the L1 it
    saves (< 1 in z-scored units), so the optimum ignores z and the prior cannot be multimodal.
    """
    valid = (~is_pad).unsqueeze(-1).to(predicted.dtype)  # (B, K+1, 1)
    n_valid_steps = valid.sum()
    if n_valid_steps == 0:
        raise ValueError("masked_l1: every action step in the batch is padding")
    total = ((predicted - target).abs() * valid).sum()
    action_dim, batch = predicted.shape[-1], predicted.shape[0]
    if reduction == "mean":
        return total / (n_valid_steps * action_dim)
    if reduction == "sum_steps":
        return total / (action_dim * batch)
    raise ValueError(f"unknown reconstruction reduction {reduction!r}; expected {REC_REDUCTIONS}")


def kl_diag_gaussians(mu_q: torch.Tensor, logvar_q: torch.Tensor, mu_p: torch.Tensor,
                      logvar_p: torch.Tensor) -> torch.Tensor:
    """KL(q || p) = 1/2 sum_j [log s_p^2 - log s_q^2 + (s_q^2 + (mu_q - mu_p)^2) / s_p^2 - 1].

    All inputs (B, d_z); returns (B,), summed over the latent dimensions.
    """
    ratio = torch.exp(logvar_q - logvar_p)
    mean_term = (mu_q - mu_p).pow(2) * torch.exp(-logvar_p)
    return 0.5 * (logvar_p - logvar_q + ratio + mean_term - 1.0).sum(dim=-1)


def reparameterize(mu: torch.Tensor, logvar: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
    """z = mu + exp(logvar / 2) * eps, eps ~ N(0, I) given as ``noise`` (same shape as mu)."""
    return mu + torch.exp(0.5 * logvar) * noise
