"""The typed sim / human configs (sim/config.py): the defaults are the former YAML values, the
loader names the full dotted key of a bad key, type or value, and sim/ needs neither pact nor
Hydra."""

from __future__ import annotations

import copy
import dataclasses
import json
import pickle
from pathlib import Path

import numpy as np
import pytest
import yaml
from sim_test_utils import ROOT

from sim.config import (
    ConfigError,
    HandConfig,
    HumanConfig,
    SimConfig,
    TaskConfig,
    as_human_config,
    as_sim_config,
    from_mapping,
)

FIXTURES = Path(__file__).resolve().parent / "fixtures"


def frozen(name: str) -> dict:
    """A conf file as it was before the dataclasses held the defaults."""
    return yaml.safe_load((FIXTURES / f"{name}_before_typed_config.yaml").read_text())


def exact(value) -> str:
    """JSON with types kept (500 and 500.0 differ): the form config hashes are taken of."""
    return json.dumps(value, sort_keys=True)


# Partner v2's keys (issue 14), each at the value that switches its behaviour off: v1 as before.
V2_HUMAN_KEYS_OFF = {
    "hand": {"intended_path": "box", "stall_slack": 0.003, "escalation_limits": "none",
             "cocontraction_threshold": 0.03, "cocontraction_delay_s": 0.2,
             "cocontraction_rise_s": 0.15, "cocontraction_relax_s": 0.5,
             # partner v3's (issue 29): hold_tolerance acts only with escalation_limits
             # hold_target; no grip latency
             "hold_tolerance": 0.03, "grip_latency_s": 0.0},
    "transport_distance": {"backward": [0.24, 0.30]},
    "distributions_v2": {"lead_ramp_s": [0.0, 0.0], "cocontraction_gain": [1.0, 1.0]},
}


def frozen_human_v1() -> dict:
    """conf/human/v1.yaml as it was, with v2's keys at their off values."""
    former = frozen("human_v1")
    for section, values in V2_HUMAN_KEYS_OFF.items():
        former.setdefault(section, {}).update(copy.deepcopy(values))
    return former


def former_human(name: str) -> dict:
    """conf/human/<name>.yaml composed as before: v1 with the file's values over it."""
    merged = frozen_human_v1()
    if name != "v1":
        overlay = frozen(f"human_{name}")
        overlay.pop("defaults")
        merged["name"] = overlay.pop("name")
        merged["distributions"].update(overlay.pop("distributions"))
        assert not overlay, overlay
    return merged


# ------------------------------------------------------------------ defaults = the former YAML


# Keys added since, each at the value that switches its behaviour off (v1 unchanged); harness v2
# switches them on in conf/sim/v2.yaml (FR3-like sensing, issue 14).
ADDED_SIM_KEYS_OFF = {
    "robot": {"tau_ext_noise_std": [0.0] * 7, "tau_ext_model_error_std": [0.0] * 7,
              "tau_ext_model_error_length_rad": 1.0, "tau_ext_bias_std": [0.0] * 7,
              "tau_ext_bias_time_constant_s": 300.0, "cartesian_reflex_thresholds": None,
              "command_guard": False},  # harness v4's command guard (issue 43), off
    "camera": {"noise_std": 0.0},
    "task": {"attribute_drops": False,
             # harness v3's rules (issue 29), off: v1 / v2 scoring, early stop, fixed length
             "scoring": "first_reach", "unintended_motion": "early_stop", "trial_end": "fixed",
             "hold_window_s": 3.0,
             # harness v4's after-reach rule's thresholds (issue 41; read only under after_reach)
             "unintended_motion_m": 0.03, "unintended_motion_sensitivity_m": [0.05, 0.10]},
    "expert": {"force_sensor": "tau_ext"},
}


def former_sim() -> dict:
    """conf/sim/default.yaml as it was, less the one key that went: the env's default gains (the
    agent's gain controller gives K, D every tick now; the simulator holds no gains of its own),
    plus the keys added since at their off values."""
    former = frozen("sim_default")
    assert former.pop("gains") == "high"
    for section, keys in ADDED_SIM_KEYS_OFF.items():
        former[section].update(keys)
    return former


def test_defaults_are_exactly_the_former_yaml_values():
    assert exact(dataclasses.asdict(SimConfig())) == exact(former_sim())
    assert exact(dataclasses.asdict(HumanConfig())) == exact(frozen_human_v1())


@pytest.mark.parametrize("name", ["v1", "gentle", "firm"])
def test_conf_files_over_the_defaults_give_the_former_values(name: str):
    sim = yaml.safe_load((ROOT / "conf" / "sim" / "default.yaml").read_text()) or {}
    assert exact(dataclasses.asdict(as_sim_config(sim))) == exact(former_sim())
    human = yaml.safe_load((ROOT / "conf" / "human" / f"{name}.yaml").read_text()) or {}
    human.pop("defaults", None)
    assert exact(dataclasses.asdict(as_human_config(human))) == exact(former_human(name))


@pytest.mark.parametrize("name", ["v1", "gentle", "firm"])
def test_hydra_composes_the_typed_sections_to_the_former_values(name: str):
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    import pact.config.registry  # noqa: F401  (registers the schema)

    with initialize_config_dir(str(ROOT / "conf"), version_base="1.3"):
        overrides = ["preset=paper", "harness=v1", f"human={name}"]  # paper: 640x480
        cfg = compose("config", overrides=overrides)
    assert exact(OmegaConf.to_container(cfg.sim, resolve=True)) == exact(former_sim())
    assert exact(OmegaConf.to_container(cfg.human, resolve=True)) == exact(former_human(name))
    # and sim/ reads the composed DictConfig directly
    assert as_sim_config(cfg.sim) == SimConfig() and as_human_config(cfg.human).name == name


