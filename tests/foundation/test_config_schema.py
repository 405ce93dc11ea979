"""The typed schema (pact/config/registry.py): bad keys, types and values fail before a run, naming
the key; the dataclasses hold the defaults and document every field; Table I and the paper's numbers
have one source each."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from hydra.errors import ConfigCompositionException
from omegaconf import OmegaConf

from pact.common import paper
from pact.common.errors import PactError
from pact.control.profiles import PROFILES, TABLE_I

ROOT = Path(__file__).resolve().parents[2]
CONTROLLERS = ("adaptive", "fixed_low", "fixed_medium", "fixed_high")
PROFILE_KEYS = {"adaptive": ("low", "high"), "fixed": ("gains", "fail_safe")}


def compose(*overrides: str):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    import pact.config.registry  # noqa: F401  registers the schema

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides))


def composition_error(*overrides: str) -> str:
    with pytest.raises(ConfigCompositionException) as info:
        compose(*overrides)
    error = info.value
    return " ".join(str(e) for e in (error, error.__cause__) if e is not None)


# ------------------------------------------------------------------- bad keys, types, values


@pytest.mark.parametrize(("override", "named"), [
    ("controller.sigma_mni=0.1", "sigma_mni"),
    ("trainer.lrr=0.1", "lrr"),
    ("data.profiles.low.K=[1,2,3,4,5,6,7]", "profiles"),  # the gains are Table I's, not data's
    ("model.vit.widht=64", "widht"),
    ("calibrate.margin=0.1", "margin"),
])
def test_a_bad_key_fails_at_compose_time_naming_it(override: str, named: str) -> None:
    assert named in composition_error(override)


@pytest.mark.parametrize(("override", "named"), [
    ("trainer.lr=fast", "lr"),
    ("controller.gamma=fast", "gamma"),
    ("controller.rates.obs_hz=fast", "obs_hz"),
    ("data.trials_per_condition=many", "trials_per_condition"),
    ("bench.isolate=maybe", "isolate"),
])
def test_a_bad_type_fails_at_compose_time_naming_it(override: str, named: str) -> None:
    assert named in composition_error(override)


def test_a_key_of_the_other_controller_kind_is_a_bad_key() -> None:
    assert "alpha0" in composition_error("+exp=ablation", "controller.alpha0=0.5")
    assert "gains" in composition_error("+exp=proposed", "controller.gains.name=low")


@pytest.mark.parametrize(("override", "named"), [
    ("controller.gamma=2", "controller.gamma=2.0"),
    ("controller.sigma_max=0.01", "controller.sigma_max=0.01"),
    ("controller.dispatch_every=40", "controller.dispatch_every=40"),
    ("controller.low.k=[70,70,230,90,30,20,500]", "controller.low.k[6]=500"),
    ("controller.high.d=[40,40,50,30,20,10,x]", "controller.high.d=[40, 40, 50, 30, 20, 10, 'x']"),
    ("controller.high.k=[300,300]", "controller.high.k=[300, 300]"),
    ("controller.safety.external_torque_limit=[87,87]", "controller.safety.external_torque_limit"),
    ("controller.rates.obs_hz=0", "controller.rates.obs_hz=0"),
    ("trainer.lr=-1", "trainer.lr=-1.0"),
    ("trainer.scheduler=cyclic", "trainer.scheduler='cyclic'"),
    ("model.dropout=1.5", "model.dropout=1.5"),
    ("model.image_size=60", "model.image_size=60"),
    ("data.stiffness_profiles=[low,stiff]", "data.stiffness_profiles"),
    ("data.val_fraction=1.0", "data.val_fraction=1.0"),
    ("data.augment.blur_prob=2", "data.augment.blur_prob=2.0"),
    ("data.aggregate=[small]", "data.aggregate=['small']"),
    ("data.aggregate=[a,a]", "data.aggregate=['a', 'a']"),
    ("data.dagger.round=0", "data.dagger.round=0"),
    ("calibrate.max_margin=1.5", "calibrate.max_margin=1.5"),
    ("eval.trials_per_direction=0", "eval.trials_per_direction=0"),
    ("eval.directions=[up]", "eval.directions"),
    ("logger.kind=tensorboard", "logger.kind='tensorboard'"),
    ("bench.sections=[control,gpu_magic]", "gpu_magic"),
    ("sim.task.lift_height=-1", "sim.task.lift_height=-1"),
    ("sim.robot.home_q=[0,0]", "sim.robot.home_q"),
    ("human.distributions.squeeze=[14,8]", "human.distributions.squeeze"),
])
def test_a_bad_value_fails_before_any_stage_naming_the_key(override: str, named: str) -> None:
    from pact.config.registry import validate_config

    cfg = compose(override)  # the type is right, so Hydra composes it ...
    with pytest.raises(PactError) as info:  # ... and validate_config refuses the value
        validate_config(cfg)
    assert named in str(info.value)


EXPS = sorted(p.stem for p in (ROOT / "conf" / "exp").glob("*.yaml"))
PRESETS = sorted(p.stem for p in (ROOT / "conf" / "preset").glob("*.yaml"))


@pytest.mark.parametrize("exp", EXPS)
@pytest.mark.parametrize("preset", PRESETS)
def test_every_exp_and_preset_is_valid(exp: str, preset: str) -> None:
    from pact.config.registry import validate_config

    validate_config(compose(f"+exp={exp}", f"preset={preset}"))


def test_recipe_paper_at_small_size_changes_only_the_training_choices() -> None:
    small, paper_like = compose("preset=small"), compose("preset=small", "recipe=paper")
    assert (small.model.curriculum.schedule, small.model.joint_position_token) == ("none", True)
    assert (paper_like.model.curriculum.schedule, paper_like.model.joint_position_token) == (
        "linear", False)
    assert compose("preset=paper").model.curriculum.schedule == "linear"  # the paper's own
    for key in ("data", "trainer", "eval", "sim"):  # the sizes are the preset's either way
        assert OmegaConf.to_container(small[key]) == OmegaConf.to_container(paper_like[key]), key
    small.model.curriculum.schedule, small.model.joint_position_token = "linear", False
    assert small.model.torque_change_token and not paper_like.model.torque_change_token
    small.model.torque_change_token = False
    assert OmegaConf.to_container(small.model) == OmegaConf.to_container(paper_like.model)
    assert (small.controller.gamma, paper_like.controller.gamma) == (0.3, 0.1)  # paper: 0.1
    # Demonstrations only, as the paper trains; the paper's own preset has no round either.
    assert (small.pipeline.dagger_rounds, paper_like.pipeline.dagger_rounds) == (1, 0)
    assert (small.pipeline.first_steps, paper_like.pipeline.first_steps) == (750, None)
    assert compose("preset=paper").pipeline.dagger_rounds == 0


def test_the_paper_recipe_sets_nothing_but_its_name() -> None:
    """recipe=paper is the schema's defaults: nothing undoes anything."""
    text = (ROOT / "conf" / "recipe" / "paper.yaml").read_text()
    keys = [line for line in text.splitlines() if line and not line.startswith("#")]
    assert keys == ["recipe_name: paper"]


