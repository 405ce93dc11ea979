"""Inference latency: ``Policy.sample`` with M samples batched, M single-sample calls, FACTR.

The paper's loop samples M = 10 chunks every 4 observation steps (133 ms). Batched sampling runs
the encoder once and one decoder pass over the M latents (``Policy.sample(num_samples=M)``);
the baseline is M sequential ``sample(num_samples=1)`` calls, each re-encoding the image; the
deterministic FACTR policy of the same size decodes once. The encoder and the M-latent decoder
pass are also timed alone, since their ratio bounds what batching can save:

    batched / sequential = (E + M D) / (M (E + D))       E: encoder, D: decoder per latent

Issue 17's signals are timed whole, per inference: the spread of M samples (Proposed), one
sample plus ||tau_ext|| (the force heuristic), N deterministic members plus their spread.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pact.benchmarks.sizes import describe, model_config, random_policy
from pact.benchmarks.timing import set_threads, summarise, time_calls
from pact.common import paper
from pact.control.deviation import weighted_sigma


def random_observation(camera: tuple[int, int], seed: int = 0
                       ) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """A camera-sized random frame (H, W, 3) uint8, a torque (7,) N m and the extra inputs:
    joint positions (7,) rad and a torque change (7,) N m, read only by a policy with
    model.joint_position_token / model.torque_change_token. Preprocessing counts."""
    rng = np.random.default_rng(seed)
    height, width = camera
    extra = {"joint_position": rng.normal(0.0, 0.5, size=7),
             "torque_change": rng.normal(0.0, 1.0, size=7)}
    return (rng.integers(0, 256, size=(height, width, 3), dtype=np.uint8),
            rng.normal(0.0, 2.0, size=7), extra)


def _time_device(model: dict[str, Any], camera: tuple[int, int], device: str, repeats: int,
                 warmup: int, num_samples: int, ensemble_members: int = 3) -> dict[str, Any]:
    import torch

    sync = torch.cuda.synchronize if device.startswith("cuda") else None
    stochastic = random_policy(model_config(model, "cvae"), device=device)
    deterministic = random_policy(model_config(model, "deterministic"), device=device)
    image, torque, extra = random_observation(camera)
    generator = torch.Generator().manual_seed(0)

    def batched() -> None:
        stochastic.sample(image, torque, num_samples=num_samples, generator=generator,
                          **extra)

    def sequential() -> None:
        for _ in range(num_samples):
            stochastic.sample(image, torque, num_samples=1, generator=generator, **extra)

    def single_deterministic() -> None:
        deterministic.sample(image, torque, num_samples=1, **extra)

    # Issue 17: what each signal behind alpha costs per inference, the signal itself included.
    def signal_spread() -> None:  # Proposed: M samples, their weighted spread
        weighted_sigma(stochastic.sample(image, torque, num_samples=num_samples,
                                         generator=generator, **extra))

    def signal_force() -> None:  # the force heuristic: one sample to execute, ||tau_ext||
        stochastic.sample(image, torque, num_samples=1, generator=generator, **extra)
        np.linalg.norm(torque)

    def signal_ensemble() -> None:  # N members of the deterministic size, their spread
        weighted_sigma(np.stack([
            deterministic.sample(image, torque, num_samples=1, **extra)[0]
            for _ in range(ensemble_members)]))

    with torch.inference_mode():
        image_t, torque_t = stochastic.preprocess(image[None], torque[None])
        tokens = {"joint_position": stochastic.joint_position_tensor(
                      extra["joint_position"][None]),
                  "torque_change": stochastic.torque_change_tensor(extra["torque_change"][None])}
        context = stochastic.net.encode(image_t, torque_t, **tokens)

        def encode() -> None:
            stochastic.net.encode(image_t, torque_t, **tokens)

        def decode() -> None:
            stochastic.net.sample_chunks(context, num_samples)

        parts = {
            "encode": summarise(time_calls(encode, repeats, warmup, sync)),
            "decode_m": summarise(time_calls(decode, repeats, warmup, sync)),
        }
    result = {
        "batched": summarise(time_calls(batched, repeats, warmup, sync)),
        "sequential": summarise(time_calls(sequential, repeats, warmup, sync)),
        "deterministic": summarise(time_calls(single_deterministic, repeats, warmup, sync)),
        "signal_spread": summarise(time_calls(signal_spread, repeats, warmup, sync)),
        "signal_force": summarise(time_calls(signal_force, repeats, warmup, sync)),
        "signal_ensemble": summarise(time_calls(signal_ensemble, repeats, warmup, sync)),
        "ensemble_members": ensemble_members,
        **parts,
    }
    result["batched_over_sequential"] = result["batched"]["median"] / result["sequential"]["median"]
    if device.startswith("cuda"):
        result["cuda_max_memory_allocated_mb"] = torch.cuda.max_memory_allocated() / 2**20
    return result


def bench_inference(model: dict[str, Any], camera: tuple[int, int], repeats: int, warmup: int,
                    num_samples: int = paper.NUM_SAMPLES, threads: int = 1,
                    thread_sweep: list[int] | None = None,
                    ensemble_members: int = 3) -> dict[str, Any]:
    """Latencies (ms) on the CPU, and on CUDA when present, for one model size.

    ensemble_members: N of the ensemble-disagreement signal (ensemble.members).

    thread_sweep: extra CPU thread counts at which the batched call is timed again.
    """
    import torch

    set_threads(threads)
    config = model_config(model, "cvae")
    parameters = sum(p.numel() for p in random_policy(config).net.parameters())
    out: dict[str, Any] = {
        "model": describe(config), "parameters": int(parameters), "num_samples": num_samples,
        "camera": list(camera), "devices": {},
    }
    out["devices"]["cpu"] = _time_device(model, camera, "cpu", repeats, warmup, num_samples,
                                         ensemble_members)
    if torch.cuda.is_available():
        out["devices"]["cuda"] = _time_device(model, camera, "cuda", repeats, warmup,
                                              num_samples, ensemble_members)
    if thread_sweep:
        policy = random_policy(config)
        image, torque, extra = random_observation(camera)
        sweep = {}
        for count in thread_sweep:
            set_threads(count)
            sweep[str(count)] = summarise(time_calls(
                lambda: policy.sample(image, torque, num_samples=num_samples, **extra),
                repeats, warmup))
        set_threads(threads)
        out["thread_sweep_batched"] = sweep
    return out
