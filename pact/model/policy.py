"""Inference without Lightning: the exported policy directory and the :class:`Policy` wrapper.

An exported policy is a directory with three files:

    model.safetensors   the PolicyNet state dict (tensors only: never an arbitrary pickle)
    config.json         {"format_version": 1, "model": <ModelConfig as a dict>}
    stats.json          the NormStats the policy was trained with

An ensemble directory (``pact.model.ensemble``) has only config.json, naming its members.
"""

from __future__ import annotations

import ctypes
import json
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from pact.common.layout import CONFIG_NAME, STATS_NAME, WEIGHTS_NAME
from pact.common.utils import load_json
from pact.data.stats import NormStats
from pact.data.transforms import image_to_chw_float, resize_image
from pact.model.config import ModelConfig
from pact.model.policy_net import PolicyNet

FORMAT_VERSION = 1
WEIGHTS_FILE, CONFIG_FILE, STATS_FILE = WEIGHTS_NAME, CONFIG_NAME, STATS_NAME


def check_stats_match(config: ModelConfig, stats: NormStats, source: str) -> None:
    """Refuse statistics whose dimensions disagree with the network (wrong dataset/model)."""
    if stats.action_dim != config.action_dim:
        raise ValueError(f"{source}: action stats have {stats.action_dim} dims, the model config "
                         f"says action_dim={config.action_dim}")
    if stats.torque_mean.shape[0] != config.torque_dim:
        raise ValueError(f"{source}: torque stats have {stats.torque_mean.shape[0]} dims, the "
                         f"model config says torque_dim={config.torque_dim}")


def save_policy(net: PolicyNet, stats: NormStats, out_dir: str | Path) -> Path:
    """Write the policy directory atomically: readers see the old one or the new one, whole."""
    from safetensors.torch import save_file

    out_dir = Path(out_dir)
    check_stats_match(net.config, stats, str(out_dir))
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.tmp-", dir=out_dir.parent))
    try:
        state = {k: v.detach().to("cpu", torch.float32).contiguous()
                 for k, v in net.state_dict().items()}
        save_file(state, str(tmp / WEIGHTS_FILE))
        config = {"format_version": FORMAT_VERSION, "model": net.config.to_dict()}
        (tmp / CONFIG_FILE).write_text(json.dumps(config, indent=2))
        stats.save(tmp / STATS_FILE)
        if out_dir.exists():
            old = out_dir.with_name(f".{out_dir.name}.old-{os.getpid()}")
            os.replace(out_dir, old)
            os.replace(tmp, out_dir)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(tmp, out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out_dir


def load_policy(path: str | Path, device: str | torch.device = "cpu", runtime: str = "torch"
                ) -> Policy:
    """Load an exported policy directory (see the module docstring).

    runtime: torch, or onnxruntime / openvino: ``sample`` then runs as an exported float32
    graph on that runtime (pact.model.graph.GraphPolicy; CPU only).
    """
    if runtime != "torch":  # GraphPolicy checks the runtime's name
        if torch.device(device).type != "cpu":
            raise ValueError(f"inference runtime {runtime!r} runs on the CPU, not {device}")
        return load_policy(path, device, "torch").with_runtime(runtime)
    from safetensors import SafetensorError
    from safetensors.torch import load_file

    path = Path(path)
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: exported policy directory not found")
    config_path = path / CONFIG_FILE
    raw = load_json(config_path, "policy config")
    if isinstance(raw, dict) and "ensemble" in raw:  # N members, no weights of its own
        from pact.model.ensemble import load_ensemble

        return load_ensemble(path, device, load_policy)
    valid = isinstance(raw, dict) and "model" in raw
    if not valid or raw.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{config_path}: expected format_version {FORMAT_VERSION} and a 'model' "
                         "section")
    config = ModelConfig.from_dict(raw["model"], source=str(config_path))
    stats_path = path / STATS_FILE
    stats = NormStats.load(stats_path)
    check_stats_match(config, stats, str(stats_path))
    weights_path = path / WEIGHTS_FILE
    if not weights_path.is_file():
        raise FileNotFoundError(f"{weights_path}: policy weights not found")
    try:
        state = load_file(str(weights_path), device="cpu")
    except SafetensorError as err:
        raise ValueError(f"{weights_path}: not a valid safetensors file ({err})") from None
    for key, tensor in state.items():
        # A damaged or tampered tensor would turn every inference into a fault: refuse it here.
        if tensor.is_floating_point() and not bool(torch.isfinite(tensor).all()):
            raise ValueError(f"{weights_path}: tensor {key!r} has non-finite values")
    net = PolicyNet(config)
    try:
        net.load_state_dict(state)
    except RuntimeError as err:
        raise ValueError(f"{weights_path}: weights do not fit {config_path} ({err})") from None
    return Policy(net, stats, device=device)


