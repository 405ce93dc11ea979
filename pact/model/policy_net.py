"""The networks of the paper's Fig. 1, in plain torch (no Lightning).

    image I_t --ViT--> z^V --(curriculum)--+
                                           +--> [z^V; z^F] --h_theta--> H^E (B, 2, d)
    torque tau_t --MLP--> z^F -------------+
    CVAE (Proposed):   training  z ~ q_phi(z | H^E, q_{t:t+k});  inference  z ~ p_psi(z | H^E)
    decoder pi_theta:  learned queries attend to [H^E; proj(z)] -> MLP -> q_hat (B, K+1, d_a)
    Deterministic FACTR baseline: the same without the latent path (memory = H^E).
"""

from __future__ import annotations

import torch
from torch import nn

from pact.model.config import ModelConfig
from pact.model.curriculum import corrupt
from pact.model.losses import kl_diag_gaussians, masked_l1, reparameterize
from pact.model.vit import VisionTransformer

# The posterior starts narrow (sigma ~ 0.2) so the latent is informative from the first step and
# the decoder learns to read it before the KL term can collapse q onto p; the prior starts wide
# (sigma 1) so that the KL pull on the posterior mean, (mu_q - mu_p) / sigma_p^2, starts weak.
POSTERIOR_INITIAL_LOGVAR = -3.0
PRIOR_INITIAL_LOGVAR = 0.0

# The ViT checkpoints we load were trained on ImageNet-normalised images.
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def _encoder_stack(d_model: int, heads: int, ffn: int, dropout: float, layers: int
                   ) -> nn.TransformerEncoder:
    layer = nn.TransformerEncoderLayer(d_model, heads, ffn, dropout, batch_first=True)
    return nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)


def _gaussian_head(width: int, latent_dim: int, initial_logvar: float) -> nn.Linear:
    """Linear layer to [mu; logvar] (2 d_z) with the logvar half biased to ``initial_logvar``."""
    head = nn.Linear(width, 2 * latent_dim)
    with torch.no_grad():
        head.bias[latent_dim:] = initial_logvar
    return head


class ImageNormalization(nn.Module):
    """(B, 3, H, W) in [0, 1] -> (x - mean) / std with the ImageNet constants."""

    def __init__(self) -> None:
        super().__init__()
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)

    def forward(self, image: torch.Tensor) -> torch.Tensor:
        return (image - self.mean) / self.std


class TorqueEncoder(nn.Module):
    """z^F = MLP(tau): (B, torque_dim) z-scored external torque -> (B, d)."""

    def __init__(self, torque_dim: int, d_model: int):
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(torque_dim, d_model), nn.GELU(),
                                 nn.Linear(d_model, d_model))

    def forward(self, external_torque: torch.Tensor) -> torch.Tensor:
        return self.mlp(external_torque)


class ObservationEncoder(nn.Module):
    """H^E = h_theta([z^V; z^F]): image (B, 3, S, S) in [0, 1], torque (B, 7) -> (B, 2, d)."""

    def __init__(self, config: ModelConfig):
        super().__init__()
        vit = config.vit
        self.curriculum = config.curriculum
        self.image_norm = ImageNormalization()
        self.vit = VisionTransformer(config.image_size, vit.patch_size, vit.width, vit.depth,
                                     vit.heads, vit.mlp_ratio)
        # The (possibly blurred) CLS feature is projected to the token width, as in FACTR.
        self.vision_proj = nn.Sequential(nn.Linear(vit.width, config.d_model),
                                         nn.LayerNorm(config.d_model))
        self.torque_encoder = TorqueEncoder(config.torque_dim, config.d_model)
        # The same MLP form for q (model.joint_position_token): ACT's proprioception input.
        self.joint_encoder = (TorqueEncoder(config.action_dim, config.d_model)
                              if config.joint_position_token else None)
        # And for the high-passed torque (model.torque_change_token): the slow-baseline cue.
        self.torque_change_encoder = (TorqueEncoder(config.torque_dim, config.d_model)
                                      if config.torque_change_token else None)
        # vision, force (, joint position) (, torque change)
        self.token_type = nn.Parameter(torch.randn(config.context_tokens, config.d_model) * 0.02)
        self.fusion = _encoder_stack(config.d_model, config.n_heads, config.dim_feedforward,
                                     config.dropout, config.n_encoder_layers)

    def vision_feature(self, image: torch.Tensor, curriculum_scale: float = 0.0) -> torch.Tensor:
        """z^V (B, width), with the curriculum operator applied at ``curriculum_scale``."""
        space, operator = self.curriculum.space, self.curriculum.operator
        if space == "pixel":
            image = corrupt(image, operator, space, curriculum_scale)
        feature = self.vit(self.image_norm(image))
        if space == "latent":
            feature = corrupt(feature, operator, space, curriculum_scale)
        return feature

    def forward(self, image: torch.Tensor, external_torque: torch.Tensor,
                curriculum_scale: float = 0.0, joint_position: torch.Tensor | None = None,
                torque_change: torch.Tensor | None = None) -> torch.Tensor:
        """-> H^E (B, n, d); joint_position (B, 7) z-scored and torque_change (B, 7) scaled by
        the torque std, each required iff its token is on."""
        parts = [self.vision_proj(self.vision_feature(image, curriculum_scale)),
                 self.torque_encoder(external_torque)]
        if self.joint_encoder is not None:
            if joint_position is None:
                raise ValueError("model.joint_position_token: the policy needs the measured "
                                 "joint positions (joint_position)")
            parts.append(self.joint_encoder(joint_position))
        if self.torque_change_encoder is not None:
            if torque_change is None:
                raise ValueError("model.torque_change_token: the policy needs the high-passed "
                                 "torque (torque_change)")
            parts.append(self.torque_change_encoder(torque_change))
        tokens = torch.stack(parts, dim=1) + self.token_type  # X_t (B, n, d)
        return self.fusion(tokens)


