"""The paper's core claim in miniature: one observation, several futures.

Observation A (bright image, torque +1) is followed by one of three action chunks with equal
probability: a ramp up, a ramp down, or staying at 0 (the three make the L1-optimal deterministic
prediction, the median, unique: the average 0). Observation B (dark image, torque -1) is always
followed by the same chunk (half a ramp up). After a few hundred CPU steps:

* the CVAE's prior samples for A cover both the up and the down mode, with a spread far above
  its spread for B;
* its prior itself depends on H^E: the prior variance for A is well above that for B. This is the
  check that fails if the prior ignores H^E (a prior of a constant input has the same variance
  for every observation); the chunk spread alone would not catch it, because the decoder sees
  H^E and can learn to ignore z for B even with an unconditioned prior;
* the deterministic FACTR baseline predicts the average of A's futures, near 0.
"""

from __future__ import annotations

import torch
from model_test_utils import tiny_config

from pact.model.policy_net import PolicyNet

torch.set_num_threads(1)

CHUNK = 32
RAMP = torch.linspace(0.2, 1.0, CHUNK)[:, None].expand(CHUNK, 2)  # (K+1, d_a), mean 0.6
FUTURES_A = (RAMP, -RAMP, torch.zeros_like(RAMP))
FUTURE_B = 0.5 * RAMP
KL_WARMUP = 100


def observation(which: str, batch: int = 1) -> tuple[torch.Tensor, torch.Tensor]:
    level, torque = (0.8, 1.0) if which == "A" else (0.2, -1.0)
    return torch.full((batch, 3, 16, 16), level), torch.full((batch, 7), torque)


def toy_batch(batch: int, g: torch.Generator) -> dict[str, torch.Tensor]:
    case = torch.randint(0, 4, (batch,), generator=g)  # 0..2: A and its three futures; 3: B
    is_a = case < 3
    image_a, torque_a = observation("A", batch)
    image_b, torque_b = observation("B", batch)
    futures = torch.stack([*FUTURES_A, FUTURE_B])  # (4, K+1, d_a)
    return {
        "image": torch.where(is_a[:, None, None, None], image_a, image_b),
        "external_torque": torch.where(is_a[:, None], torque_a, torque_b),
        "action": futures[case],
        "action_is_pad": torch.zeros(batch, CHUNK, dtype=torch.bool),
    }


def train(kind: str, steps: int, seed: int = 0) -> PolicyNet:
    torch.manual_seed(seed)
    net = PolicyNet(tiny_config(kind, chunk_size=CHUNK, action_dim=2))
    optimizer = torch.optim.AdamW(net.parameters(), lr=1e-3)
    g = torch.Generator().manual_seed(seed)
    for step in range(steps):
        kl_weight = min(1.0, step / KL_WARMUP)  # the training module's KL warm-up
        loss = net.compute_loss(toy_batch(64, g), kl_weight=kl_weight)["loss"]
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return net.eval()


def test_cvae_prior_covers_both_modes_and_deterministic_averages():
    cvae = train("cvae", steps=300)
    deterministic = train("deterministic", steps=150)
    with torch.no_grad():
        spread, prior_variance = {}, {}
        for which in ("A", "B"):
            context = cvae.encode(*observation(which))
            samples = cvae.sample_chunks(context, num_samples=200)[0]  # (M, K+1, d_a)
            spread[which] = float(samples.std(dim=0).mean())
            prior_variance[which] = float(cvae.prior_distribution(context)[1].exp().sum())
            if which == "A":
                level = samples.mean(dim=(1, 2))  # +0.6 up, -0.6 down, 0 stay
                frac_up = float((level > 0.3).float().mean())
                frac_down = float((level < -0.3).float().mean())
            else:
                error_b = float((samples - FUTURE_B).abs().mean())
        det_a = deterministic.decode(deterministic.encode(*observation("A")))[0]
        det_b = deterministic.decode(deterministic.encode(*observation("B")))[0]

    report = (f"spread {spread}, prior variance {prior_variance}, up {frac_up:.2f}, "
              f"down {frac_down:.2f}, B error {error_b:.3f}")
    # Both modes are sampled for A, not just one of them or their average.
    assert frac_up >= 0.15 and frac_down >= 0.15, report
    assert spread["A"] > 0.25 and spread["A"] > 5 * spread["B"], report
    # B's samples agree with its single future.
    assert error_b < 0.1, report
    # The prior depends on the observation: wide where the future is ambiguous.
    assert prior_variance["A"] > 3 * prior_variance["B"], report
    # The deterministic baseline averages A's futures (0) and gets B right.
    assert float(det_a.abs().mean()) < 0.1, f"deterministic A mean |q| {det_a.abs().mean():.3f}"
    assert float((det_b - FUTURE_B).abs().mean()) < 0.1
