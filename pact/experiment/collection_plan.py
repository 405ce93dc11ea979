"""The collection plan: which episodes a store holds, their seeds, split and gains, and the
config that decides the store's bytes (hashed into its manifest). Used by ``pact.collect``."""

from __future__ import annotations

import hashlib
import json
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from pact.common.errors import PactError
from pact.control.runtime_config import latency_settings
from pact.data.episode_file import IMAGE_CODECS
from pact.data.manifest import EpisodePlan
from pact.data.split import split_of_trial, stratified_split

# The data keys that decide what is recorded; together with sim, human and seed they form the
# store's config hash. Keys such as num_workers, repair or the loader settings are left out: they
# change how the store is made or read, not its bytes.
COLLECTION_KEYS = (
    "controller",
    "directions",
    "stiffness_profiles",
    "trials_per_condition",
    "val_fraction",
    "store_image_size",
    "image_codec",
    "jpeg_quality",
    "png_compression",
)



def _name_key(name: str) -> int:
    """A stable 32-bit number for a condition name (seeds must not depend on list order)."""
    return int.from_bytes(hashlib.sha256(name.encode()).digest()[:4], "little")


def trial_seed(
    base_seed: int, stiffness: str, direction: str, trial_index: int, attempt: int
) -> int:
    """The simulator seed of one attempt of one trial: a pure function of its identity."""
    sequence = np.random.SeedSequence(
        entropy=int(base_seed),
        spawn_key=(_name_key(stiffness), _name_key(direction), int(trial_index), int(attempt)),
    )
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def plan_episodes(data_cfg: DictConfig | dict) -> list[EpisodePlan]:
    """Every episode of the design, in store order (stiffness, direction, trial index)."""
    directions = list(data_cfg["directions"])
    stiffness_profiles = list(data_cfg["stiffness_profiles"])
    per_condition = int(data_cfg["trials_per_condition"])
    n_train = stratified_split(
        per_condition, directions, stiffness_profiles, float(data_cfg["val_fraction"])
    )
    return [
        EpisodePlan(s, d, i, split_of_trial(i, per_condition, n_train[(s, d)]))
        for s in stiffness_profiles
        for d in directions
        for i in range(per_condition)
    ]


def profile_gains(data_cfg: DictConfig | dict, stiffness: str) -> dict[str, list[float]]:
    """Table I's ``stiffness`` profile (pact.control.profiles) -> {"K": 7 floats, "D": 7 floats}.

    ``data_cfg`` is unused: the gains are the paper's, never a config copy of them."""
    from pact.control.profiles import PROFILES

    if stiffness not in PROFILES:
        raise PactError(f"data.stiffness_profiles lists {stiffness!r} but Table I "
                        f"(pact.control.profiles) has only {sorted(PROFILES)}")
    k, d = PROFILES[stiffness]
    return {"K": k.tolist(), "D": d.tolist()}


def dagger_options(cfg: DictConfig) -> dict[str, Any] | None:
    """What decides a DAgger store's rollouts besides sim, human and seed (pact.experiment.dagger),
    or None for an expert store: the driving policy's training hash (not its path, so a moved
    outputs folder keeps its stores), the round, and the runtime settings eval would run it with."""
    from pact.experiment.dagger import check_policy_dir, driving_policy_dir

    policy = driving_policy_dir(cfg)
    if policy is None:
        return None
    return {
        "policy_hash": check_policy_dir(str(policy)),
        "round": int(cfg.data.dagger.round),
        "follow_measured": bool(cfg.data.dagger.follow_measured),
        "controller": OmegaConf.to_container(cfg.controller, resolve=True),
        **latency_settings(cfg.eval),
    }


def collection_config(cfg: DictConfig) -> dict[str, Any]:
    """The resolved config that decides the store's bytes (hashed into the manifest).

    An expert store's keys are COLLECTION_KEYS and the profiles' gains; a DAgger store adds
    ``data.dagger`` (``dagger_options``), so an expert store's hash is what it always was."""
    data = cfg.data
    missing = [k for k in (*COLLECTION_KEYS, "name") if k not in data]
    if missing:
        raise PactError(f"data config lacks keys {missing} (see conf/data/default.yaml)")
    resolved = OmegaConf.to_container(data, resolve=True)
    chosen = {k: resolved[k] for k in COLLECTION_KEYS}
    _check_collection_values(chosen)
    chosen["profiles"] = {s: profile_gains(resolved, s) for s in resolved["stiffness_profiles"]}
    dagger = dagger_options(cfg)
    if dagger is not None:
        chosen["dagger"] = dagger
    return {
        "seed": int(cfg.seed),
        "data": chosen,
        "sim": OmegaConf.to_container(cfg.sim, resolve=True) if "sim" in cfg else {},
        "human": OmegaConf.to_container(cfg.human, resolve=True) if "human" in cfg else {},
    }


def _check_collection_values(data: dict[str, Any]) -> None:
    """Values collect() would otherwise trip over half way, named by their key."""
    size = data["store_image_size"]
    if size is not None and (not isinstance(size, int) or isinstance(size, bool) or size < 1):
        raise PactError(f"data.store_image_size={size!r}: expected a positive integer or null")
    if data["image_codec"] not in IMAGE_CODECS:
        raise PactError(
            f"data.image_codec={data['image_codec']!r}: expected one of {sorted(IMAGE_CODECS)}"
        )
    if not 0 <= int(data["jpeg_quality"]) <= 100:
        raise PactError(f"data.jpeg_quality={data['jpeg_quality']}: expected 0..100")
    if not 0 <= int(data["png_compression"]) <= 9:
        raise PactError(f"data.png_compression={data['png_compression']}: expected 0..9")
    for key in ("directions", "stiffness_profiles"):
        if not isinstance(data[key], list) or not data[key]:
            raise PactError(f"data.{key}={data[key]!r}: expected a non-empty list")
    try:
        stratified_split(
            data["trials_per_condition"], data["directions"], data["stiffness_profiles"],
            float(data["val_fraction"]),
        )
    except (TypeError, ValueError) as err:
        raise PactError(str(err)) from None


def hash_config(collection_cfg: dict[str, Any]) -> str:
    payload = json.dumps(collection_cfg, sort_keys=True, default=str)
    return hashlib.sha256(payload.encode()).hexdigest()
