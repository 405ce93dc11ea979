"""Small helpers shared by every stage: seeding, config hashes, atomic writes, provenance."""

from __future__ import annotations

import hashlib
import json
import os
import random
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf


def seed_everything(seed: int) -> None:
    """Seed Python, NumPy and (if installed) torch. The simulator is seeded per trial."""
    random.seed(seed)
    np.random.seed(seed % 2**32)
    try:
        import torch
    except ImportError:  # pragma: no cover - torch is a hard dependency, but sim-only use is fine
        return
    torch.manual_seed(seed)


def to_container(cfg: DictConfig | dict | None) -> Any:
    """Resolved plain-Python copy of a config (sim/ and pact/control never see OmegaConf)."""
    if cfg is None:
        return None
    if isinstance(cfg, DictConfig):
        return OmegaConf.to_container(cfg, resolve=True)
    return cfg


def config_hash(*parts: Any) -> str:
    """Stable short hash of config sections: a stage's output is reused only if it matches."""
    payload = json.dumps([to_container(p) for p in parts], sort_keys=True, default=str)
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


def atomic_write_text(path: Path, text: str) -> None:
    """Write to a temporary sibling, then rename: readers never see a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


def atomic_write_json(path: Path, data: Any) -> None:
    atomic_write_text(path, json.dumps(data, indent=2, sort_keys=False, default=_json_default))


def _json_default(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def load_json(path: Path, what: str, invalid: type[Exception] = ValueError,
              missing: type[Exception] = FileNotFoundError) -> Any:
    """The JSON in ``path``. A missing file raises ``missing`` ("<path>: <what> not found", what
    being "policy config", "manifest", ...), unreadable JSON ``invalid`` ("<path>: not valid
    JSON (...)")."""
    path = Path(path)
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise missing(f"{path}: {what} not found") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise invalid(f"{path}: not valid JSON ({err})") from None


def read_json(path: Path, what: str = "file") -> Any:
    """:func:`load_json` for the stages: both faults are a PactError (one line, exit 1)."""
    from pact.common.errors import PactError

    return load_json(path, what, invalid=PactError, missing=PactError)


def git_commit() -> str:
    """The checkout's commit (with '+dirty' when the tree has changes), or 'unknown'."""
    root = Path(__file__).resolve().parents[2]
    try:
        sha = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root, capture_output=True, text=True, check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return sha + ("+dirty" if dirty else "")


def output_dir(cfg: DictConfig) -> Path:
    """``paths.output_dir`` as an absolute path (relative paths are from the launch directory)."""
    return Path(str(cfg.paths.output_dir)).expanduser().resolve()
