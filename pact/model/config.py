"""The model configuration: one plain dataclass tree, read from ``conf/model/*.yaml``.

The same dictionary travels in Lightning checkpoints (as a hyper-parameter) and in the exported
policy's ``config.json``, so inference rebuilds exactly the network that was trained.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any

MODEL_KINDS = ("cvae", "deterministic")
REC_REDUCTIONS = ("mean", "sum_steps")
CURRICULUM_OPERATORS = ("blur", "downsample")
CURRICULUM_SPACES = ("latent", "pixel")
CURRICULUM_SCHEDULES = ("linear", "cos", "exp", "step", "const", "none")


@dataclass
class ViTConfig:
    """A timm-style VisionTransformer; the paper's ViT-B/16 is width 768, depth 12, heads 12."""

    patch_size: int = 16
    width: int = 768
    depth: int = 12
    heads: int = 12
    mlp_ratio: float = 4.0
    pretrained_path: str | None = None  # a local timm / MAE / data4robotics checkpoint


@dataclass
class CurriculumConfig:
    """FACTR's curriculum: corrupt the vision input early in training so the policy uses force."""

    operator: str = "blur"  # blur | downsample
    space: str = "latent"  # latent (the CLS feature z^V, along its feature axis) | pixel (image)
    start_scale: float = 7.0  # paper: 7
    schedule: str = "linear"  # linear | cos | exp | step | const | none
    hold_fraction: float = 2 / 3  # the scale stays at start_scale for this fraction of training


@dataclass
class ModelConfig:
    name: str = "cvae"
    kind: str = "cvae"  # cvae (Proposed) | deterministic (FACTR baseline)
    image_size: int = 224
    vit: ViTConfig = field(default_factory=ViTConfig)
    d_model: int = 512
    n_heads: int = 8
    n_encoder_layers: int = 4
    n_decoder_layers: int = 6
    dim_feedforward: int = 3200
    dropout: float = 0.1
    chunk_size: int = 100  # k + 1
    action_dim: int = 7  # d_a
    torque_dim: int = 7
    latent_dim: int = 16  # d_z
    posterior_layers: int = 3
    posterior_heads: int = 8
    prior_layers: int = 3
    beta: float = 1.0
    # sum_steps: L1 summed over the chunk's steps (the paper's implementation note); mean: also
    # averaged over the steps (the paper's equation), under which the CVAE collapses to its prior.
    rec_reduction: str = "sum_steps"
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)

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
