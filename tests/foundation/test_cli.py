"""The config tree and the entry points: composition, bad overrides, stage exit codes."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from runtimes import on_reference_runtime

ROOT = Path(__file__).resolve().parents[2]
VERBS = ["collect", "train", "calibrate", "eval", "report", "pipeline", "bench"]


def run_pact(verb: str, *overrides: str, tmp_path: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "WANDB_MODE": "offline", "HYDRA_FULL_ERROR": "0"}
    return subprocess.run(
        [sys.executable, "-m", f"pact.{verb}", *on_reference_runtime(overrides),
         f"paths.output_dir={tmp_path}"],
        cwd=ROOT, capture_output=True, text=True, env=env, timeout=120,
    )


def compose(*overrides: str):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    import pact.config.registry  # noqa: F401  registers the schema

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides))


@pytest.mark.parametrize("preset", ["smoke", "small", "paper"])
@pytest.mark.parametrize("exp", ["proposed", "ablation", "factr", "expert"])
def test_every_preset_and_exp_compose(preset: str, exp: str) -> None:
    cfg = compose(f"preset={preset}", f"+exp={exp}")
    assert cfg.preset_name == preset
    assert cfg.exp_name == exp


def test_exp_picks_model_and_controller() -> None:
    assert compose("+exp=proposed").controller.kind == "adaptive"
    assert compose("+exp=proposed").model.kind == "cvae"
    assert compose("+exp=ablation").controller.name == "fixed_medium"
    assert compose("+exp=ablation").model.kind == "cvae"
    factr = compose("+exp=factr")
    assert factr.model.kind == "deterministic"
    assert factr.controller.name == "fixed_medium"
    # A command-line group choice wins over the experiment's.
    assert compose("+exp=expert", "controller=fixed_low").controller.name == "fixed_low"


def test_print_composed_config(tmp_path: Path) -> None:
    out = run_pact("train", "--cfg", "job", "+exp=proposed", "preset=small", tmp_path=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "exp_name: proposed" in out.stdout
    assert "preset_name: small" in out.stdout


@pytest.mark.parametrize(
    ("override", "named"),
    [
        ("+exp=nonexistent", "exp"),
        ("preset=nonexistent", "preset"),
        ("no_such_key=1", "no_such_key"),
        ("seed=abc", "seed"),
        ("eval.trials_per_direction=many", "trials_per_direction"),
    ],
)
def test_bad_override_fails_naming_the_key(override: str, named: str, tmp_path: Path) -> None:
    out = run_pact("train", override, tmp_path=tmp_path)
    assert out.returncode != 0
    assert named in out.stderr
    assert not (tmp_path / "runs").exists()  # it never started a run


def test_output_dir_relocates_hydra_outputs(tmp_path: Path) -> None:
    cfg = compose(f"paths.output_dir={tmp_path}")
    assert cfg.paths.data_dir == f"{tmp_path}/data"
    assert cfg.paths.report_dir == f"{tmp_path}/report"
