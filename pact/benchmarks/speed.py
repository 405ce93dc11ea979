"""Issue 31: the M = 10 pass against the machine's own peak, and ways to make it faster.

Every figure here sits beside its baseline from the same process and run (the machine's speed
drifts by up to 1.7x within a day, so figures of two runs do not compare):

- **roofline**: the pass's multiply-adds (``torch.utils.flop_counter``: matmuls, convolutions,
  attention) over its median time, against a large matmul of the same precision and thread
  count, the feed-forward layer's own shape at paper size ((M x 101, 512) @ (512, 3200)).
  ``roofline_ratio`` = peak rate / achieved rate: 1 is the matmul's own speed.
- **candidates**: the same M = 10 call with the same weights and noise, each with its latency and
  its distance from the float32 reference: ``max_abs_dq_rad`` (the chunks denormalised to joint
  targets) and ``sigma_rel_error`` (|sigma_W - sigma_W_ref| / sigma_W_ref, the signal behind
  alpha). ``bf16_autocast`` runs the pass under CPU autocast to bfloat16; ``bf16_weights`` also
  stores the weights in bfloat16 (autocast then casts no weight per call); ``int8_dynamic`` swaps
  the ViT's and the decoder's nn.Linear layers for torch's dynamically quantised int8 ones (the
  attention's fused in-projection stays float32: nn.MultiheadAttention keeps it as a raw
  parameter).

Weights are random unless a trained policy is given; the tolerance of a candidate means most on
trained weights, whose activations are not those of a random initialisation.
"""

from __future__ import annotations

import copy
import time
from collections.abc import Callable
from contextlib import nullcontext
from typing import Any

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from pact.benchmarks.inference import random_observation
from pact.benchmarks.sizes import describe, model_config, random_policy
from pact.benchmarks.timing import summarise, time_calls
from pact.control.deviation import weighted_sigma
from pact.model import load_policy

# The tolerance of a faster pass against the float32 reference.
MAX_ABS_DQ_RAD = 1e-3
MAX_SIGMA_REL_ERROR = 0.01
# The roofline matmul: the paper-size feed-forward layer over M x (K+1) query rows.
ROOFLINE_SHAPE = (1010, 512, 3200)


class _GlobalOnly:
    """Stands in for FlopCounterMode's module tracker, whose backward hooks fail on the
    inference-mode tensors Policy.sample makes; every count then goes to "Global" alone."""

    parents = {"Global"}

    def __enter__(self) -> _GlobalOnly:
        return self

    def __exit__(self, *exc: object) -> None:
        return None


def pass_multiply_adds(call: Callable[[], Any]) -> float:
    """Multiply-adds of one call (FlopCounterMode counts 2 flops per multiply-add)."""
    counter = FlopCounterMode(display=False)
    counter.mod_tracker = _GlobalOnly()
    with counter:
        call()
    return counter.get_total_flops() / 2.0


def matmul_peak_gmacs(dtype: torch.dtype, repeats: int, warmup: int) -> float:
    """G multiply-adds per second of one large matmul in ``dtype`` at this process's threads."""
    rows, inner, cols = ROOFLINE_SHAPE
    generator = torch.Generator().manual_seed(0)
    a = torch.randn(rows, inner, generator=generator).to(dtype)
    b = torch.randn(inner, cols, generator=generator).to(dtype)
    with torch.inference_mode():
        seconds = float(np.median(time_calls(lambda: a @ b, repeats, warmup)))
    return rows * inner * cols / seconds / 1e9


def runtime_matmul_peaks(repeats: int, warmup: int) -> dict[str, float]:
    """G multiply-adds per second of the roofline matmul (float32) on each graph runtime."""
    import tempfile
    from pathlib import Path

    import onnx
    from onnx import TensorProto, helper, numpy_helper

    from pact.model.graph import OnnxRuntimeSession, OpenVinoSession

    rows, inner, cols = ROOFLINE_SHAPE
    rng = np.random.default_rng(0)
    weight = rng.standard_normal((inner, cols)).astype(np.float32)
    graph = helper.make_graph(
        [helper.make_node("MatMul", ["a", "b"], ["c"])], "roofline",
        [helper.make_tensor_value_info("a", TensorProto.FLOAT, [rows, inner])],
        [helper.make_tensor_value_info("c", TensorProto.FLOAT, [rows, cols])],
        [numpy_helper.from_array(weight, "b")])
    # IR version 10 (opset 18): what every supported ONNX Runtime reads
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 18)], ir_version=10)
    feed = {"a": rng.standard_normal((rows, inner)).astype(np.float32)}
    threads = torch.get_num_threads()
    peaks = {}
    with tempfile.TemporaryDirectory(prefix="pact-roofline-") as tmp:
        path = Path(tmp) / "matmul.onnx"
        onnx.save(model, str(path))
        for name, session in (("float32_onnxruntime", OnnxRuntimeSession(path, threads)),
                              ("float32_openvino", OpenVinoSession(path, threads))):
            seconds = float(np.median(time_calls(lambda s=session: s(feed), repeats, warmup)))
            peaks[name] = rows * inner * cols / seconds / 1e9
    return peaks


def _bf16_weights(policy):
    """The policy with its weights stored in bfloat16 (run under autocast, which then casts only
    activations, not every weight at every call)."""
    cast = copy.copy(policy)
    cast.net = copy.deepcopy(policy.net).to(torch.bfloat16)
    return cast