@pytest.mark.parametrize("preset", ["smoke", "small", "paper"])
def test_a_preset_sets_sizes_only_and_names_its_own_recipe(preset: str) -> None:
    """No preset sets a recipe's key, and each one's default recipe is the one it names."""
    import yaml

    recipe_keys = set()
    for recipe in (ROOT / "conf" / "recipe").glob("*.yaml"):
        for section, value in (yaml.safe_load(recipe.read_text()) or {}).items():
            recipe_keys |= ({f"{section}.{k}" for k in value} if isinstance(value, dict)
                            else {section})
    preset_cfg = yaml.safe_load((ROOT / "conf" / "preset" / f"{preset}.yaml").read_text())
    preset_keys = set()
    for section, value in preset_cfg.items():
        preset_keys |= ({f"{section}.{k}" for k in value} if isinstance(value, dict)
                        else {section})
    assert preset_keys & (recipe_keys - {"recipe_name"}) == set()
    composed = compose(f"preset={preset}")
    assert composed.recipe_name == composed.preset_recipe


@pytest.mark.parametrize(("overrides", "group"), [
    (("preset=small",), "small"), (("preset=small", "recipe=paper"), "small_paper"),
    (("preset=paper",), "paper"), (("preset=paper", "recipe=measured"), "paper_measured"),
    (("preset=small", "harness=v1"), "small_v1"),
])
def test_runs_of_another_recipe_never_share_the_presets_folder(overrides, group) -> None:
    from pact.common.layout import run_group

    assert run_group(compose(*overrides)) == group