# ------------------------------------------------------------------ the loader


def error_of(load, mapping) -> str:
    with pytest.raises(ConfigError) as caught:
        load(mapping)
    return str(caught.value)


def test_an_unknown_key_is_named_with_its_full_path():
    message = error_of(as_sim_config, {"camera": {"widht": 64}})
    assert message.startswith("sim.camera.widht: unknown key"), message
    assert error_of(as_sim_config, {"expert": {"max_travel": {"up": 0.1}}}).startswith(
        "sim.expert.max_travel.up: unknown key")
    assert error_of(as_human_config, {"hand": {"mas": 1.0}}).startswith("human.hand.mas: unknown")
    assert error_of(as_sim_config, {"colour": "red"}).startswith("sim.colour: unknown key")


def test_a_bad_type_is_named_with_its_full_path():
    assert error_of(as_sim_config, {"camera": {"width": "wide"}}) == (
        "sim.camera.width='wide': must be an integer")
    assert error_of(as_sim_config, {"task": {"lift_height": "high"}}) == (
        "sim.task.lift_height='high': must be a number")
    assert error_of(as_sim_config, {"box": {"size": [0.1, "a", 0.15]}}).startswith(
        "sim.box.size=")
    assert error_of(as_sim_config, {"box": 3}).startswith("sim.box=3: must be a mapping")
    assert error_of(as_sim_config, {"control_hz": True}) == (
        "sim.control_hz=True: must be an integer")
    assert error_of(as_human_config, {"name": 2}) == "human.name=2: must be a string"


def test_a_bad_value_is_named_with_its_full_path():
    assert error_of(as_sim_config, {"task": {"lift_height": -1}}) == (
        "sim.task.lift_height=-1: must be > 0")
    assert error_of(as_sim_config, {"task": {"schedule": {"lift_end_s": 0}}}) == (
        "sim.task.schedule.lift_end_s=0: must be > 0")
    assert "squeeze_start_s < lift_start_s < lift_end_s" in error_of(
        as_sim_config, {"task": {"schedule": {"lift_start_s": 6.0}}})
    assert error_of(as_sim_config, {"robot": {"home_q": [0.0, 0.0]}}) == (
        "sim.robot.home_q=[0, 0]: must be 7 numbers")
    assert error_of(as_sim_config, {"robot": {"estimator_cutoff_hz": 400.0}}).startswith(
        "sim.robot.estimator_cutoff_hz=400: must be below control_hz / 2")
    assert error_of(as_sim_config, {"camera": {"height": 4}}) == "sim.camera.height=4: must be >= 8"
    assert error_of(as_sim_config, {"camera": {"renderer": "gl"}}).startswith(
        "sim.camera.renderer='gl': expected one of")
    assert error_of(as_sim_config, {"desk": {"x_near": float("nan")}}) == (
        "sim.desk.x_near=nan: must be a finite number")
    assert error_of(as_human_config, {"distributions": {"squeeze": [14.0, 8.0]}}) == (
        "human.distributions.squeeze=[14, 8]: must be [low, high] with low <= high")
    assert error_of(as_human_config, {"hand": {"mass": 0.0}}) == "human.hand.mass=0: must be > 0"
    assert error_of(lambda m: from_mapping(HandConfig, m, "human.hand"), {"size": [1.0]}) == (
        "human.hand.size=[1]: must be 3 numbers")


def test_a_dataclass_built_in_python_is_checked_too():
    with pytest.raises(ConfigError, match=r"^TaskConfig\.lift_height=-1: must be > 0$"):
        TaskConfig(lift_height=-1)
    with pytest.raises(ConfigError, match=r"^SimConfig\.task\.drop_fraction=0: must be > 0$"):
        SimConfig(task={"drop_fraction": 0})  # a nested mapping is loaded and checked


def test_mappings_fill_in_defaults_and_dataclasses_pass_through():
    cfg = SimConfig()
    assert as_sim_config(cfg) is cfg
    assert as_sim_config({}) == cfg
    partial = as_sim_config({"camera": {"width": 64}, "desk_height": 1})
    assert partial.camera.width == 64 and partial.camera.height == 480
    assert partial.desk_height == 1.0 and type(partial.desk_height) is float  # int -> float
    assert partial.box == cfg.box
    assert type(as_sim_config({"control_hz": 1000.0}).control_hz) is int
    with pytest.raises(ConfigError, match="sim.gains"):
        as_sim_config({"gains": "high"})  # gone: gains come from the agent, never the sim
    assert as_sim_config({"box": {"size": np.array([0.1, 0.2, 0.3])}}).box.size == [0.1, 0.2, 0.3]
    human = as_human_config({"distributions": {"squeeze": (5, 6)}})
    assert human.distributions.squeeze == [5.0, 6.0]
    assert human.distributions.squeeze_max == HumanConfig().distributions.squeeze_max


def test_config_errors_survive_pickling():  # eval / collect workers send them to the parent
    error = pickle.loads(pickle.dumps(ConfigError("sim.task.lift_height", "=-1: must be > 0")))
    assert isinstance(error, ValueError) and str(error) == "sim.task.lift_height=-1: must be > 0"


def test_world_reads_a_mapping_and_a_dataclass_alike():
    from sim.scene import World

    K, D = np.full(7, 200.0), np.full(7, 20.0)
    states = []
    for source in (SimConfig(), dataclasses.asdict(SimConfig())):
        world = World(copy.deepcopy(source), render=False)
        world.robot.reset(np.asarray(world.cfg.robot.home_q))
        for _ in range(20):
            world.tick(np.asarray(world.cfg.robot.home_q) + 0.05, K, D)
        states.append(np.concatenate([*world.robot.state(), world.box_state().pose]))
        world.close()
    np.testing.assert_array_equal(states[0], states[1])
