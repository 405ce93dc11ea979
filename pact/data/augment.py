"""Training-time image augmentation: FACTR's mild random resized crop and Gaussian blur.

It acts on the (S, S, 3) uint8 image already resized to the model's input size and returns the
same size, so the validation split and inference see exactly ``resize_image`` of the frame.
Random numbers come from the torch generator passed in: training seeds one per stream draw
(pact.data.sampler), so a resumed run replays the uninterrupted run's crops; without one, torch's
global generator, which DataLoader seeds per worker (NumPy's global generator would repeat the
same crops in every worker).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import torch

from pact.config.stages import DataAugmentConfig

# The typed data.augment section's defaults; the runtime form below differs only in being frozen
# with tuples, and in enabled=False when no mapping is given.
_DEFAULTS = DataAugmentConfig()


@dataclass(frozen=True)
class AugmentConfig:
    enabled: bool = False
    crop_scale: tuple[float, float] = tuple(_DEFAULTS.crop_scale)  # area fraction kept
    crop_ratio: tuple[float, float] = tuple(_DEFAULTS.crop_ratio)  # aspect ratio (width / height)
    blur_prob: float = _DEFAULTS.blur_prob
    blur_sigma: tuple[float, float] = tuple(_DEFAULTS.blur_sigma)  # pixels

    @classmethod
    def from_mapping(cls, cfg: Mapping[str, Any] | None) -> AugmentConfig:
        """From ``data.augment``; a None mapping means no augmentation."""
        if cfg is None:
            return cls(enabled=False)
        known = set(cls.__dataclass_fields__)
        unknown = sorted(set(cfg) - known)
        if unknown:
            raise ValueError(f"data.augment has unknown keys {unknown}; known: {sorted(known)}")
        values = dict(cfg)
        for key in ("crop_scale", "crop_ratio", "blur_sigma"):
            if key in values:
                values[key] = tuple(float(x) for x in values[key])
                if len(values[key]) != 2:
                    raise ValueError(f"data.augment.{key}={list(values[key])}: need [low, high]")
        if "blur_prob" in values:
            values["blur_prob"] = float(values["blur_prob"])
        if "enabled" in values:
            values["enabled"] = bool(values["enabled"])
        result = cls(**values)
        result.check()
        return result

    def check(self) -> None:
        for name in ("crop_scale", "crop_ratio", "blur_sigma"):
            low, high = getattr(self, name)
            if not 0 < low <= high:
                raise ValueError(f"data.augment.{name}={[low, high]}: need 0 < low <= high")
        if self.crop_scale[1] > 1:
            raise ValueError(f"data.augment.crop_scale={list(self.crop_scale)}: at most 1")
        if not 0 <= self.blur_prob <= 1:
            raise ValueError(f"data.augment.blur_prob={self.blur_prob}: must lie in [0, 1]")


def _uniform(low: float, high: float, generator: torch.Generator | None) -> float:
    return low + (high - low) * float(torch.rand((), generator=generator))


def random_resized_crop(image: np.ndarray, scale: tuple[float, float],
                        ratio: tuple[float, float],
                        generator: torch.Generator | None = None) -> np.ndarray:
    """(S, S, 3) uint8 -> (S, S, 3) uint8: a random crop of the given area and aspect, resized."""
    height, width = image.shape[:2]
    area = height * width * _uniform(*scale, generator)
    aspect = math.exp(_uniform(math.log(ratio[0]), math.log(ratio[1]), generator))
    crop_w = min(width, max(1, round(math.sqrt(area * aspect))))
    crop_h = min(height, max(1, round(math.sqrt(area / aspect))))
    top = int(torch.randint(0, height - crop_h + 1, (), generator=generator))
    left = int(torch.randint(0, width - crop_w + 1, (), generator=generator))
    crop = image[top : top + crop_h, left : left + crop_w]
    return cv2.resize(crop, (width, height), interpolation=cv2.INTER_LINEAR)


def augment_image(image: np.ndarray, cfg: AugmentConfig,
                  generator: torch.Generator | None = None) -> np.ndarray:
    """(S, S, 3) uint8 -> (S, S, 3) uint8; identity when augmentation is disabled."""
    if not cfg.enabled:
        return image
    image = random_resized_crop(image, cfg.crop_scale, cfg.crop_ratio, generator)
    if float(torch.rand((), generator=generator)) < cfg.blur_prob:
        sigma = _uniform(*cfg.blur_sigma, generator)
        image = cv2.GaussianBlur(image, (0, 0), sigmaX=sigma, sigmaY=sigma)
    return image