class PosteriorNet(nn.Module):
    """q_phi(z | H^E, q_{t:t+k}): a Transformer encoder over [CLS; H^E; embedded chunk]."""

    def __init__(self, config: ModelConfig):
        super().__init__()
        d = config.d_model
        self.cls = nn.Parameter(torch.randn(1, 1, d) * 0.02)
        self.action_embed = nn.Linear(config.action_dim, d)
        self.context_tokens = config.context_tokens
        self.position = nn.Parameter(
            torch.randn(1, 1 + self.context_tokens + config.chunk_size, d) * 0.02)
        self.encoder = _encoder_stack(d, config.posterior_heads, config.dim_feedforward,
                                      config.dropout, config.posterior_layers)
        self.to_gaussian = _gaussian_head(d, config.latent_dim, POSTERIOR_INITIAL_LOGVAR)

    def forward(self, context: torch.Tensor, action: torch.Tensor, is_pad: torch.Tensor
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """context H^E (B, 2, d), action (B, K+1, d_a), is_pad (B, K+1) -> mu, logvar (B, d_z)."""
        batch = action.shape[0]
        tokens = torch.cat([self.cls.expand(batch, -1, -1), context, self.action_embed(action)],
                           dim=1) + self.position
        # CLS and H^E are never padding; padded action steps are hidden from attention.
        always_valid = torch.zeros(batch, 1 + self.context_tokens, dtype=torch.bool,
                                   device=is_pad.device)
        out = self.encoder(tokens, src_key_padding_mask=torch.cat([always_valid, is_pad], dim=1))
        mu, logvar = self.to_gaussian(out[:, 0]).chunk(2, dim=-1)
        return mu, logvar


class PriorNet(nn.Module):
    """p_psi(z | H^E): an MLP with GELU on the flattened H^E (B, 2d) -> mu, logvar (B, d_z)."""

    def __init__(self, config: ModelConfig):
        super().__init__()
        d = config.d_model
        layers: list[nn.Module] = []
        width = config.context_tokens * d
        for _ in range(config.prior_layers - 1):
            layers += [nn.Linear(width, d), nn.GELU()]
            width = d
        layers.append(_gaussian_head(width, config.latent_dim, PRIOR_INITIAL_LOGVAR))
        self.mlp = nn.Sequential(*layers)

    def forward(self, context: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mu, logvar = self.mlp(context.flatten(1)).chunk(2, dim=-1)
        return mu, logvar


class ActionDecoder(nn.Module):
    """pi_theta: K+1 learned queries attend to the memory; an MLP maps them to actions."""

    def __init__(self, config: ModelConfig, memory_tokens: int):
        super().__init__()
        d = config.d_model
        self.queries = nn.Parameter(torch.randn(1, config.chunk_size, d) * 0.02)  # q_emb
        self.memory_type = nn.Parameter(torch.randn(1, memory_tokens, d) * 0.02)
        layer = nn.TransformerDecoderLayer(d, config.n_heads, config.dim_feedforward,
                                           config.dropout, batch_first=True)
        self.decoder = nn.TransformerDecoder(layer, config.n_decoder_layers)
        self.head = nn.Sequential(nn.Linear(d, d), nn.GELU(), nn.Linear(d, config.action_dim))

    def forward(self, memory: torch.Tensor) -> torch.Tensor:
        """memory (B, n_mem, d) -> q_hat (B, K+1, d_a)."""
        tgt = self.queries.expand(memory.shape[0], -1, -1)
        return self.head(self.decoder(tgt, memory + self.memory_type))  # q_hat = MLP(H^D)


class PolicyNet(nn.Module):
    """The whole policy; ``config.kind`` picks the CVAE or the deterministic FACTR baseline."""

    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        self.encoder = ObservationEncoder(config)
        self.posterior: PosteriorNet | None = None
        self.prior: PriorNet | None = None
        if config.is_cvae:
            self.posterior = PosteriorNet(config)
            self.prior = PriorNet(config)
            self.latent_proj = nn.Linear(config.latent_dim, config.d_model)
        self.decoder = ActionDecoder(config, memory_tokens=config.context_tokens
                                     + (1 if config.is_cvae else 0))

    @property
    def is_cvae(self) -> bool:
        return self.config.is_cvae

    def encode(self, image: torch.Tensor, external_torque: torch.Tensor,
               curriculum_scale: float = 0.0, joint_position: torch.Tensor | None = None,
               torque_change: torch.Tensor | None = None) -> torch.Tensor:
        """image (B, 3, S, S) in [0, 1], torque (B, 7) z-scored (, joint_position (B, 7)
        z-scored) (, torque_change (B, 7) / torque std) -> H^E (B, n, d), n =
        config.context_tokens.

        The curriculum only ever corrupts in training mode: evaluation sees scale 0.
        """
        scale = curriculum_scale if self.training else 0.0
        return self.encoder(image, external_torque, scale, joint_position, torque_change)

    def encode_batch(self, batch: dict[str, torch.Tensor], curriculum_scale: float = 0.0
                     ) -> torch.Tensor:
        """``encode`` of a pact.data batch (image, external_torque, joint_position,
        torque_change; the last two read only by a policy with their token)."""
        return self.encode(batch["image"], batch["external_torque"], curriculum_scale,
                           batch.get("joint_position"), batch.get("torque_change"))

    def decode(self, context: torch.Tensor, z: torch.Tensor | None = None) -> torch.Tensor:
        """H^E (B, 2, d) and z (B, d_z) (CVAE) or None (deterministic) -> (B, K+1, d_a)."""
        if self.is_cvae:
            if z is None:
                raise ValueError("the CVAE decoder needs a latent z")
            memory = torch.cat([context, self.latent_proj(z).unsqueeze(1)], dim=1)
        else:
            if z is not None:
                raise ValueError("the deterministic policy has no latent input")
            memory = context
        return self.decoder(memory)

    def prior_distribution(self, context: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self._require(self.prior, "prior")(context)

    def posterior_distribution(self, context: torch.Tensor, action: torch.Tensor,
                               is_pad: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return self._require(self.posterior, "posterior")(context, action, is_pad)

    def _require(self, net: nn.Module | None, what: str) -> nn.Module:
        if net is None:
            raise ValueError(f"the {self.config.kind} policy has no {what} network")
        return net

    def sample_chunks(self, context: torch.Tensor, num_samples: int,
                      noise: torch.Tensor | None = None) -> torch.Tensor:
        """H^E (B, 2, d) -> (B, M, K+1, d_a): M prior samples per observation, one decoder pass.

        ``noise`` (B, M, d_z) fixes eps of z = mu_p + sigma_p eps; the deterministic policy
        decodes once and repeats its single chunk M times.
        """
        batch = context.shape[0]
        if not self.is_cvae:
            return self.decode(context).unsqueeze(1).expand(-1, num_samples, -1, -1)
        mu, logvar = self.prior_distribution(context)
        if noise is None:
            noise = torch.randn(batch, num_samples, mu.shape[-1], device=mu.device, dtype=mu.dtype)
        z = reparameterize(mu.unsqueeze(1), logvar.unsqueeze(1), noise)  # (B, M, d_z)
        memory_context = context.repeat_interleave(num_samples, dim=0)  # (B M, 2, d)
        chunks = self.decode(memory_context, z.reshape(batch * num_samples, -1))
        return chunks.reshape(batch, num_samples, *chunks.shape[1:])

    def compute_loss(self, batch: dict[str, torch.Tensor], curriculum_scale: float = 0.0,
                     noise: torch.Tensor | None = None, kl_weight: float | None = None
                     ) -> dict[str, torch.Tensor]:
        """L = L_rec + beta L_KL on a batch (keys image, external_torque, action, action_is_pad).

        Returns loss, rec, kl (scalars) and, for the CVAE, prior_var / posterior_var (d_z,), the
        batch-mean variance of each latent dimension. ``noise`` (B, d_z) fixes the
        reparameterisation eps (training resumes bit-exactly); the posterior mean is used in eval.
        ``kl_weight`` overrides beta (the KL warm-up); None means ``config.beta``.
        """
        context = self.encode_batch(batch, curriculum_scale)
        action, is_pad = batch["action"], batch["action_is_pad"]
        if not self.is_cvae:
            rec = masked_l1(self.decode(context), action, is_pad, self.config.rec_reduction)
            return {"loss": rec, "rec": rec, "kl": torch.zeros_like(rec)}
        mu_q, logvar_q = self.posterior_distribution(context, action, is_pad)
        mu_p, logvar_p = self.prior_distribution(context)
        if self.training:
            if noise is None:
                noise = torch.randn_like(mu_q)
            z = reparameterize(mu_q, logvar_q, noise)
        else:
            z = mu_q
        rec = masked_l1(self.decode(context, z), action, is_pad, self.config.rec_reduction)
        kl = kl_diag_gaussians(mu_q, logvar_q, mu_p, logvar_p).mean()
        return {
            "loss": rec + (self.config.beta if kl_weight is None else kl_weight) * kl,
            "rec": rec,
            "kl": kl,
            "prior_var": logvar_p.detach().exp().mean(dim=0),
            "posterior_var": logvar_q.detach().exp().mean(dim=0),
        }
