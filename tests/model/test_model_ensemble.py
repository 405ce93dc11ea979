"""Ensemble disagreement (issue 17): N deterministic members behind the Policy interface."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from model_test_utils import fake_stats, tiny_config
from test_model_policy import raw_observation

from pact.control.deviation import weighted_sigma
from pact.model import PolicyNet, load_policy, save_policy
from pact.model.ensemble import EnsemblePolicy, save_ensemble


def _members(tmp_path, count=3, stats_seed=(0, 0, 0), action_dim=3):
    dirs = []
    for i in range(count):
        torch.manual_seed(i)  # members differ by their initialisation, as by their seed
        config = tiny_config("deterministic", action_dim=action_dim)
        out = save_policy(PolicyNet(config).eval(), fake_stats(config, stats_seed[i]),
                          tmp_path / f"member_{i}" / "policy")
        (out / "train.json").write_text(json.dumps({"config_hash": f"hash{i}"}))
        dirs.append(out)
    return dirs


def test_ensemble_directory_loads_and_samples_one_chunk_per_member(tmp_path):
    dirs = _members(tmp_path)
    out = save_ensemble(tmp_path / "ensemble" / "policy", dirs, [0, 1, 2])
    ensemble = load_policy(out)
    assert isinstance(ensemble, EnsemblePolicy) and ensemble.is_stochastic
    image, torque = raw_observation()
    chunks = ensemble.sample(image, torque, num_samples=3)
    assert chunks.shape == (3, ensemble.chunk_size, ensemble.config.action_dim)
    for i, d in enumerate(dirs):  # row i is member i's chunk; member 0 drives the robot
        np.testing.assert_allclose(chunks[i], load_policy(d).sample(image, torque, 1)[0],
                                   atol=1e-6)
    assert weighted_sigma(chunks) > 0  # the members disagree: a spread for sigma -> alpha
    with_mean = ensemble.sample(image, torque, num_samples=3, prior_mean_first=True)
    np.testing.assert_allclose(with_mean[0], chunks.mean(axis=0), atol=1e-6)
    record = json.loads((out / "train.json").read_text())
    assert record["member_hashes"] == ["hash0", "hash1", "hash2"]


def test_ensemble_refuses_a_wrong_sample_count_and_mixed_statistics(tmp_path):
    dirs = _members(tmp_path)
    ensemble = load_policy(save_ensemble(tmp_path / "e", dirs, [0, 1, 2]))
    with pytest.raises(ValueError, match="controller.num_samples=10, but this ensemble has 3"):
        ensemble.sample(*raw_observation(), num_samples=10)
    mixed = _members(tmp_path / "mixed", 2, stats_seed=(0, 1, 0))
    with pytest.raises(ValueError, match="member 1 was trained on other statistics"):
        load_policy(save_ensemble(tmp_path / "m", mixed, [0, 1]))


def test_ensemble_spread_drives_the_same_runtime_and_a_nan_member_fails_safe(tmp_path):
    from pact.control.config import ControllerConfig
    from pact.control.profiles import HIGH_D, HIGH_K, LOW_D, LOW_K
    from pact.control.runtime import PolicyRuntime, RuntimeConfig
    from pact.control.stiffness import AdaptiveStiffness

    members = _members(tmp_path, action_dim=7)  # joint targets, as the runtime needs
    ensemble = load_policy(save_ensemble(tmp_path / "e", members, [0, 1, 2]))
    image, torque = raw_observation()
    gains = AdaptiveStiffness(LOW_K, LOW_D, HIGH_K, HIGH_D, 0.0, 1e-6)  # any spread: compliant
    runtime = PolicyRuntime(
        lambda obs: ensemble.sample(obs.image, obs.external_torque, num_samples=3),
        ensemble.denormalize, gains, np.full(7, -10.0), np.full(7, 10.0),
        RuntimeConfig(ControllerConfig(num_samples=3)))
    runtime.reset(np.zeros(7))
    alphas = []
    for step in range(8):
        if step == 4:  # member 2 breaks: its NaN chunk is a policy fault, not a command
            ensemble.members[2].sample = lambda *a, **k: np.full((1, ensemble.chunk_size, 7),
                                                                 np.nan, dtype=np.float32)
        runtime.on_observation(step, image, torque)
        assert np.all(np.isfinite(runtime.joint_target(step)))
        for _ in range(16):  # the step's 500 Hz ticks
            runtime.gains(0)
            alphas.append(gains.alpha)
    assert runtime.events["inference"] == 1 and runtime.events["nonfinite_policy_output"] == 1
    assert runtime.log[0].sigma_norm == 1.0  # the members' spread set sigma, as M samples do
    assert gains.alpha_target == 0.0 and np.abs(np.diff(alphas)).max() <= gains.dalpha_max + 1e-12
