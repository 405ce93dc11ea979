"""pact's learned policies: ViT/torque CVAE (Proposed) and the deterministic FACTR baseline.

Inference needs only this package: ``load_policy(dir).sample(image, torque, num_samples=M)``.
"""

from pact.model.config import CurriculumConfig, ModelConfig, ViTConfig
from pact.model.policy import Policy, load_policy, save_policy
from pact.model.policy_net import PolicyNet

__all__ = [
    "CurriculumConfig",
    "ModelConfig",
    "Policy",
    "PolicyNet",
    "ViTConfig",
    "load_policy",
    "save_policy",
]
