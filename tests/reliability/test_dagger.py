"""DAgger relabelling (``pact.experiment.dagger``, ``data.dagger.policy``) and store aggregation
(``data.aggregate``).

The agent is checked with stand-ins; then real harness episodes with the session's tiny policy:
the labels are the expert's targets (during the time-scripted approach they equal the expert's
own demonstration of the same seed, while the policy commands something else), a DAgger store
keeps failed rollouts with their outcome and draws fresh partners, and training reads both stores.
"""

from __future__ import annotations

import json

import fake_trials
import numpy as np
import pytest
from reliability_utils import SMOKE_STORE, compose, run_pact

from pact.common.utils import to_container
from pact.experiment.dagger import ExpertLabelledAgent, dagger_profile_key, fixed_controller

pytestmark = pytest.mark.slow
SHORT_EPISODE = "sim.episode_steps=150"  # 5 s: the approach (3 s) and the press


class _Fixed:
    def __init__(self, target, gains=None):
        self.target, self.gains_value, self.steps = np.asarray(target, float), gains, []

    def reset(self, obs):
        self.steps = []

    def act(self, step, obs):
        self.steps.append(step)
        return self.target + step

    def gains(self, tick):
        return self.gains_value

    def signal(self):
        return 0.25, 0.5

    def summary(self):
        return {"details": {"committed_direction": "left"}, "events": {"inference": 3}}


def test_expert_labelled_agent_runs_the_driver_and_keeps_the_experts_targets():
    driver = _Fixed(np.zeros(7), gains=("K", "D"))
    expert = _Fixed(np.ones(7))
    agent = ExpertLabelledAgent(driver, expert)
    agent.reset({})
    executed = [agent.act(step, {}) for step in range(3)]
    np.testing.assert_allclose(executed, [np.zeros(7) + s for s in range(3)])
    np.testing.assert_allclose(agent.labels(), [np.ones(7) + s for s in range(3)])
    assert expert.steps == driver.steps == [0, 1, 2]
    assert agent.gains(0) == ("K", "D") and agent.signal() == (0.25, 0.5)
    assert agent.summary()["details"]["expert_committed_direction"] == "left"
    expert.target = np.full(7, np.nan)
    with pytest.raises(ValueError, match="expert label at step 3"):
        agent.act(3, {})


def test_fixed_controller_keeps_the_runtime_settings_and_fixes_the_gains():
    cfg = compose(["preset=smoke"])
    base = to_container(cfg.controller)  # adaptive
    from pact.control.profiles import PROFILES

    k_high, d_high = PROFILES["high"]
    mapping = fixed_controller(base, {"name": "high", "K": k_high, "D": d_high})
    assert mapping["kind"] == "fixed" and mapping["gains"]["k"] == list(k_high)
    assert "low" not in mapping and "alpha0" not in mapping
    for key in ("num_samples", "execute", "gamma", "inference_every", "ensemble", "safety"):
        assert mapping[key] == base[key]
    from pact.control.stiffness import FixedGains, gain_controller_from_config

    gains = gain_controller_from_config(mapping)
    assert isinstance(gains, FixedGains)
    np.testing.assert_allclose(gains.tick()[0], k_high)


def test_relabelled_trial_labels_with_the_experts_targets(tiny_policy_dir):
    from pact.experiment.dagger import run_relabelled_trial
    from pact.experiment.trials import run_scripted_trial

    cfg = compose(["preset=smoke", SHORT_EPISODE])
    sim_cfg, human_cfg = to_container(cfg.sim), to_container(cfg.human)
    dagger = {"policy": str(tiny_policy_dir), "controller": to_container(cfg.controller),
              "delay_by_latency": False, "inference_latency_s": None, "follow_measured": True}
    record, meta = run_relabelled_trial(sim_cfg, human_cfg, "right", "low", 123, dagger=dagger)
    demo, demo_meta = run_scripted_trial(sim_cfg, human_cfg, "right", "low", 123)
    labels, executed = record["joint_target"], record["executed_target"]
    assert labels.shape == executed.shape == (meta["length"], 7)
    assert meta["driven_by"] == str(tiny_policy_dir) and meta["labelled_by"] == "expert"
    assert meta["success"] is False and meta["failure_reason"]  # a random policy does no task
    # ... and never lets the expert read the partner, so the collector would re-run the trial
    assert meta["labels_valid"] is False and meta["rejected_because"] == "expert_read_None"
    # The approach is a function of time alone: the expert's labels there are its own targets.
    approach = int(2.0 * cfg.sim.obs_hz)
    np.testing.assert_allclose(labels[:approach], demo["joint_target"][:approach], atol=1e-6)
    assert np.abs(executed[:approach] - labels[:approach]).max() > 1e-3  # the policy drove
    # ... while the robot went where the policy sent it, not where the expert did.
    moved = record["joint_position"][approach] - demo["joint_position"][approach]
    assert np.abs(moved).max() > 1e-3


