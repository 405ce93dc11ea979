"""controller.inference_runtime (pact/model/graph.py): the exported sampling graph on ONNX Runtime
and OpenVINO gives the torch policy's chunks (the reference), from the same latents, within
AUTO_TOLERANCE (float32 rounding); ``auto`` takes OpenVINO only where that holds."""

from __future__ import annotations

import builtins

import numpy as np
import pytest
import torch
from model_test_utils import fake_stats, tiny_config

from pact.model.ensemble import EnsemblePolicy
from pact.model.graph import AUTO_TOLERANCE, GraphPolicy, choose_runtime
from pact.model.policy import Policy, load_policy, save_policy
from pact.model.policy_net import PolicyNet

RUNTIMES = ("onnxruntime", "openvino")
IMAGE = np.random.default_rng(0).integers(0, 256, size=(24, 24, 3), dtype=np.uint8)
TORQUE = np.linspace(-3.0, 3.0, 7)


def _policy(kind: str = "cvae", seed: int = 0, **model) -> Policy:
    config = tiny_config(kind, **model)
    torch.manual_seed(seed)
    return Policy(PolicyNet(config), fake_stats(config))


def _without_openvino(monkeypatch) -> None:
    """As on a machine where the openvino package is missing."""
    real_import = builtins.__import__

    def no_openvino(name, *args, **kwargs):
        if name == "openvino":
            raise ImportError("no openvino here")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_openvino)


def _sample(policy, **kwargs) -> np.ndarray:
    return policy.sample(IMAGE, TORQUE, 4, generator=torch.Generator().manual_seed(1), **kwargs)


@pytest.mark.parametrize("runtime", RUNTIMES)
@pytest.mark.parametrize("kind,tokens,prior_mean_first", [
    ("cvae", False, False), ("cvae", True, True), ("deterministic", False, True)])
def test_runtime_matches_torch(runtime, kind, tokens, prior_mean_first):
    extra = dict(joint_position_token=True, torque_change_token=True) if tokens else {}
    policy = _policy(kind, **extra)
    inputs = dict(joint_position=np.full(3, 0.2), torque_change=np.ones(7)) if tokens else {}
    expected = _sample(policy, prior_mean_first=prior_mean_first, **inputs)
    graph = policy.with_runtime(runtime)
    got = _sample(graph, prior_mean_first=prior_mean_first, **inputs)
    assert got.shape == expected.shape == (4 + prior_mean_first, 6, 3)
    np.testing.assert_allclose(got, expected, rtol=0, atol=AUTO_TOLERANCE)
    # A second call reuses the compiled graph and still follows the generator.
    assert list(graph._compiled) == [5 if prior_mean_first and kind == "cvae" else
                                     4 if kind == "cvae" else 1]
    np.testing.assert_allclose(_sample(graph, prior_mean_first=prior_mean_first, **inputs),
                               expected, rtol=0, atol=AUTO_TOLERANCE)
    # Everything but sample is the torch policy's.
    assert graph.stats is policy.stats and graph.chunk_size == policy.chunk_size


def test_load_policy_with_a_runtime_and_an_ensemble(tmp_path):
    policy = _policy()
    save_policy(policy.net, policy.stats, tmp_path / "cvae")
    loaded = load_policy(tmp_path / "cvae", runtime="openvino")
    assert isinstance(loaded, GraphPolicy)
    np.testing.assert_allclose(_sample(loaded), _sample(policy), rtol=0, atol=AUTO_TOLERANCE)

    members = [_policy("deterministic", seed=s) for s in (1, 2)]
    ensemble = EnsemblePolicy(members)
    graphs = ensemble.with_runtime("onnxruntime")
    graphs.prepare(2)
    assert all(list(m._compiled) == [1] for m in graphs.members)
    np.testing.assert_allclose(graphs.sample(IMAGE, TORQUE, 2), ensemble.sample(IMAGE, TORQUE, 2),
                               rtol=0, atol=AUTO_TOLERANCE)


