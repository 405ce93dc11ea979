"""Ensemble disagreement (issue 17): N deterministic policies, their spread in place of the CVAE's.

An ensemble directory holds no weights of its own:

    config.json   {"format_version": 1, "model": <member 0's ModelConfig>,
                   "ensemble": {"members": [<member dirs, relative>], "seeds": [...]}}
    train.json    {"config_hash": <hash of the members' training hashes>, ...}

``load_policy`` loads it as an :class:`EnsemblePolicy`, whose ``sample`` returns the N members'
chunks (N, K+1, d_a) in the same normalised action space: member 0's chunk drives the robot
(it is the FACTR policy itself), and all N go to the same sigma -> alpha pipeline as the CVAE's
M samples (``controller.num_samples`` must equal N). Every member must share the statistics
(the same store), so their chunks are comparable.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import torch

from pact.common.layout import CONFIG_NAME, TRAIN_RECORD_NAME
from pact.common.utils import atomic_write_json, config_hash, load_json, read_json

ENSEMBLE_KEY = "ensemble"


class EnsemblePolicy:
    """N loaded deterministic policies behind the ``Policy.sample`` / ``denormalize`` interface."""

    is_stochastic = True  # its members disagree: a spread, as the CVAE's samples have

    def __init__(self, members: list, source: str = "ensemble") -> None:
        if len(members) < 2:
            raise ValueError(f"{source}: an ensemble needs >= 2 members, got {len(members)}")
        first = members[0]
        for i, member in enumerate(members):
            if member.is_stochastic:
                raise ValueError(f"{source}: member {i} is a CVAE; members are deterministic")
            if member.stats.to_dict() != first.stats.to_dict():
                raise ValueError(f"{source}: member {i} was trained on other statistics than "
                                 "member 0 (another store?): their chunks are not comparable")
        self.members = members
        self.config = first.config
        self.stats = first.stats
        self.chunk_size = first.chunk_size

    def with_runtime(self, runtime: str) -> EnsemblePolicy:
        """The ensemble with every member's ``sample`` on ``runtime`` (pact.model.graph)."""
        return EnsemblePolicy([m.with_runtime(runtime) for m in self.members])

    def prepare(self, num_samples: int, prior_mean_first: bool = False) -> None:
        """Each member ahead of the first ``sample``: one chunk each (a graph runtime compiles)."""
        for member in self.members:
            member.prepare(1)

    def sample(self, image: np.ndarray, torque: np.ndarray, num_samples: int | None = None,
               generator: torch.Generator | None = None,
               joint_position: np.ndarray | None = None,
               prior_mean_first: bool = False,
               torque_change: np.ndarray | None = None) -> np.ndarray:
        """One raw observation -> (N, K+1, d_a): member i's chunk in row i.

        ``num_samples`` must be N (controller.num_samples); ``generator`` is unused (the members
        are deterministic). ``prior_mean_first`` prepends the members' mean chunk -> (N+1, ...).
        """
        if num_samples is not None and num_samples != len(self.members):
            raise ValueError(f"controller.num_samples={num_samples}, but this ensemble has "
                             f"{len(self.members)} members (set ensemble.members to match)")
        chunks = np.stack([m.sample(image, torque, 1, joint_position=joint_position,
                                    torque_change=torque_change)[0]
                           for m in self.members])
        if prior_mean_first:
            chunks = np.concatenate([chunks.mean(axis=0, keepdims=True), chunks])
        return chunks

    def denormalize(self, chunk: np.ndarray) -> np.ndarray:
        return self.members[0].denormalize(chunk)


def load_ensemble(path: str | Path, device: str | torch.device, load_member) -> EnsemblePolicy:
    """The ensemble directory ``path``; ``load_member(dir, device)`` loads one member policy
    (``pact.model.policy.load_policy`` passes itself, so this module never imports it)."""
    path = Path(path)
    spec = load_json(path / CONFIG_NAME, "policy config")[ENSEMBLE_KEY]
    members = spec.get("members") if isinstance(spec, dict) else None
    if not isinstance(members, list) or not all(isinstance(m, str) for m in members):
        raise ValueError(f"{path / CONFIG_NAME}: ensemble.members must be a list of member "
                         "directories")
    return EnsemblePolicy([load_member(path / m, device) for m in members],
                          source=str(path / CONFIG_NAME))


def save_ensemble(out_dir: str | Path, member_dirs: list[Path], seeds: list[int]) -> Path:
    """Write the ensemble directory (config.json and train.json) over trained member policies."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    first = read_json(Path(member_dirs[0]) / CONFIG_NAME, "member policy config")
    hashes = [read_json(Path(m) / TRAIN_RECORD_NAME, "member training record")["config_hash"]
              for m in member_dirs]
    atomic_write_json(out_dir / CONFIG_NAME, {
        "format_version": first["format_version"], "model": first["model"],
        ENSEMBLE_KEY: {"members": [os.path.relpath(m, out_dir) for m in member_dirs],
                       "seeds": [int(s) for s in seeds]},
    })
    atomic_write_json(out_dir / TRAIN_RECORD_NAME, {
        "config_hash": config_hash(hashes), "members": len(member_dirs), "member_hashes": hashes,
        "model_kind": "ensemble",
    })
    return out_dir
