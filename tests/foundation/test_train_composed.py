"""The real config tree, composed as the CLI composes it, trains for two steps and exports.

In the style of lightning-hydra-template's ``test_train_fast_dev_run``: nothing is hand-built;
``conf/config.yaml`` + ``+exp=proposed preset=smoke`` is composed through Hydra (so the typed
schema checks it), demonstrations come from the fake trial function of the data tests (no
physics: seconds, not minutes), and ``pact.training.runner.run`` is the very function ``python -m
pact.train`` runs.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir

from pact.config.cli import CONF_DIR

DATA_TESTS = Path(__file__).resolve().parents[1] / "data"


def _compose(tmp_path: Path, exp: str, extra: tuple[str, ...] = ()) -> object:
    import pact.config.registry  # noqa: F401  (registers the typed schema)

    overrides = [f"+exp={exp}", "preset=smoke", f"paths.output_dir={tmp_path}",
                 "trainer.max_steps=2", "trainer.val_check_interval=2",
                 "trainer.checkpoint_every_n_steps=2", "trainer.limit_val_batches=1",
                 "logger=none", "data.progress=false",
                 "data.num_workers=0", *extra]
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="config", overrides=overrides)


@pytest.mark.parametrize("exp", ["proposed", "factr"])
def test_composed_config_trains_two_steps_and_exports(tmp_path, monkeypatch, fake_trials_on, exp):
    monkeypatch.setenv("WANDB_MODE", "offline")
    from pact.experiment import collection as collect
    from pact.model import load_policy
    from pact.training import runner as train

    cfg = _compose(tmp_path, exp)
    assert cfg.model.kind == ("cvae" if exp == "proposed" else "deterministic")
    collect.run(cfg)
    policy_dir = train.run(cfg)
    record = json.loads((Path(policy_dir) / "train.json").read_text())
    assert record["steps"] == 2
    policy = load_policy(policy_dir)
    assert policy.is_stochastic == (exp == "proposed")
    assert train.up_to_date(cfg)  # a second run would skip: the stage's hash is recorded


def _max_weight_difference(a, b) -> float:
    theirs = b.net.state_dict()
    return max(float((v - theirs[k]).abs().max()) for k, v in a.net.state_dict().items()
               if v.is_floating_point())


def test_init_from_starts_training_from_that_policys_weights(tmp_path, monkeypatch,
                                                            fake_trials_on):
    monkeypatch.setenv("WANDB_MODE", "offline")
    from pact.common.errors import PactError
    from pact.experiment import collection as collect
    from pact.model import load_policy
    from pact.training import runner as train

    cfg = _compose(tmp_path, "proposed")
    collect.run(cfg)
    first = train.run(cfg)
    # At a learning rate of 1e-12 two AdamW steps move no weight measurably, so what the run
    # exports is what it started from: the given policy's weights, or a fresh initialisation.
    still = "trainer.lr=1e-12"
    tuned_cfg = _compose(tmp_path, "proposed", (f"trainer.init_from={first}", still,
                                                f"paths.runs_dir={tmp_path}/runs_tuned"))
    fresh_cfg = _compose(tmp_path, "proposed", (still, f"paths.runs_dir={tmp_path}/runs_fresh"))
    start = load_policy(first)
    assert _max_weight_difference(load_policy(train.run(tuned_cfg)), start) < 1e-8
    assert _max_weight_difference(load_policy(train.run(fresh_cfg)), start) > 1e-4
    # The starting weights are part of what the run's hash says decides its result.
    digest = train._dataset_hash(cfg)
    assert train.train_hash(tuned_cfg, digest) != train.train_hash(fresh_cfg, digest)

    missing = _compose(tmp_path, "proposed", (f"trainer.init_from={tmp_path}/nowhere",))
    with pytest.raises(PactError, match=r"trainer.init_from=.*nowhere: no exported policy"):
        train.run(missing)
    other = _compose(tmp_path, "proposed", (f"trainer.init_from={first}",
                                            "model.n_decoder_layers=2",
                                            f"paths.runs_dir={tmp_path}/runs_other"))
    with pytest.raises(PactError, match=r"model config differs .*n_decoder_layers"):
        train.run(other)


def test_ensemble_trains_its_members_and_member_zero_is_the_factr_run(tmp_path, monkeypatch,
                                                                     fake_trials_on):
    monkeypatch.setenv("WANDB_MODE", "offline")
    from omegaconf import open_dict

    from pact.experiment import collection as collect
    from pact.model import load_policy
    from pact.model.ensemble import EnsemblePolicy
    from pact.training import runner as train

    cfg = _compose(tmp_path, "ensemble")
    with open_dict(cfg):
        cfg.ensemble.members = 2
    assert cfg.controller.num_samples == 2  # the exp ties M to N
    collect.run(cfg)
    out = train.run(cfg)
    ensemble = load_policy(out)
    assert isinstance(ensemble, EnsemblePolicy) and len(ensemble.members) == 2
    spec = json.loads((Path(out) / "config.json").read_text())["ensemble"]
    assert spec["seeds"] == [int(cfg.seed), int(cfg.seed) + 1]
    runs = Path(out).parents[1]
    assert (Path(out) / spec["members"][0]).resolve() == runs / "train_factr" / "policy"
    assert (Path(out) / spec["members"][1]).resolve() == (
        runs / "train_ensemble" / "member_1" / "policy")
    assert train.up_to_date(cfg)  # every member recorded its hash: a rerun trains nothing