def test_bad_runtimes_are_refused(tmp_path, monkeypatch):
    policy = _policy()
    save_policy(policy.net, policy.stats, tmp_path / "cvae")
    with pytest.raises(ValueError, match=r"inference runtime 'tensorrt': expected one of"):
        load_policy(tmp_path / "cvae", runtime="tensorrt")
    with pytest.raises(ValueError, match=r"runs on the CPU, not cuda"):
        load_policy(tmp_path / "cvae", device="cuda", runtime="openvino")
    from pact.control.config import ControllerConfig

    with pytest.raises(ValueError, match=r"inference_runtime='tensorrt'"):
        ControllerConfig(inference_runtime="tensorrt")

    _without_openvino(monkeypatch)
    with pytest.raises(ImportError, match=r"'openvino' needs the openvino package .*setup.sh"):
        _sample(policy.with_runtime("openvino"))


def test_eval_worker_loads_and_compiles_the_configured_runtime(tmp_path):
    from pact.experiment import evaluation

    policy = _policy()
    save_policy(policy.net, policy.stats, tmp_path / "cvae")
    controller = {"inference_runtime": "onnxruntime", "num_samples": 4, "execute": "prior_mean"}
    try:
        evaluation._init_worker({"policy_path": str(tmp_path / "cvae"),
                                 "controller": controller})
        worker_policy = evaluation._WORKER["policy"]
        assert isinstance(worker_policy, GraphPolicy) and list(worker_policy._compiled) == [5]
    finally:
        evaluation._WORKER.clear()
        torch.set_num_threads(1)
    # torch hashes as before the option existed; another runtime is another run; a scripted
    # policy samples nothing, so its runtime never counts.
    settings = {"sim": {}, "human": {}, "faults": {}, "calibration": None,
                "delay_by_latency": False, "policy_path": str(tmp_path / "cvae"),
                "policy": None, "gains": None}

    def digest(runtime=None, **changes):
        controller = {"num_samples": 4, **({} if runtime is None else
                                           {"inference_runtime": runtime})}
        return evaluation.eval_hash({**settings, **changes, "controller": controller})

    assert digest() == digest("torch") != digest("openvino")
    scripted = dict(policy_path=None, policy="expert")
    assert digest(**scripted) == digest("auto", **scripted) == digest("openvino", **scripted)


def test_auto_takes_openvino_where_it_matches_torch_and_torch_elsewhere(monkeypatch):
    policy = _policy("cvae", joint_position_token=True, torque_change_token=True)
    runtime, why = choose_runtime(policy, 4, prior_mean_first=True)
    assert runtime == "openvino" and "within" in why
    assert choose_runtime(_policy("deterministic"), 4)[0] == "openvino"

    # a graph whose chunks drift past the tolerance is not taken
    drifted = GraphPolicy.sample
    monkeypatch.setattr(GraphPolicy, "sample",
                        lambda self, *a, **k: drifted(self, *a, **k) + 10 * AUTO_TOLERANCE)
    runtime, why = choose_runtime(policy, 4)
    assert runtime == "torch" and "from torch's chunks" in why
    monkeypatch.undo()

    _without_openvino(monkeypatch)
    assert choose_runtime(policy, 4) == ("torch", "auto: openvino is not installed")


def test_the_eval_stage_resolves_auto_once_and_records_it(tmp_path, capsys):
    from pact.experiment import evaluation

    policy = _policy()
    save_policy(policy.net, policy.stats, tmp_path / "cvae")
    controller = {"inference_runtime": "auto", "num_samples": 4, "execute": "sample"}
    for _ in range(2):
        runtime, why = evaluation.resolved_runtime(policy, controller, key=str(tmp_path))
        assert runtime == "openvino"
    assert capsys.readouterr().out.count("sampling on openvino") == 1


def test_openvino_bf16_runtime_rounds_to_bf16():
    # bf16 keeps 8 bits of mantissa: the chunks move well past float32 rounding, yet stay close
    policy = _policy()
    expected = _sample(policy)
    got = _sample(policy.with_runtime("openvino_bf16"))
    difference = np.abs(got - expected).max()
    assert 1e-5 < difference < 0.1 * np.abs(expected).max()
