"""Shared helpers for the sim tests: the real conf/sim and conf/human files as plain dicts."""

from __future__ import annotations

import copy
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
_CACHE: dict[str, dict] = {}


def load_configs() -> tuple[dict, dict]:
    """(sim_cfg, human_cfg) from conf/sim/default.yaml and conf/human/v1.yaml, fresh copies."""
    if not _CACHE:
        _CACHE["sim"] = yaml.safe_load((ROOT / "conf" / "sim" / "default.yaml").read_text())
        _CACHE["human"] = yaml.safe_load((ROOT / "conf" / "human" / "v1.yaml").read_text())
    return copy.deepcopy(_CACHE["sim"]), copy.deepcopy(_CACHE["human"])
