"""conf/controller/*.yaml with the typed schemas of pact.control.config: Table I comes from
pact.control.profiles, configs compose with Hydra and build the right controller and loop;
pact.control imports no torch/pybullet/hydra."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from pact.control.config import (
    AdaptiveControllerConfig,
    ControllerConfig,
    FixedControllerConfig,
    profile_config,
)
from pact.control.profiles import PROFILES, TABLE_I
from pact.control.runtime import RuntimeConfig
from pact.control.runtime_config import LatencyModel
from pact.control.stiffness import AdaptiveStiffness, FixedGains, gain_controller_from_config

REPO = Path(__file__).resolve().parents[2]
CONTROLLER_DIR = REPO / "conf" / "controller"


@pytest.mark.parametrize("name", ["low", "medium", "high"])
def test_profile_nodes_are_table_one(name):
    profile = profile_config(name)
    k, d = PROFILES[name]
    assert profile.name == name
    assert tuple(profile.k) == TABLE_I[name]["K"] and tuple(profile.d) == TABLE_I[name]["D"]
    np.testing.assert_array_equal(np.array(profile.k, dtype=float), k)
    np.testing.assert_array_equal(np.array(profile.d, dtype=float), d)


def test_schema_defaults_are_the_paper_controllers():
    adaptive, fixed = AdaptiveControllerConfig(), FixedControllerConfig()
    assert (adaptive.low, adaptive.high) == (profile_config("low"), profile_config("high"))
    assert (fixed.gains, fixed.fail_safe) == (profile_config("medium"), profile_config("low"))
    with pytest.raises(ValueError, match=r"controller.gamma=2.0"):
        AdaptiveControllerConfig(gamma=2.0)
    with pytest.raises(ValueError, match=r"controller.low.k\[0\]=300: above controller.high"):
        AdaptiveControllerConfig(low=profile_config("high"), high=profile_config("low"))


def test_table_one_profiles_are_ordered_and_read_only():
    (k_low, d_low), (k_med, d_med), (k_high, d_high) = (PROFILES[n] for n in
                                                         ("low", "medium", "high"))
    assert np.all(k_low <= k_med) and np.all(k_med <= k_high)
    assert np.all(d_low <= d_med) and np.all(d_med <= d_high)
    with pytest.raises(ValueError):
        k_low[0] = 1.0


def _compose(tmp_path: Path, controller: str, overrides: list[str] | None = None) -> dict:
    """Compose ``controller=<name>`` under a minimal root, as conf/config.yaml selects it."""
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    import pact.config.registry  # noqa: F401  (the schemas and Table I's profiles, in the ConfigStore)

    shutil.copytree(CONTROLLER_DIR, tmp_path / "controller")
    (tmp_path / "config.yaml").write_text("defaults:\n  - controller: adaptive\n  - _self_\n")
    with initialize_config_dir(config_dir=str(tmp_path), version_base=None):
        cfg = compose("config", overrides=[f"controller={controller}", *(overrides or [])])
    return OmegaConf.to_container(cfg.controller, resolve=True)


def test_adaptive_yaml_builds_the_paper_controller(tmp_path):
    cfg = _compose(tmp_path, "adaptive")
    assert cfg["name"] == "adaptive" and cfg["kind"] == "adaptive"
    controller = gain_controller_from_config(cfg)
    assert isinstance(controller, AdaptiveStiffness)
    np.testing.assert_array_equal(controller.k_low, PROFILES["low"][0])
    np.testing.assert_array_equal(controller.d_high, PROFILES["high"][1])
    assert (controller.signal.sigma_min, controller.signal.sigma_max) == (0.061, 0.216)
    assert controller.signal.gamma == 0.1 and controller.dalpha_max == 0.005
    assert controller.alpha0 == 1.0 and controller.signal.eps == 1e-8
    calibrated = gain_controller_from_config(cfg, sigma_min=0.05, sigma_max=0.3)
    assert (calibrated.signal.sigma_min, calibrated.signal.sigma_max) == (0.05, 0.3)
    loop = RuntimeConfig.from_mapping(cfg, delay_by_latency=True)
    # the runtime reads the controller's own typed config: the paper's, FR3's torque limits
    assert loop == RuntimeConfig(ControllerConfig(), LatencyModel(delay_by_latency=True))
    assert loop.controller.safety.external_torque_limit == [87.0] * 4 + [12.0] * 3


@pytest.mark.parametrize("name", ["low", "medium", "high"])
def test_fixed_yaml_builds_fixed_gains_with_low_fail_safe(tmp_path, name):
    cfg = _compose(tmp_path, f"fixed_{name}")
    assert cfg["name"] == f"fixed_{name}" and cfg["kind"] == "fixed"
    controller = gain_controller_from_config(cfg)
    assert isinstance(controller, FixedGains)
    K, D = controller.tick()
    np.testing.assert_array_equal(K, PROFILES[name][0])
    np.testing.assert_array_equal(D, PROFILES[name][1])
    np.testing.assert_array_equal(controller.k_low, PROFILES["low"][0])
    assert RuntimeConfig.from_mapping(cfg).controller.inference_every == 4


def test_sweep_overrides_reach_the_controller(tmp_path):
    cfg = _compose(tmp_path, "adaptive", ["controller.num_samples=5", "controller.gamma=0.3"])
    assert RuntimeConfig.from_mapping(cfg).controller.num_samples == 5
    assert gain_controller_from_config(cfg).signal.gamma == 0.3


@pytest.mark.parametrize(
    ("mutate", "match"),
    [
        (lambda c: c.pop("kind"), "controller.kind=None"),
        (lambda c: c.update(kind="magic"), "controller.kind='magic'"),
        (lambda c: c["low"].pop("k"), "controller.low.k: missing"),
        (lambda c: c["high"].update(k=[1, 2, 3]), r"controller.high.k: expected 7"),
        (lambda c: c.update(gamma="fast"), "controller.gamma='fast'"),
        (lambda c: c.pop("dalpha_max"), "controller.dalpha_max: missing"),
        (lambda c: c.update(sigma_max=0.01), "sigma_max=0.01 must be greater"),
    ],
)
def test_bad_controller_config_names_the_key(tmp_path, mutate, match):
    cfg = _compose(tmp_path, "adaptive")
    mutate(cfg)
    with pytest.raises(ValueError, match=match):
        gain_controller_from_config(cfg)


def test_bad_loop_config_names_the_key(tmp_path):
    cfg = _compose(tmp_path, "adaptive")
    del cfg["ensemble"]["decay"]
    with pytest.raises(ValueError, match="controller.ensemble.decay: missing"):
        RuntimeConfig.from_mapping(cfg)
    cfg = _compose(tmp_path / "again", "adaptive", ["controller.inference_every=0"])
    with pytest.raises(ValueError, match="inference_every=0"):
        RuntimeConfig.from_mapping(cfg)
    cfg = _compose(tmp_path / "mode", "adaptive")
    assert cfg["execute"] == "sample" and not RuntimeConfig.from_mapping(cfg).execute_prior_mean
    cfg["execute"] = "median"
    with pytest.raises(ValueError, match="execute='median'"):
        RuntimeConfig.from_mapping(cfg)
    with pytest.raises(ValueError, match="controller.execute='median'"):
        AdaptiveControllerConfig(execute="median")
    cfg = _compose(tmp_path / "mean", "adaptive", ["controller.execute=prior_mean"])
    assert RuntimeConfig.from_mapping(cfg).execute_prior_mean