# glibc malloc settings for inference processes (see keep_freed_heap): blocks below 64 MB come
# from the heap, and up to 256 MB of freed heap stays mapped for the next call.
_MALLOC_MMAP_THRESHOLD = -3  # mallopt parameter numbers, from glibc's malloc.h
_MALLOC_TRIM_THRESHOLD = -1
_HEAP_KEPT = {"done": False}


def keep_freed_heap() -> bool:
    """Keep freed activation memory mapped between inference calls (Linux glibc; else no-op).

    Each ``sample`` allocates and frees a few MB of activations. By default glibc mmaps blocks
    over 128 kB and trims the freed top of the heap, so every call page-faults its memory back
    in: about 3000 minor faults per M = 10 call at the small size, 15-20 % of its CPU time
    (measured with ``python -m pact.bench``; results are unchanged, only where memory lives).
    Returns whether the setting was applied (once per process).
    """
    if _HEAP_KEPT["done"]:
        return True
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None)
        if not hasattr(libc, "gnu_get_libc_version"):  # musl and others: leave them be
            return False
        applied = (libc.mallopt(_MALLOC_MMAP_THRESHOLD, 64 << 20) == 1
                   and libc.mallopt(_MALLOC_TRIM_THRESHOLD, 256 << 20) == 1)
    except (OSError, AttributeError):
        return False
    _HEAP_KEPT["done"] = applied
    return applied


@dataclass
class SamplingInputs:
    """One observation as the network reads it: image (1, 3, S, S) in [0, 1], torque (1, 7)
    z-scored, noise (1, rows, d_z) (None for the deterministic policy), the optional tokens' (1, 7)
    inputs (None when off), and rows = M (+ 1 with the prior-mean chunk first)."""

    image: torch.Tensor
    torque: torch.Tensor
    noise: torch.Tensor | None
    joint_position: torch.Tensor | None
    torque_change: torch.Tensor | None
    rows: int