def test_dagger_store_keeps_every_rollout_with_fresh_partners_and_trains_with_the_expert_store(
        smoke_store, tiny_policy_dir, tmp_path):
    name = "smoke_dagger"
    common = [*SMOKE_STORE, SHORT_EPISODE, f"paths.output_dir={smoke_store}"]
    fake = fake_trials.environment({}, dagger="dagger_fakes.relabelled_trial_valid_on_even_seeds")
    result = run_pact("collect", *common, f"data.name={name}", "data.stiffness_profiles=[low]",
                      f"data.dagger.policy={tiny_policy_dir}", env=fake)
    assert result.returncode == 0, result.stderr[-3000:]
    store = smoke_store / "data" / name
    manifest = json.loads((store / "manifest.json").read_text())
    expert_manifest = json.loads((smoke_store / "data" / "smoke" / "manifest.json").read_text())
    assert manifest["config_hash"] != expert_manifest["config_hash"]
    episodes = manifest["episodes"]
    # Failed rollouts are kept with their outcome; attempts without valid labels are re-run.
    assert len(episodes) == 2 and not any(e["success"] for e in episodes)
    assert all(e["seed"] % 2 == 0 for e in episodes)
    expert_seeds = {e["seed"] for e in expert_manifest["episodes"]}
    assert not expert_seeds & {e["seed"] for e in episodes}

    from pact.experiment.collection_plan import trial_seed

    first = next(e for e in episodes if e["trial_index"] == 0)
    seeds = [trial_seed(0, dagger_profile_key("low", 1), "right", 0, a) for a in range(6)]
    rejected = seeds[:next(i for i, seed in enumerate(seeds) if seed % 2 == 0)]
    assert first["seed"] == seeds[len(rejected)]
    assert [f["seed"] for f in first["failures"]] == rejected
    assert all(f["reason"] == "expert_read_None" for f in first["failures"])
    from pact.data.episode_file import EpisodeReader

    with EpisodeReader(store / first["file"], "dagger episode") as reader:
        assert "executed_target" in reader.meta["arrays"]
        assert not np.allclose(reader.array("joint_target"), reader.array("executed_target"))

    # Training reads both stores: the hash names both, the split holds both stores' episodes.
    from pact.data.datamodule import EpisodeDataModule
    from pact.training.runner import _dataset_hash

    cfg = compose([*common, f"data.aggregate=[{name}]"])
    module = EpisodeDataModule(cfg)
    module.setup("fit")
    alone = EpisodeDataModule(compose(common))
    alone.setup("fit")
    assert len(module.train_set.entries) == len(alone.train_set.entries) + 1
    assert len(module.train_set) == len(alone.train_set) + sum(
        e["length"] for e in episodes if e["split"] == "train")
    assert _dataset_hash(cfg) == f"{expert_manifest['config_hash']}+{manifest['config_hash']}"
    module.train_set[len(module.train_set) - 1]  # a DAgger sample loads
    result = run_pact("train", *common, f"data.aggregate=[{name}]", "trainer.max_steps=2",
                      "trainer.val_check_interval=2")
    assert result.returncode == 0, result.stderr[-3000:]

    result = run_pact("train", *common, "data.aggregate=[missing_store]", "trainer.max_steps=2")
    assert result.returncode != 0 and "missing_store/manifest.json" in result.stderr



def test_each_rounds_driver_is_the_policy_the_previous_round_trained(tmp_path):
    """The pipeline's collect_dagger<r> overrides (``data.dagger.policy=auto`` with round r-1's
    runs folder) name the very directory train_dagger<r-1> (or train_proposed) exports to."""
    from pact.common.layout import policy_dir
    from pact.experiment.dagger import driving_policy_dir
    from pact.experiment.pipeline import plan

    base = ["preset=small", f"paths.output_dir={tmp_path}", "pipeline.dagger_rounds=2"]
    steps = {s.name: list(s.overrides)
             for s in plan(base, ["train_proposed", "collect_dagger", "train_dagger"])}
    drivers = [driving_policy_dir(compose([*base, *steps[f"collect_dagger{r}"]])) for r in (1, 2)]
    assert drivers[0] == tmp_path / "runs" / "small" / "train_proposed" / "policy"
    assert drivers[1] == tmp_path / "runs_dagger1" / "small" / "train_proposed" / "policy"
    for trained, driver in (("train_proposed", drivers[0]), ("train_dagger1", drivers[1])):
        assert policy_dir(compose([*base, *steps[trained], "+exp=proposed"])) == driver
    assert driving_policy_dir(compose(["preset=small"])) is None  # the expert's store


def test_a_reading_stage_finds_the_policy_the_pipeline_ends_with(tmp_path):
    # policy=null after a pipeline with DAgger rounds: the last round's policy, once exported;
    # the default runs folder otherwise, and always when writing or when paths.runs_dir is
    # another folder.
    from pact.common.layout import CONFIG_NAME, resolve_policy_path

    base = [f"paths.output_dir={tmp_path}", "+exp=proposed", "preset=small"]
    cfg = compose(base)
    assert int(cfg.pipeline.dagger_rounds) == 1
    round0 = tmp_path / "runs" / "small" / "train_proposed" / "policy"
    assert resolve_policy_path(cfg) == round0.resolve()  # no round exported yet
    final = tmp_path / "runs_dagger1" / "small" / "train_proposed" / "policy"
    final.mkdir(parents=True)
    (final / CONFIG_NAME).write_text("{}")
    assert resolve_policy_path(cfg) == final.resolve()
    assert resolve_policy_path(cfg, reading=False) == round0.resolve()
    assert resolve_policy_path(cfg, "deterministic") == (
        tmp_path / "runs" / "small" / "train_factr" / "policy").resolve()
    assert resolve_policy_path(compose([*base, f"paths.runs_dir={tmp_path}/other"])) == (
        tmp_path / "other" / "small" / "train_proposed" / "policy").resolve()
    assert resolve_policy_path(compose([*base, "pipeline.dagger_rounds=0"])) == round0.resolve()