def _int8_dynamic(policy):
    """The policy with the ViT's and the action decoder's nn.Linear layers int8 (dynamic).

    The fusion encoder stays float32: nn.TransformerEncoderLayer's inference fast path reads
    ``linear1.weight.device``, which a quantised Linear does not have; it sees 2-5 tokens, so it
    is a small share of the pass.
    """
    quantised = copy.copy(policy)
    quantised.net = net = copy.deepcopy(policy.net)
    for owner, name in ((net.encoder, "vit"), (net, "decoder")):
        setattr(owner, name, torch.ao.quantization.quantize_dynamic(
            getattr(owner, name), {torch.nn.Linear}, dtype=torch.qint8))
    return quantised


def _distance(chunks: np.ndarray, reference: np.ndarray, denormalize) -> dict[str, float]:
    sigma, sigma_ref = weighted_sigma(chunks), weighted_sigma(reference)
    dq = np.abs(denormalize(chunks) - denormalize(reference))
    return {"max_abs_dq_rad": float(dq.max()),
            "sigma_rel_error": float(abs(sigma - sigma_ref) / max(sigma_ref, 1e-12)),
            "sigma_w": float(sigma), "sigma_w_reference": float(sigma_ref)}


def bench_speed(policy, observation: dict[str, Any], num_samples: int, repeats: int,
                warmup: int) -> dict[str, Any]:
    """Roofline and candidates of ``policy.sample(**observation, num_samples=M)``."""

    def call(target, context=nullcontext) -> Callable[[], np.ndarray]:
        def run() -> np.ndarray:
            generator = torch.Generator().manual_seed(0)  # the same noise in every call
            with context():
                return target.sample(num_samples=num_samples, generator=generator,
                                     **observation)
        return run

    reference_call = call(policy)
    reference = reference_call()
    macs = pass_multiply_adds(reference_call)
    baseline = summarise(time_calls(reference_call, repeats, warmup))
    peak = {"float32": matmul_peak_gmacs(torch.float32, repeats, warmup),
            "bfloat16": matmul_peak_gmacs(torch.bfloat16, repeats, warmup),
            **runtime_matmul_peaks(repeats, warmup)}
    machine = max((name for name in peak if name.startswith("float32")), key=peak.get)
    rate = lambda timing: macs / (timing["median"] / 1e3) / 1e9  # noqa: E731
    achieved = rate(baseline)
    out: dict[str, Any] = {
        "multiply_adds_g": macs / 1e9,
        "float32": baseline,
        "roofline": {"matmul_shape": list(ROOFLINE_SHAPE), "peak_gmacs_per_s": peak,
                     "machine_float32_peak": machine,
                     "achieved_gmacs_per_s": achieved,
                     "torch_roofline_ratio": peak["float32"] / achieved,
                     "roofline_ratio": peak[machine] / achieved},
        "tolerance": {"max_abs_dq_rad": MAX_ABS_DQ_RAD, "sigma_rel_error": MAX_SIGMA_REL_ERROR},
        "candidates": {},
    }
    bf16 = lambda: torch.autocast("cpu", dtype=torch.bfloat16)  # noqa: E731
    candidates = {
        "bf16_autocast": (lambda: call(policy, bf16), "bfloat16"),
        "bf16_weights": (lambda: call(_bf16_weights(policy), bf16), "bfloat16"),
        "int8_dynamic": (lambda: call(_int8_dynamic(policy)), None),
        "onnxruntime": (lambda: call(_prepared(policy, num_samples, "onnxruntime")), machine),
        "openvino": (lambda: call(_prepared(policy, num_samples, "openvino")), machine),
        "openvino_bf16": (lambda: call(_prepared(policy, num_samples, "openvino_bf16")),
                          "bfloat16"),
        # controller.inference_runtime=auto, the default: what a trial samples on here
        "defaults": (lambda: call(_defaults(policy, num_samples, out)), machine),
    }
    for name, (make, precision) in candidates.items():
        started = time.perf_counter()
        run = make()
        prepare_s = time.perf_counter() - started
        distance = _distance(run(), reference, policy.denormalize)
        timing = summarise(time_calls(run, repeats, warmup))
        out["candidates"][name] = {
            **timing, **distance, "prepare_s": prepare_s,
            "achieved_gmacs_per_s": rate(timing),
            "roofline_ratio": peak[precision] / rate(timing) if precision else None,
            "within_tolerance": bool(distance["max_abs_dq_rad"] <= MAX_ABS_DQ_RAD
                                     and distance["sigma_rel_error"] <= MAX_SIGMA_REL_ERROR)}
    return out


def _defaults(policy, num_samples: int, out: dict[str, Any]):
    """The policy on what controller.inference_runtime=auto picks here (recorded in ``out``)."""
    from pact.model.graph import choose_runtime

    runtime, why = choose_runtime(policy, num_samples)
    out["defaults"] = {"inference_runtime": runtime, "why": why}
    return policy if runtime == "torch" else _prepared(policy, num_samples, runtime)


def _prepared(policy, num_samples: int, runtime: str):
    """The policy on a graph runtime, exported and compiled for M rows."""
    from pact.model.graph import GraphPolicy

    graph = GraphPolicy(policy, runtime)
    graph.prepare(num_samples)
    return graph


def bench_speed_size(camera: tuple[int, int], repeats: int, warmup: int, num_samples: int,
                     model: dict[str, Any] | None = None, policy_dir: str | None = None
                     ) -> dict[str, Any]:
    """``bench_speed`` of a random-init CVAE of the ``model`` size, or of the trained one at
    ``policy_dir`` (its own size)."""
    if policy_dir is not None:
        policy = load_policy(policy_dir)
    elif model is not None:
        policy = random_policy(model_config(model, "cvae"))
    else:
        raise ValueError("bench_speed_size: give a model size or a policy_dir")
    image, torque, extra = random_observation(camera)
    observation = {"image": image, "torque": torque, **extra}
    return {"model": describe(policy.config), "weights": policy_dir or "random",
            **bench_speed(policy, observation, num_samples, repeats, warmup)}
