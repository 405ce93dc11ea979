"""A compact Vision Transformer whose parameter names match timm's ``VisionTransformer``.

timm cannot be installed beside the CPU torch here, so this module re-implements the plain
pre-norm ViT (class token, learned absolute position embedding, final LayerNorm) with the same
state-dict keys. Checkpoints from timm, MAE or data4robotics therefore load from a local file
with :func:`load_pretrained`; nothing is ever downloaded. The output is the CLS token z^V.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

# timm uses LayerNorm(eps=1e-6) throughout its ViTs; matching it keeps loaded weights exact.
LAYER_NORM_EPS = 1e-6

# Keys a checkpoint may carry that the CLS-feature encoder has no use for: the classifier head,
# and MAE pre-training's decoder and mask token.
IGNORED_PREFIXES = ("head.", "head_dist.", "decoder", "mask_token", "fc_norm.")
# Wrappers checkpoints are commonly saved in ({"model": sd}, {"state_dict": sd}, DDP's "module.").
WRAPPER_KEYS = ("model", "state_dict", "module")
STRIPPED_PREFIXES = ("module.", "model.", "encoder.", "backbone.", "visual.")


class PatchEmbed(nn.Module):
    def __init__(self, patch_size: int, width: int, in_channels: int = 3):
        super().__init__()
        self.proj = nn.Conv2d(in_channels, width, kernel_size=patch_size, stride=patch_size)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        """(B, 3, H, W) -> (B, N, width), N = (H / p) * (W / p) patches in raster order."""
        return self.proj(image).flatten(2).transpose(1, 2)


class Attention(nn.Module):
    def __init__(self, width: int, heads: int):
        super().__init__()
        self.heads = heads
        self.qkv = nn.Linear(width, 3 * width)
        self.proj = nn.Linear(width, width)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        batch, tokens, width = x.shape
        qkv = self.qkv(x).reshape(batch, tokens, 3, self.heads, width // self.heads)
        q, k, v = qkv.permute(2, 0, 3, 1, 4)  # each (B, heads, N, width / heads)
        out = F.scaled_dot_product_attention(q, k, v)
        return self.proj(out.transpose(1, 2).reshape(batch, tokens, width))


class Mlp(nn.Module):
    def __init__(self, width: int, hidden: int):
        super().__init__()
        self.fc1 = nn.Linear(width, hidden)
        self.act = nn.GELU()
        self.fc2 = nn.Linear(hidden, width)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc2(self.act(self.fc1(x)))


class Block(nn.Module):
    """Pre-norm transformer block: x + attn(norm1(x)), then x + mlp(norm2(x))."""

    def __init__(self, width: int, heads: int, mlp_ratio: float):
        super().__init__()
        self.norm1 = nn.LayerNorm(width, eps=LAYER_NORM_EPS)
        self.attn = Attention(width, heads)
        self.norm2 = nn.LayerNorm(width, eps=LAYER_NORM_EPS)
        self.mlp = Mlp(width, int(width * mlp_ratio))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.attn(self.norm1(x))
        return x + self.mlp(self.norm2(x))


class VisionTransformer(nn.Module):
    """image (B, 3, S, S), already normalised -> z^V (B, width), the final-normed CLS token."""

    def __init__(self, image_size: int, patch_size: int, width: int, depth: int, heads: int,
                 mlp_ratio: float = 4.0):
        super().__init__()
        if image_size % patch_size:
            raise ValueError(f"image_size {image_size} is not a multiple of patch {patch_size}")
        self.image_size = image_size
        self.patch_size = patch_size
        self.width = width
        self.grid = image_size // patch_size
        self.patch_embed = PatchEmbed(patch_size, width)
        self.cls_token = nn.Parameter(torch.zeros(1, 1, width))
        self.pos_embed = nn.Parameter(torch.zeros(1, 1 + self.grid**2, width))
        self.blocks = nn.ModuleList(Block(width, heads, mlp_ratio) for _ in range(depth))
        self.norm = nn.LayerNorm(width, eps=LAYER_NORM_EPS)
        self._init_weights()

    def _init_weights(self) -> None:
        # timm's default init: truncated normal std .02 for embeddings and linear layers.
        nn.init.trunc_normal_(self.pos_embed, std=0.02)
        nn.init.normal_(self.cls_token, std=1e-6)
        for module in self.modules():
            if isinstance(module, nn.Linear):
                nn.init.trunc_normal_(module.weight, std=0.02)
                nn.init.zeros_(module.bias)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        if image.shape[-2:] != (self.image_size, self.image_size):
            raise ValueError(f"ViT expects {self.image_size}x{self.image_size} images, "
                             f"got {tuple(image.shape[-2:])}")
        patches = self.patch_embed(image)
        cls = self.cls_token.expand(patches.shape[0], -1, -1)
        x = torch.cat([cls, patches], dim=1) + self.pos_embed
        for block in self.blocks:
            x = block(x)
        return self.norm(x)[:, 0]


def interpolate_pos_embed(pos_embed: torch.Tensor, grid: int, key: str = "pos_embed"
                          ) -> torch.Tensor:
    """(1, 1 + g0^2, D) -> (1, 1 + grid^2, D): the patch part resized bicubically, CLS kept."""
    cls_part, patch_part = pos_embed[:, :1], pos_embed[:, 1:]
    old_grid = math.isqrt(patch_part.shape[1])
    if old_grid * old_grid != patch_part.shape[1]:
        raise ValueError(f"{key}: {patch_part.shape[1]} patch positions do not form a square grid")
    if old_grid == grid:
        return pos_embed
    width = patch_part.shape[2]
    patch_grid = patch_part.reshape(1, old_grid, old_grid, width).permute(0, 3, 1, 2)
    resized = F.interpolate(patch_grid.float(), size=(grid, grid), mode="bicubic",
                            align_corners=False)
    resized = resized.permute(0, 2, 3, 1).reshape(1, grid * grid, width).to(pos_embed.dtype)
    return torch.cat([cls_part, resized], dim=1)


def read_state_dict(path: str | Path) -> dict[str, torch.Tensor]:
    """Tensors of a local checkpoint: ``.safetensors`` or a torch file read with weights_only."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: pretrained ViT checkpoint not found")
    if path.suffix == ".safetensors":
        from safetensors.torch import load_file

        return load_file(str(path), device="cpu")
    if path.suffix in (".pt", ".pth", ".bin", ".ckpt"):
        try:
            data = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as err:  # pickle of arbitrary objects is refused by weights_only
            raise ValueError(f"{path}: not a weights-only torch checkpoint ({err})") from None
        return _unwrap(data, path)
    raise ValueError(f"{path}: unsupported checkpoint type {path.suffix!r} "
                     "(expected .safetensors, .pt, .pth, .bin or .ckpt)")


