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
    with every key, fresh copies: v1 is conf/sim/default.yaml + conf/human/v1.yaml, v2 (v3) is
    conf/sim/v2.yaml + conf/human/v2.yaml (v3.yaml, over v2's), v4 conf/sim/v4.yaml (over v3's) +
    conf/human/v3.yaml."""
    if harness not in _CACHE:
        sim_name = {"v1": "default"}.get(harness, harness)
        human_name = {"v4": "v3"}.get(harness, harness)  # harness v4 keeps partner v3
        sim, human = group_file("sim", sim_name), group_file("human", human_name)
        _CACHE[harness] = (dataclasses.asdict(as_sim_config(sim)),
                           dataclasses.asdict(as_human_config(human)))
    return copy.deepcopy(_CACHE[harness][0]), copy.deepcopy(_CACHE[harness][1])


def group_file(group: str, name: str) -> dict:
    """conf/<group>/<name>.yaml with the options its defaults list names merged under it (the
    files' own `defaults: [<option>, _self_]`, as Hydra composes them)."""
    data = yaml.safe_load((ROOT / "conf" / group / f"{name}.yaml").read_text()) or {}
    merged: dict = {}
    for entry in data.pop("defaults", []):
        if entry != "_self_":
            merged = _merge(merged, group_file(group, entry))
    return _merge(merged, data)


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for key, value in over.items():
        out[key] = (_merge(out[key], value) if isinstance(value, dict)
                    and isinstance(out.get(key), dict) else copy.deepcopy(value))
    return out
