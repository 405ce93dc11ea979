"""FACTR's curriculum (Liu et al. 2025): corrupt the vision input early in training.

Blurring (or down-sampling) the vision feature at the start forces the policy to attend to the
torque token; the corruption scale is held for the first ``hold_fraction`` of training and then
decays to 0, so the end of training and all of inference see clean inputs. A scale of 0 is the
identity.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F

from pact.model.config import CurriculumConfig

STEP_SCHEDULE_LEVELS = 10  # the "step" schedule decays in this many equal stairs
EXP_SCHEDULE_RATE = 5.0  # the "exp" schedule's decay rate over the decay phase


def curriculum_scale(config: CurriculumConfig, step: int, max_steps: int) -> float:
    """The corruption scale at optimiser step ``step`` of ``max_steps``.

    s(t) = s0 for t <= h; afterwards u = (t - h) / (1 - h) and
    linear: s0 (1 - u);  cos: s0 (1 + cos(pi u)) / 2;  exp: s0 (e^{-5u} - e^{-5}) / (1 - e^{-5});
    step: s0 (1 - floor(10 u) / 10);  with t = step / max_steps, h = hold_fraction.
    """
    if max_steps <= 0:
        raise ValueError(f"curriculum needs max_steps > 0, got {max_steps}")
    start = float(config.start_scale)
    if config.schedule == "none" or start == 0.0:
        return 0.0
    t = min(max(step / max_steps, 0.0), 1.0)
    hold = config.hold_fraction
    if t <= hold or config.schedule == "const":
        return start
    u = (t - hold) / (1.0 - hold)
    if config.schedule == "linear":
        return start * (1.0 - u)
    if config.schedule == "cos":
        return start * 0.5 * (1.0 + math.cos(math.pi * u))
    if config.schedule == "exp":
        # Shifted so that it reaches exactly 0 at the end, like the other schedules.
        floor = math.exp(-EXP_SCHEDULE_RATE)
        return start * (math.exp(-EXP_SCHEDULE_RATE * u) - floor) / (1.0 - floor)
    if config.schedule == "step":
        return start * (1.0 - math.floor(STEP_SCHEDULE_LEVELS * u) / STEP_SCHEDULE_LEVELS)
    raise ValueError(f"unknown curriculum schedule {config.schedule!r}")


def gaussian_kernel_1d(sigma: float, dtype: torch.dtype, device: torch.device) -> torch.Tensor:
    """(2r + 1,) kernel g_i = exp(-i^2 / (2 sigma^2)) / sum, radius r = max(1, floor(3 sigma))."""
    radius = max(1, int(3 * sigma))
    offsets = torch.arange(-radius, radius + 1, dtype=torch.float64)
    kernel = torch.exp(-0.5 * (offsets / sigma) ** 2)
    return (kernel / kernel.sum()).to(dtype=dtype, device=device)


def blur_feature(feature: torch.Tensor, sigma: float) -> torch.Tensor:
    """(..., D) -> (..., D): Gaussian blur along the feature axis, zero-padded at the ends."""
    if sigma <= 0:
        return feature
    kernel = gaussian_kernel_1d(sigma, feature.dtype, feature.device)
    flat = feature.reshape(-1, 1, feature.shape[-1])
    blurred = F.conv1d(flat, kernel.view(1, 1, -1), padding=kernel.numel() // 2)
    return blurred.reshape(feature.shape)


def blur_image(image: torch.Tensor, sigma: float) -> torch.Tensor:
    """(B, C, H, W) -> (B, C, H, W): separable Gaussian blur, borders replicated (no dark rim)."""
    if sigma <= 0:
        return image
    kernel = gaussian_kernel_1d(sigma, image.dtype, image.device)
    radius = kernel.numel() // 2
    batch, channels, height, width = image.shape
    x = image.reshape(batch * channels, 1, height, width)
    x = F.pad(x, (radius, radius, radius, radius), mode="replicate")
    x = F.conv2d(x, kernel.view(1, 1, 1, -1))
    x = F.conv2d(x, kernel.view(1, 1, -1, 1))
    return x.reshape(batch, channels, height, width)


def downsample_feature(feature: torch.Tensor, scale: float) -> torch.Tensor:
    """(..., D) -> (..., D): average over blocks of round(scale) features, repeated back."""
    factor = int(round(scale))
    if factor <= 1:
        return feature
    flat = feature.reshape(-1, 1, feature.shape[-1])
    pooled = F.avg_pool1d(flat, kernel_size=factor, stride=factor, ceil_mode=True)
    restored = F.interpolate(pooled, size=feature.shape[-1], mode="nearest")
    return restored.reshape(feature.shape)


def downsample_image(image: torch.Tensor, scale: float) -> torch.Tensor:
    """(B, C, H, W) -> (B, C, H, W): average-pool by round(scale), then nearest up-sampling."""
    factor = int(round(scale))
    if factor <= 1:
        return image
    pooled = F.avg_pool2d(image, kernel_size=factor, stride=factor, ceil_mode=True)
    return F.interpolate(pooled, size=image.shape[-2:], mode="nearest")


def corrupt(x: torch.Tensor, operator: str, space: str, scale: float) -> torch.Tensor:
    """Apply the curriculum operator to an image (space=pixel) or a vision feature (latent)."""
    if scale <= 0:
        return x
    if operator == "blur":
        return blur_image(x, scale) if space == "pixel" else blur_feature(x, scale)
    if operator == "downsample":
        return downsample_image(x, scale) if space == "pixel" else downsample_feature(x, scale)
    raise ValueError(f"unknown curriculum operator {operator!r}")