def _unwrap(data: object, path: Path) -> dict[str, torch.Tensor]:
    while isinstance(data, Mapping) and not any(isinstance(v, torch.Tensor) for v in data.values()):
        inner = next((data[k] for k in WRAPPER_KEYS if k in data), None)
        if inner is None:
            raise ValueError(f"{path}: no state dict found (top-level keys {sorted(data)[:10]})")
        data = inner
    if not isinstance(data, Mapping):
        raise ValueError(f"{path}: expected a state dict, got {type(data).__name__}")
    return {k: v for k, v in data.items() if isinstance(v, torch.Tensor)}


def _strip_prefixes(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    changed = True
    while changed:
        changed = False
        for prefix in STRIPPED_PREFIXES:
            if state and all(k.startswith(prefix) for k in state):
                state = {k[len(prefix):]: v for k, v in state.items()}
                changed = True
    return state


def load_pretrained(model: VisionTransformer, path: str | Path) -> None:
    """Copy a timm-keyed checkpoint into ``model``; errors name the offending key and file.

    The position embedding is interpolated to the model's patch grid, so a 224-pixel checkpoint
    serves a 112-pixel model. A classifier head and MAE decoder weights are ignored.
    """
    path = Path(path)
    state = _strip_prefixes(read_state_dict(path))
    state = {k: v for k, v in state.items() if not k.startswith(IGNORED_PREFIXES)}
    expected = model.state_dict()
    if "pos_embed" in state:
        state["pos_embed"] = interpolate_pos_embed(state["pos_embed"], model.grid)
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    if missing or unexpected:
        raise ValueError(f"{path}: checkpoint keys do not match the ViT config: "
                         f"missing {missing[:8]}{'...' if len(missing) > 8 else ''}, "
                         f"unexpected {unexpected[:8]}{'...' if len(unexpected) > 8 else ''}")
    for key, tensor in state.items():
        if tensor.shape != expected[key].shape:
            raise ValueError(f"{path}: key {key!r} has shape {tuple(tensor.shape)}, the ViT "
                             f"config expects {tuple(expected[key].shape)}")
    model.load_state_dict({k: v.to(expected[k].dtype) for k, v in state.items()})
