"""``manifest.json``: the index of an episode store, and the only record of the split.

Layout of a store ``${paths.data_dir}/<data.name>/``::

    manifest.json           this file (rewritten atomically after every finished episode)
    stats.json              NormStats of the training split (pact.data.stats), once complete
    timings.json            seconds per episode; kept apart so manifests of two runs compare equal
    <stiffness>_<direction>_<trial>.zip    one episode each (pact.data.episode_file)

The manifest holds no timestamps or timings: the same seed and config give the same bytes.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pact.common.layout import MANIFEST_NAME, STATS_NAME, TIMINGS_NAME  # noqa: F401  (re-exported)
from pact.common.utils import load_json
from pact.data.episode_file import DatasetError, EpisodeReader, atomic_write_bytes, sha256_file

MANIFEST_FORMAT = "pact-episode-store"
MANIFEST_VERSION = 1
SPLITS = ("train", "val")

# Key -> accepted types, checked on every read.
_TOP_KEYS: dict[str, tuple[type, ...]] = {
    "format": (str,),
    "version": (int,),
    "name": (str,),
    "config_hash": (str,),
    "planned_episodes": (int,),
    "complete": (bool,),
    "episodes": (list,),
}
_ENTRY_KEYS: dict[str, tuple[type, ...]] = {
    "file": (str,),
    "stiffness": (str,),
    "direction": (str,),
    "trial_index": (int,),
    "split": (str,),
    "seed": (int,),
    "attempts": (int,),
    "human_model": (str,),
    "success": (bool,),
    "length": (int,),
    "sha256": (str,),
}


@dataclass(frozen=True)
class EpisodePlan:
    """One planned episode of a store: its condition, trial index, split and file name."""

    stiffness: str
    direction: str
    trial_index: int
    split: str

    @property
    def file(self) -> str:
        return f"{self.stiffness}_{self.direction}_{self.trial_index:03d}.zip"


def store_dir_of(cfg: Any) -> Path:
    """``${paths.data_dir}/<data.name>`` (data_dir defaults to ``${paths.output_dir}/data``),
    ``<data.name>_<harness>`` for a harness other than the default (v2): demonstrations recorded
    with another partner model are another store (``pact.common.layout.run_group`` names runs
    alike)."""
    from pact.common.layout import harness_suffix

    paths = cfg.paths
    data_dir = paths.data_dir if "data_dir" in paths else Path(str(paths.output_dir)) / "data"
    return Path(str(data_dir)) / f"{cfg.data.name}{harness_suffix(cfg)}"


def condition_key(stiffness: str, direction: str) -> str:
    return f"{stiffness}/{direction}"


def describe_entry(entry: dict[str, Any]) -> str:
    """A short human-readable name of a manifest entry, for error messages."""
    return (
        f"manifest entry {entry.get('file')!r}: {entry.get('stiffness')}/{entry.get('direction')} "
        f"trial {entry.get('trial_index')}, split {entry.get('split')}, seed {entry.get('seed')}"
    )


def split_counts(episodes: list[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per split: total, by_condition ({"low/right": n, ...}), by_stiffness, by_direction."""
    counts: dict[str, dict[str, Any]] = {}
    for split in SPLITS:
        members = [e for e in episodes if e["split"] == split]
        counts[split] = {
            "total": len(members),
            "by_condition": dict(sorted(
                Counter(condition_key(e["stiffness"], e["direction"]) for e in members).items()
            )),
            "by_stiffness": dict(sorted(Counter(e["stiffness"] for e in members).items())),
            "by_direction": dict(sorted(Counter(e["direction"] for e in members).items())),
        }
    return counts


def build_manifest(
    name: str,
    config_hash: str,
    collection_config: dict[str, Any],
    planned_episodes: int,
    episodes: list[dict[str, Any]],
    commit: str = "not recorded",
) -> dict[str, Any]:
    """The manifest dict; ``episodes`` in plan order (stiffness, direction, trial).

    ``commit``: the code that recorded the episodes, "A, B" when runs of several commits each
    added some (see :func:`merge_commits`).
    """
    failures = Counter(f["reason"] for e in episodes for f in e.get("failures", []))
    return {
        "format": MANIFEST_FORMAT,
        "version": MANIFEST_VERSION,
        "name": name,
        "config_hash": config_hash,
        "commit": commit,
        "collection_config": collection_config,
        "planned_episodes": planned_episodes,
        "complete": len(episodes) == planned_episodes,
        "counts": split_counts(episodes),
        "attempts": sum(e["attempts"] for e in episodes),
        "failures": {"total": sum(failures.values()), "by_reason": dict(sorted(failures.items()))},
        "episodes": episodes,
    }


