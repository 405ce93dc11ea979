"""Shared helpers for the sim tests: the real conf/sim and conf/human files as plain dicts."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path

import yaml

from sim.config import as_human_config, as_sim_config

ROOT = Path(__file__).resolve().parents[2]
_CACHE: dict[str, dict] = {}


def load_configs(harness: str = "v1") -> tuple[dict, dict]:
    """(sim_cfg, human_cfg) of a harness over the typed defaults (sim/config.py), as plain dicts
    with every key, fresh copies: v1 is conf/sim/default.yaml + conf/human/v1.yaml, v2 is
    conf/sim/v2.yaml + conf/human/v2.yaml."""
    if harness not in _CACHE:
        sim_name = {"v1": "default", "v2": "v2"}[harness]
        sim = yaml.safe_load((ROOT / "conf" / "sim" / f"{sim_name}.yaml").read_text()) or {}
        human = yaml.safe_load((ROOT / "conf" / "human" / f"{harness}.yaml").read_text()) or {}
        _CACHE[harness] = (dataclasses.asdict(as_sim_config(sim)),
                           dataclasses.asdict(as_human_config(human)))
    return copy.deepcopy(_CACHE[harness][0]), copy.deepcopy(_CACHE[harness][1])
