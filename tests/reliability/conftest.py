"""Session fixtures: one real smoke store (4 expert episodes) and one tiny policy, made once."""

from __future__ import annotations

from pathlib import Path

import pytest
from reliability_utils import SMOKE_STORE, compose, make_tiny_policy, run_pact


@pytest.fixture(scope="session")
def smoke_store(tmp_path_factory) -> Path:
    """An uninterrupted smoke collect; returns its output_dir (store at data/smoke)."""
    out = tmp_path_factory.mktemp("store_uninterrupted")
    result = run_pact("collect", *SMOKE_STORE, f"paths.output_dir={out}")
    assert result.returncode == 0, result.stderr[-3000:]
    return out


@pytest.fixture(scope="session")
def tiny_policy_dir(tmp_path_factory) -> Path:
    home = list(compose(["preset=smoke"]).sim.robot.home_q)
    return make_tiny_policy(tmp_path_factory.mktemp("tiny") / "policy", home)