def merge_commits(recorded: str | None, current: str) -> str:
    """The manifest's commit after a run of ``current`` adds episodes to a store that said
    ``recorded``: each commit once, in the order they first wrote."""
    seen = [c for c in (recorded or "").split(", ") if c and c != "not recorded"]
    return ", ".join(seen + ([current] if current not in seen else []))


def manifest_entry(path: Path, plan: EpisodePlan) -> dict[str, Any]:
    """The manifest entry of a finished episode file: everything comes from the file itself."""
    with EpisodeReader(path) as reader:
        meta = reader.meta
    collection = meta.get("collection", {})
    return {
        "file": plan.file,
        "stiffness": plan.stiffness,
        "direction": plan.direction,
        "trial_index": plan.trial_index,
        "split": plan.split,
        "seed": int(meta["seed"]),
        "attempts": int(collection.get("attempts", 1)),
        "failures": list(collection.get("failures", [])),
        "human_model": str(meta["human_model"]),
        "success": bool(meta["success"]),
        "length": int(meta["length"]),
        "sha256": sha256_file(path),
        "bytes": path.stat().st_size,
    }


def manifest_bytes(manifest: dict[str, Any]) -> bytes:
    return (json.dumps(manifest, indent=1, sort_keys=True) + "\n").encode()


def write_if_changed(path: Path, data: bytes) -> bool:
    """Atomically replace ``path`` with ``data``; returns False (and writes nothing) when the
    file already holds them, so a re-run of a complete store leaves every file untouched."""
    if path.is_file() and path.read_bytes() == data:
        return False
    atomic_write_bytes(path, data)
    return True


def write_manifest(store_dir: Path, manifest: dict[str, Any]) -> bool:
    """Atomically replace manifest.json; returns False (and writes nothing) when unchanged."""
    return write_if_changed(Path(store_dir) / MANIFEST_NAME, manifest_bytes(manifest))


def _check_types(where: str, mapping: dict, spec: dict[str, tuple[type, ...]], path: Path) -> None:
    for key, types in spec.items():
        if key not in mapping:
            raise DatasetError(f"{path}: {where} lacks key {key!r}")
        value = mapping[key]
        # bool is an int in Python; an int field must not accept true/false.
        if not isinstance(value, types) or (bool not in types and isinstance(value, bool)):
            names = "/".join(t.__name__ for t in types)
            raise DatasetError(f"{path}: {where}.{key} must be {names}, got {value!r}")


def validate_manifest(manifest: Any, path: Path) -> dict[str, Any]:
    """Raise DatasetError naming the file and the key at fault; returns the manifest."""
    if not isinstance(manifest, dict):
        raise DatasetError(f"{path}: manifest must be a JSON object, got {type(manifest).__name__}")
    _check_types("manifest", manifest, _TOP_KEYS, path)
    if manifest["format"] != MANIFEST_FORMAT:
        raise DatasetError(
            f"{path}: format is {manifest['format']!r}, expected {MANIFEST_FORMAT!r}"
        )
    if manifest["version"] != MANIFEST_VERSION:
        raise DatasetError(
            f"{path}: manifest version {manifest['version']} is not the supported "
            f"{MANIFEST_VERSION}"
        )
    seen_files: set[str] = set()
    for index, entry in enumerate(manifest["episodes"]):
        where = f"episodes[{index}]"
        if not isinstance(entry, dict):
            raise DatasetError(f"{path}: {where} must be an object, got {entry!r}")
        _check_types(where, entry, _ENTRY_KEYS, path)
        if entry["split"] not in SPLITS:
            raise DatasetError(
                f"{path}: {where}.split is {entry['split']!r}, expected one of {list(SPLITS)}"
            )
        name = entry["file"]
        if Path(name).name != name or name.startswith("."):
            raise DatasetError(
                f"{path}: {where}.file {name!r} must be a plain file name in the store"
            )
        if name in seen_files:
            raise DatasetError(f"{path}: {where}.file {name!r} is listed twice")
        seen_files.add(name)
        if entry["length"] < 1:
            raise DatasetError(f"{path}: {where}.length must be positive, got {entry['length']}")
    return manifest


def read_manifest(store_dir: Path) -> dict[str, Any]:
    """Load and validate ``<store_dir>/manifest.json``; DatasetError names the file and key."""
    path = Path(store_dir) / MANIFEST_NAME
    if not path.is_file():
        raise DatasetError(
            f"{path}: manifest not found; collect the dataset first (python -m pact.collect)"
        )
    manifest = load_json(path, "manifest", invalid=DatasetError)
    return validate_manifest(manifest, path)