class Policy:
    """A trained policy on raw observations; all chunks it returns are in normalised units."""

    def __init__(self, net: PolicyNet, stats: NormStats, device: str | torch.device = "cpu"):
        check_stats_match(net.config, stats, "Policy")
        keep_freed_heap()
        self.device = torch.device(device)
        self.net = net.to(self.device).eval()
        self.stats = stats
        self.config = net.config

    @property
    def is_stochastic(self) -> bool:
        return self.config.is_cvae

    def with_runtime(self, runtime: str):
        """This policy with ``sample`` on ``runtime`` (pact.model.graph)."""
        from pact.model.graph import GraphPolicy

        return GraphPolicy(self, runtime)

    def prepare(self, num_samples: int, prior_mean_first: bool = False) -> None:
        """Nothing to do ahead of the first ``sample`` on torch (a graph runtime compiles)."""

    @property
    def chunk_size(self) -> int:
        return self.config.chunk_size

    def preprocess(self, images: np.ndarray, torques: np.ndarray
                   ) -> tuple[torch.Tensor, torch.Tensor]:
        """images (N, H, W, 3) uint8, torques (N, 7) N m -> model tensors (N, 3, S, S), (N, 7)."""
        size = self.config.image_size
        resized = np.stack([resize_image(image, size) for image in images])
        image = torch.from_numpy(image_to_chw_float(resized)).to(self.device)
        torques = np.asarray(torques, dtype=np.float64)
        if torques.ndim != 2 or torques.shape[1] != self.config.torque_dim:
            raise ValueError(f"expected torques (N, {self.config.torque_dim}), got {torques.shape}")
        torque = torch.from_numpy(self.stats.normalize_torque(torques).astype(np.float32))
        return image, torque.to(self.device)

    def _token_input(self, values: np.ndarray | None, enabled: bool, option: str, what: str,
                     dim: int, scale) -> torch.Tensor | None:
        """Raw (N, dim) values of an optional encoder token -> ``scale(values)`` as float32 on
        the policy's device; None when the policy has no such token (``values`` is ignored)."""
        if not enabled:
            return None
        if values is None:
            raise ValueError(f"this policy ({self.config.name}) takes {what} "
                             f"(model.{option}_token): pass {option}")
        raw = np.asarray(values, dtype=np.float64).reshape(-1, dim)
        return torch.from_numpy(scale(raw).astype(np.float32)).to(self.device)

    def joint_position_tensor(self, joint_positions: np.ndarray | None) -> torch.Tensor | None:
        """(N, 7) rad -> z-scored with the action statistics (model.joint_position_token), or
        None when the policy takes no joint positions (then they are ignored)."""
        return self._token_input(joint_positions, self.config.joint_position_token,
                                 "joint_position", "the measured joint positions",
                                 self.config.action_dim, self.stats.normalize_action)

    def torque_change_tensor(self, torque_changes: np.ndarray | None) -> torch.Tensor | None:
        """(N, 7) high-passed tau_ext, N m (pact.control.torque_change) -> divided by the torque
        std (model.torque_change_token), or None when the policy takes none (then ignored)."""
        return self._token_input(torque_changes, self.config.torque_change_token,
                                 "torque_change", "the high-passed torque",
                                 self.config.torque_dim, lambda x: x / self.stats.torque_std)

    def sample(self, image: np.ndarray, torque: np.ndarray, num_samples: int = 10,
               generator: torch.Generator | None = None,
               joint_position: np.ndarray | None = None,
               prior_mean_first: bool = False,
               torque_change: np.ndarray | None = None) -> np.ndarray:
        """One raw observation -> (M, K+1, d_a) normalised chunks sampled from the prior.

        image (H, W, 3) uint8, torque (7,) N m, joint_position (7,) rad and torque_change (7,)
        N m (each used only by a policy with model.joint_position_token /
        model.torque_change_token). The encoder runs once; all M latents are decoded in
        one batched pass. The deterministic policy returns M identical chunks.
        ``prior_mean_first`` (controller.execute=prior_mean) prepends the chunk decoded at
        z = mu_p -> (M + 1, K+1, d_a); the M samples use the same generator draws as without it.
        """
        inputs = self.sampling_inputs(image, torque, num_samples, generator, joint_position,
                                      prior_mean_first, torque_change)
        with torch.inference_mode():
            context = self.net.encode(inputs.image, inputs.torque, 0.0, inputs.joint_position,
                                      inputs.torque_change)
            chunks = self.net.sample_chunks(context, inputs.rows, noise=inputs.noise)[0]
        return chunks.float().cpu().numpy()

    def sampling_inputs(self, image: np.ndarray, torque: np.ndarray, num_samples: int,
                        generator: torch.Generator | None, joint_position: np.ndarray | None,
                        prior_mean_first: bool, torque_change: np.ndarray | None
                        ) -> SamplingInputs:
        """``sample``'s arguments as the network's tensors, its noise drawn from ``generator``
        (shared with pact.model.graph's runtimes, which draw exactly the same)."""
        if num_samples < 1:
            raise ValueError(f"num_samples must be >= 1, got {num_samples}")
        torque = np.asarray(torque)
        if torque.shape != (self.config.torque_dim,):
            raise ValueError(f"expected torque ({self.config.torque_dim},), got {torque.shape}")
        with torch.inference_mode():
            image_t, torque_t = self.preprocess(image[None], torque[None])
            noise = None
            rows = num_samples + int(prior_mean_first)
            if self.is_stochastic:
                noise = torch.randn(1, num_samples, self.config.latent_dim, generator=generator)
                if prior_mean_first:  # eps = 0: z = mu_p
                    noise = torch.cat([torch.zeros_like(noise[:, :1]), noise], dim=1)
                noise = noise.to(self.device)
            return SamplingInputs(image_t, torque_t, noise,
                                  self.joint_position_tensor(joint_position),
                                  self.torque_change_tensor(torque_change), rows)

    def denormalize(self, chunk: np.ndarray) -> np.ndarray:
        """(..., d_a) normalised actions -> joint targets in rad."""
        return self.stats.denormalize_action(np.asarray(chunk, dtype=np.float64))

    def predict_prior_posterior(self, images: np.ndarray, torques: np.ndarray,
                                actions: np.ndarray, is_pad: np.ndarray | None = None,
                                actions_normalized: bool = False, batch_size: int = 64,
                                joint_positions: np.ndarray | None = None,
                                torque_changes: np.ndarray | None = None
                                ) -> dict[str, np.ndarray]:
        """Prior and posterior Gaussians for the latent-variance analysis (paper Fig. z_all).

        images (N, H, W, 3) uint8, torques (N, 7) N m, actions (N, K+1, d_a) joint targets in
        rad (or already z-scored with ``actions_normalized``), is_pad (N, K+1) bool,
        joint_positions (N, 7) rad (model.joint_position_token only), torque_changes (N, 7)
        N m (model.torque_change_token only).
        Returns prior_mu, prior_logvar, posterior_mu, posterior_logvar, each (N, d_z).
        """
        if not self.is_stochastic:
            raise ValueError("predict_prior_posterior: the deterministic policy has no latent")
        actions = np.asarray(actions, dtype=np.float64)
        n, k1 = len(images), self.chunk_size
        if actions.shape != (n, k1, self.config.action_dim):
            raise ValueError(f"expected actions ({n}, {k1}, {self.config.action_dim}), "
                             f"got {actions.shape}")
        is_pad = np.zeros((n, k1), dtype=bool) if is_pad is None else np.asarray(is_pad, bool)
        if is_pad.shape != (n, k1):
            raise ValueError(f"expected is_pad ({n}, {k1}), got {is_pad.shape}")
        if not actions_normalized:
            actions = self.stats.normalize_action(actions)
        parts: dict[str, list[np.ndarray]] = {k: [] for k in
                                              ("prior_mu", "prior_logvar", "posterior_mu",
                                               "posterior_logvar")}
        with torch.inference_mode():
            for start in range(0, n, batch_size):
                window = slice(start, start + batch_size)
                image_t, torque_t = self.preprocess(images[window], torques[window])
                q_t = self.joint_position_tensor(
                    None if joint_positions is None else np.asarray(joint_positions)[window])
                change_t = self.torque_change_tensor(
                    None if torque_changes is None else np.asarray(torque_changes)[window])
                context = self.net.encode(image_t, torque_t, 0.0, q_t, change_t)
                action_t = torch.from_numpy(actions[window].astype(np.float32)).to(self.device)
                pad_t = torch.from_numpy(is_pad[window]).to(self.device)
                outputs = (*self.net.prior_distribution(context),
                           *self.net.posterior_distribution(context, action_t, pad_t))
                for key, value in zip(parts, outputs, strict=True):
                    parts[key].append(value.float().cpu().numpy())
        return {k: np.concatenate(v) for k, v in parts.items()}
