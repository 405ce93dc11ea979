"""The compact ViT loads timm-keyed checkpoints from local files, with clear errors."""

from __future__ import annotations

import pytest
import torch
from safetensors.torch import save_file

from pact.model.vit import VisionTransformer, interpolate_pos_embed, load_pretrained

torch.set_num_threads(1)


def timm_like_state(image_size: int, patch: int = 8, width: int = 32, depth: int = 2,
                    seed: int = 0) -> dict[str, torch.Tensor]:
    """The key set and shapes timm's VisionTransformer has, plus a classifier head."""
    g = torch.Generator().manual_seed(seed)
    n = (image_size // patch) ** 2
    shapes = {
        "cls_token": (1, 1, width), "pos_embed": (1, 1 + n, width),
        "patch_embed.proj.weight": (width, 3, patch, patch), "patch_embed.proj.bias": (width,),
        "norm.weight": (width,), "norm.bias": (width,),
        "head.weight": (1000, width), "head.bias": (1000,),
    }
    hidden = 4 * width
    block_shapes = {
        "norm1.weight": (width,), "norm1.bias": (width,), "attn.qkv.weight": (3 * width, width),
        "attn.qkv.bias": (3 * width,), "attn.proj.weight": (width, width),
        "attn.proj.bias": (width,), "norm2.weight": (width,), "norm2.bias": (width,),
        "mlp.fc1.weight": (hidden, width), "mlp.fc1.bias": (hidden,),
        "mlp.fc2.weight": (width, hidden), "mlp.fc2.bias": (width,),
    }
    for i in range(depth):
        shapes.update({f"blocks.{i}.{k}": s for k, s in block_shapes.items()})
    return {k: torch.randn(*s, generator=g) * 0.05 for k, s in shapes.items()}


def test_state_dict_keys_are_timms():
    vit = VisionTransformer(image_size=32, patch_size=8, width=32, depth=2, heads=2)
    expected = {k for k in timm_like_state(32) if not k.startswith("head.")}
    assert set(vit.state_dict()) == expected
    assert vit(torch.rand(3, 3, 32, 32)).shape == (3, 32)  # the CLS token z^V


def test_load_at_another_resolution_interpolates_pos_embed(tmp_path):
    state = timm_like_state(image_size=32)  # 4x4 patch grid, as if pre-trained at 32 px
    path = tmp_path / "vit.safetensors"
    save_file(state, str(path))
    vit = VisionTransformer(image_size=16, patch_size=8, width=32, depth=2, heads=2)  # 2x2 grid
    load_pretrained(vit, path)
    torch.testing.assert_close(vit.blocks[1].attn.qkv.weight, state["blocks.1.attn.qkv.weight"])
    torch.testing.assert_close(vit.cls_token, state["cls_token"])
    assert vit.pos_embed.shape == (1, 1 + 4, 32)
    torch.testing.assert_close(vit.pos_embed[:, 0], state["pos_embed"][:, 0])  # CLS slot kept
    grid = state["pos_embed"][0, 1:].reshape(4, 4, 32).permute(2, 0, 1)[None]
    expected = torch.nn.functional.interpolate(grid, size=(2, 2), mode="bicubic",
                                               align_corners=False)
    torch.testing.assert_close(vit.pos_embed[0, 1:], expected[0].permute(1, 2, 0).reshape(4, 32))


def test_interpolation_of_a_smooth_field_is_close():
    # A linear ramp over the grid stays (nearly) a ramp after bicubic resizing.
    ramp = torch.linspace(-1, 1, 8)
    field = (ramp[:, None] + ramp[None, :]).reshape(1, 64, 1).expand(1, 64, 3)
    pos = torch.cat([torch.zeros(1, 1, 3), field], dim=1)
    out = interpolate_pos_embed(pos, 4)[0, 1:, 0].reshape(4, 4)
    assert out[0, 0] < out[1, 1] < out[2, 2] < out[3, 3]
    assert torch.allclose(out, out.T, atol=1e-5)


def test_torch_checkpoint_with_wrapper_and_prefix_loads(tmp_path):
    state = timm_like_state(image_size=16)
    path = tmp_path / "mae.pth"
    torch.save({"model": {f"module.{k}": v for k, v in state.items()}, "epoch": 3}, path)
    vit = VisionTransformer(image_size=16, patch_size=8, width=32, depth=2, heads=2)
    load_pretrained(vit, path)
    torch.testing.assert_close(vit.patch_embed.proj.weight, state["patch_embed.proj.weight"])


def test_wrong_shape_names_the_key(tmp_path):
    state = timm_like_state(image_size=16)
    state["blocks.0.mlp.fc1.weight"] = torch.zeros(64, 32)  # mlp_ratio 2 instead of 4
    path = tmp_path / "bad.safetensors"
    save_file(state, str(path))
    vit = VisionTransformer(image_size=16, patch_size=8, width=32, depth=2, heads=2)
    with pytest.raises(ValueError, match="blocks.0.mlp.fc1.weight.*shape \\(64, 32\\)"):
        load_pretrained(vit, path)


def test_missing_and_unexpected_keys_are_listed(tmp_path):
    state = timm_like_state(image_size=16, depth=3)  # one block more than the model
    del state["norm.bias"]
    path = tmp_path / "deep.safetensors"
    save_file(state, str(path))
    vit = VisionTransformer(image_size=16, patch_size=8, width=32, depth=2, heads=2)
    with pytest.raises(ValueError, match=r"missing \['norm.bias'\].*unexpected \['blocks.2"):
        load_pretrained(vit, path)


def test_bad_files_are_refused(tmp_path):
    vit = VisionTransformer(image_size=16, patch_size=8, width=32, depth=1, heads=2)
    with pytest.raises(FileNotFoundError, match="nope.safetensors"):
        load_pretrained(vit, tmp_path / "nope.safetensors")
    (tmp_path / "weights.npz").write_bytes(b"x")
    with pytest.raises(ValueError, match="unsupported checkpoint type '.npz'"):
        load_pretrained(vit, tmp_path / "weights.npz")
    pickled = tmp_path / "object.pt"
    torch.save({"model": object.__new__(PicklePayload)}, pickled)
    with pytest.raises(ValueError, match="not a weights-only torch checkpoint"):
        load_pretrained(vit, pickled)


class PicklePayload:
    """An arbitrary object: weights_only loading must refuse it."""