@pytest.mark.parametrize(("override", "named"), [
    ("controller.sigma_mni=0.1", "sigma_mni"),
    ("trainer.lr=fast", "lr"),
    ("controller.gamma=2", "controller.gamma"),
])
def test_the_cli_refuses_them_before_a_run(override: str, named: str, tmp_path: Path) -> None:
    env = {**os.environ, "WANDB_MODE": "offline", "HYDRA_FULL_ERROR": "0"}
    out = subprocess.run(
        [sys.executable, "-m", "pact.train", override, f"paths.output_dir={tmp_path}"],
        cwd=ROOT, capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode != 0
    assert named in out.stderr
    assert not (tmp_path / "runs").exists()


# ------------------------------------------------------------- Table I and the paper, once


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_every_table_one_number_in_the_composed_config_is_pact_control_profiles(
        controller: str) -> None:
    cfg = compose(f"controller={controller}")
    section = OmegaConf.to_container(cfg.controller, resolve=True)
    expected = {"adaptive": {"low": "low", "high": "high"}}.get(
        controller, {"gains": controller.removeprefix("fixed_"), "fail_safe": "low"})
    assert tuple(PROFILE_KEYS[section["kind"]]) == tuple(expected)
    for key, name in expected.items():
        profile = section[key]
        assert profile["name"] == name
        k, d = PROFILES[name]
        np.testing.assert_array_equal(np.asarray(profile["k"], dtype=float), k)
        np.testing.assert_array_equal(np.asarray(profile["d"], dtype=float), d)
        assert (tuple(profile["k"]), tuple(profile["d"])) == (TABLE_I[name]["K"],
                                                               TABLE_I[name]["D"])


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_composed_number_lists_iterate_as_plain_numbers(controller: str) -> None:
    """Code reads these lists with list(...) / np.asarray(...) (eval's fixed gains, the torque
    limit); every element must come out as an int or float, never an OmegaConf node."""
    section = compose(f"controller={controller}").controller
    lists = [section.safety.external_torque_limit]
    lists += [section[key][sub] for key in PROFILE_KEYS[section.kind] for sub in ("k", "d")]
    for values in lists:
        assert all(type(v) in (int, float) for v in values), [type(v) for v in values]
        assert np.asarray(values, dtype=float).shape == (7,)


def test_the_collector_records_table_one_gains() -> None:
    from pact.experiment.collection import collection_config, profile_gains

    cfg = compose("preset=paper")
    assert "profiles" not in cfg.data  # no copy of Table I in the data section
    recorded = collection_config(cfg)["data"]["profiles"]
    assert list(recorded) == list(cfg.data.stiffness_profiles) == list(paper.STIFFNESS_PROFILES)
    for name in recorded:
        assert recorded[name] == profile_gains(cfg.data, name)
        assert recorded[name] == {"K": PROFILES[name][0].tolist(), "D": PROFILES[name][1].tolist()}
    with pytest.raises(PactError, match="stiff"):
        profile_gains(cfg.data, "stiff")


def test_the_composed_defaults_are_the_papers_numbers() -> None:
    cfg = compose("+exp=proposed", "preset=paper")
    c = cfg.controller
    assert (c.sigma_min, c.sigma_max) == (paper.SIGMA_MIN, paper.SIGMA_MAX) == (0.061, 0.216)
    assert (c.rates.obs_hz, c.rates.control_hz) == (paper.OBS_HZ, paper.CONTROL_HZ) == (30, 500)
    assert c.rates.obs_hz / c.inference_every == paper.INFERENCE_HZ == 7.5
    assert (c.num_samples, cfg.model.chunk_size) == (paper.NUM_SAMPLES, paper.CHUNK_SIZE)
    assert (c.gamma, c.dalpha_max, c.alpha0, c.w_start, c.w_end) == (
        paper.GAMMA, paper.DALPHA_MAX, paper.ALPHA0, paper.W_START, paper.W_END)
    assert (c.ensemble.window, c.ensemble.decay, c.ensemble.max_predictions) == (30, 0.25, 8)
    assert (cfg.trainer.lr, cfg.trainer.batch_size, cfg.trainer.max_steps) == (3e-4, 128, 20000)
    assert (cfg.calibrate.num_episodes, cfg.calibrate.min_margin, cfg.calibrate.max_margin) == (
        10, 0.10, 0.40)
    assert cfg.eval.trials_per_direction == 15 and cfg.data.trials_per_condition == 15
    assert cfg.data.val_fraction == 20 / 120


def test_table_two_matches_its_printed_averages() -> None:
    for condition, rows in paper.TABLE_II.items():
        assert tuple(rows) == paper.TABLE_II_DIRECTIONS
        successes = sum(s for s, _ in rows.values())
        trials = sum(n for _, n in rows.values())
        assert trials == 4 * paper.EVAL_TRIALS_PER_DIRECTION
        # printed to two places, 41/60 = 0.683 as 0.69
        assert abs(successes / trials - paper.TABLE_II_AVERAGE[condition]) < 0.01


def test_controller_yaml_files_only_select() -> None:
    """The numbers live in the dataclasses: a controller option names its schema, profiles,
    name, kind and the signal it listens to (choices, never a number), and nothing else."""
    for path in sorted((ROOT / "conf" / "controller").glob("*.yaml")):
        keys = set(yaml.safe_load(path.read_text()))
        assert keys <= {"defaults", "name", "kind", "signal", "alpha_map"}, \
            f"{path.name} sets {keys}"
    assert not (ROOT / "conf" / "controller" / "profile").exists()


# ----------------------------------------------------------------- every field is documented


def _schema_classes() -> list[type]:
    from pact.config.registry import ConfigSchema
    from pact.control.config import AdaptiveControllerConfig, FixedControllerConfig

    seen: list[type] = []
    todo: list[type] = [ConfigSchema, AdaptiveControllerConfig, FixedControllerConfig]
    while todo:
        cls = todo.pop()
        if cls in seen:
            continue
        seen.append(cls)
        for f in dataclasses.fields(cls):
            default = (f.default_factory() if f.default_factory is not dataclasses.MISSING
                       else f.default)
            if dataclasses.is_dataclass(default):
                todo.append(type(default))
    return seen


def test_every_schema_field_is_documented_in_its_class() -> None:
    """Each field of pact's schema classes has its line in the class docstring (the sections
    of sim/ document theirs in their own way)."""
    classes = [c for c in _schema_classes() if c.__module__.startswith("pact.")]
    undocumented = []
    for cls in classes:
        doc = "".join(c.__doc__ or "" for c in cls.__mro__ if dataclasses.is_dataclass(c))
        undocumented += [f"{cls.__name__}.{f.name}" for f in dataclasses.fields(cls)
                         if f"{f.name}:" not in doc]
    assert len(classes) >= 18
    assert undocumented == []
