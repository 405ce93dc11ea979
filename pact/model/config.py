"""The model configuration: one plain dataclass tree, the typed ``model`` config section.

The dataclasses are the defaults (the paper's sizes, FACTR's base architecture, from
``pact.common.paper``); ``conf/model/*.yaml`` only name the kind and presets shrink the sizes.
``pact.config.registry`` registers ``ModelConfig`` as the schema of ``cfg.model``, so a bad key or
type fails while composing and ``__post_init__``'s checks run before a stage starts. The same
dictionary travels in Lightning checkpoints (as a hyper-parameter) and in the exported policy's
``config.json``, so inference rebuilds exactly the network that was trained.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any

from pact.common import paper

MODEL_KINDS = ("cvae", "deterministic")
REC_REDUCTIONS = ("mean", "sum_steps")
CURRICULUM_OPERATORS = ("blur", "downsample")
CURRICULUM_SPACES = ("latent", "pixel")
CURRICULUM_SCHEDULES = ("linear", "cos", "exp", "step", "const", "none")


@dataclass
class ViTConfig:
    """A timm-style VisionTransformer image encoder (paper: FACTR's ViT-B/16).

    Args:
        patch_size: square patch side (pixels; FACTR: 16).
        width: token width (FACTR: 768).
        depth: transformer blocks (FACTR: 12).
        heads: attention heads (FACTR: 12).
        mlp_ratio: MLP hidden width / token width (FACTR: 4.0).
        pretrained_path: a local timm / MAE / data4robotics checkpoint (null: random init).
    """

    patch_size: int = 16
    width: int = 768
    depth: int = 12
    heads: int = 12
    mlp_ratio: float = 4.0
    pretrained_path: str | None = None


@dataclass
class CurriculumConfig:
    """FACTR's curriculum: corrupt the vision input early in training so the policy uses force.

    Args:
        operator: blur | downsample.
        space: latent (the CLS feature z^V, along its feature axis) | pixel (the image).
        start_scale: corruption scale at the start (paper: 7).
        schedule: decay after the hold: linear | cos | exp | step | const | none.
        hold_fraction: fraction of training the scale stays at start_scale (FACTR: 2/3, written
            0.667 as in its config).
    """

    operator: str = "blur"
    space: str = "latent"
    start_scale: float = paper.CURRICULUM_START_SCALE
    schedule: str = "linear"
    hold_fraction: float = 0.667


@dataclass
class ModelConfig:
    """The policy network: ViT / torque encoder, CVAE latent path, transformer decoder.

    Args:
        name: the model option's name (cvae | deterministic).
        kind: cvae (Proposed: CVAE with an observation-conditioned prior) | deterministic
            (the FACTR baseline: no latent path; the latent keys are unused).
        image_size: square model input (pixels; paper: 224, resized from 640x480).
        vit: the image encoder (ViTConfig).
        d_model: transformer width (FACTR: 512).
        n_heads: attention heads (FACTR: 8).
        n_encoder_layers: observation encoder layers (FACTR: 4).
        n_decoder_layers: action decoder layers (FACTR: 6).
        dim_feedforward: transformer FFN width (FACTR: 3200).
        dropout: transformer dropout (FACTR: 0.1).
        chunk_size: k + 1 action steps per chunk (30 Hz steps; paper: 100).
        action_dim: d_a, joint positions (paper: 7).
        torque_dim: external joint-torque estimates (paper: 7).
        latent_dim: d_z (paper: 16).
        posterior_layers: q_phi, transformer encoder layers (paper: 3).
        posterior_heads: q_phi attention heads (paper: 8).
        prior_layers: p_psi, MLP layers with GELU (paper: 3).
        beta: KL coefficient (paper: 1).
        rec_reduction: sum_steps (L1 summed over the chunk's steps, the paper's implementation
            note) | mean (also over the steps, the paper's equation; the CVAE then collapses to
            its prior, see pact/model/losses.py).
        curriculum: FACTR's curriculum (CurriculumConfig).
        joint_position_token: add a third encoder token, an MLP of the measured joint positions
            (z-scored with the action statistics), as ACT's qpos input. Off: the paper's policy
            sees only the image and tau_ext (issue 15 lists the missing proprioception as a
            likely cause of the closed-loop gap).
        torque_change_token: add an encoder token, an MLP of the high-passed tau_ext (tau_ext
            minus a 1 s causal baseline, pact.control.torque_change; divided by the torque
            statistics' std), the slow force baseline the expert reads the lead against. Off:
            the paper's single tau_ext sample (issue 15, cause 2).
    """

    name: str = "cvae"
    kind: str = "cvae"
    image_size: int = paper.IMAGE_SIZE
    vit: ViTConfig = field(default_factory=ViTConfig)
    d_model: int = 512
    n_heads: int = 8
    n_encoder_layers: int = 4
    n_decoder_layers: int = 6
    dim_feedforward: int = 3200
    dropout: float = 0.1
    chunk_size: int = paper.CHUNK_SIZE
    action_dim: int = paper.ACTION_DIM
    torque_dim: int = paper.TORQUE_DIM
    latent_dim: int = paper.LATENT_DIM
    posterior_layers: int = paper.POSTERIOR_LAYERS
    posterior_heads: int = paper.POSTERIOR_HEADS
    prior_layers: int = paper.PRIOR_LAYERS
    beta: float = paper.BETA
    rec_reduction: str = "sum_steps"
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    joint_position_token: bool = False
    torque_change_token: bool = False

    @property
    def context_tokens(self) -> int:
        """Tokens of H^E: vision, force (, joint position) (, torque change)."""
        return 2 + int(self.joint_position_token) + int(self.torque_change_token)

    def __post_init__(self) -> None:
        _check_choice("kind", self.kind, MODEL_KINDS)
        _check_choice("rec_reduction", self.rec_reduction, REC_REDUCTIONS)
        _check_choice("curriculum.operator", self.curriculum.operator, CURRICULUM_OPERATORS)
        _check_choice("curriculum.space", self.curriculum.space, CURRICULUM_SPACES)
        _check_choice("curriculum.schedule", self.curriculum.schedule, CURRICULUM_SCHEDULES)
        positive = {
            "image_size": self.image_size, "d_model": self.d_model, "n_heads": self.n_heads,
            "n_encoder_layers": self.n_encoder_layers, "n_decoder_layers": self.n_decoder_layers,
            "dim_feedforward": self.dim_feedforward, "chunk_size": self.chunk_size,
            "action_dim": self.action_dim, "torque_dim": self.torque_dim,
            "latent_dim": self.latent_dim, "posterior_layers": self.posterior_layers,
            "posterior_heads": self.posterior_heads, "prior_layers": self.prior_layers,
            "vit.patch_size": self.vit.patch_size, "vit.width": self.vit.width,
            "vit.depth": self.vit.depth, "vit.heads": self.vit.heads,
        }
        for key, value in positive.items():
            if not isinstance(value, int) or value < 1:
                raise ValueError(f"model.{key}={value!r}: must be a positive integer")
        if self.image_size % self.vit.patch_size:
            raise ValueError(
                f"model.image_size={self.image_size} is not a multiple of "
                f"model.vit.patch_size={self.vit.patch_size}"
            )
        for width_key, width, heads_key, heads in (
            ("d_model", self.d_model, "n_heads", self.n_heads),
            ("d_model", self.d_model, "posterior_heads", self.posterior_heads),
            ("vit.width", self.vit.width, "vit.heads", self.vit.heads),
        ):
            if width % heads:
                raise ValueError(f"model.{width_key}={width} is not divisible by "
                                 f"model.{heads_key}={heads}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"model.dropout={self.dropout}: must be in [0, 1)")
        if self.prior_layers < 2:
            raise ValueError(f"model.prior_layers={self.prior_layers}: the prior MLP needs >= 2")
        if not 0.0 <= self.curriculum.hold_fraction < 1.0:
            raise ValueError(
                f"model.curriculum.hold_fraction={self.curriculum.hold_fraction}: must be in [0, 1)"
            )
        if self.curriculum.start_scale < 0:
            raise ValueError(f"model.curriculum.start_scale={self.curriculum.start_scale}: < 0")

    @property
    def is_cvae(self) -> bool:
        return self.kind == "cvae"

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "model config") -> ModelConfig:
        """Strict: an unknown key is an error naming it (a typo would otherwise be ignored)."""
        data = dict(data)
        vit = _build(ViTConfig, data.pop("vit", {}) or {}, f"{source}: vit")
        curriculum = _build(CurriculumConfig, data.pop("curriculum", {}) or {},
                            f"{source}: curriculum")
        try:
            return _build(cls, {**data, "vit": vit, "curriculum": curriculum}, source)
        except ValueError as err:
            raise ValueError(f"{source}: {err}") from None


def _build(cls: type, data: dict[str, Any], source: str) -> Any:
    known = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(f"{source}: unknown keys {unknown}; expected some of {sorted(known)}")
    return cls(**data)


def _check_choice(key: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise ValueError(f"model.{key}={value!r}: expected one of {choices}")


@dataclass
class EnsembleConfig:
    """Ensemble disagreement (issue 17, ``+exp=ensemble``; pact.model.ensemble).

    Args:
        enabled: the condition's policy is an ensemble of deterministic members (set by
            +exp=ensemble): train builds ``train_ensemble/policy``, eval and calibrate load it.
        members: N; member i is trained with seed + i, member 0 is the FACTR policy itself
            (train_factr, reused when up to date). controller.num_samples must equal N.
    """

    enabled: bool = False
    members: int = 3

    def __post_init__(self) -> None:
        if self.members < 2:
            raise ValueError(f"ensemble.members={self.members}: an ensemble needs >= 2")
