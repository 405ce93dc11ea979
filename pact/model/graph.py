"""The M = 10 sampling pass as an exported graph, run by ONNX Runtime or OpenVINO (issue 31).

``controller.inference_runtime=auto`` (the default) picks OpenVINO float32 where it is installed
and matches torch (:func:`choose_runtime`), torch otherwise.

``load_policy(dir, runtime="openvino")`` returns a :class:`GraphPolicy`: the same policy, whose
``sample`` runs encoder + prior + the M batched decoder passes as one ONNX graph (exported with
``torch.onnx.export``, dynamo) on another runtime, in float32 (``openvino_bf16``: under
OpenVINO's bf16 precision hint instead). Everything else (preprocessing,
the noise drawn from the caller's generator, every other method) is the torch
:class:`~pact.model.policy.Policy`'s, so both draw the same latents and differ only by float32
rounding (max |dq| about 1e-6 rad, docs/results/speed.md).

Why: on the 2-core AMD EPYC the bench runs on, torch's float32 matmul (MKL) reaches 49 GMAC/s
a core while oneDNN (OpenVINO) and MLAS (ONNX Runtime) reach about 105-109 on the same shape:
MKL takes its AVX2 path on AMD CPUs. The runtimes need the ``runtimes`` extra (in the lock).

The graph is exported once per weights and row count (M, or M + 1 with the prior-mean chunk
first) into pact's graph cache (:func:`graph_cache_dir`), and each process compiles it from
there: the policy directory is never written.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import logging
import os
import shutil
import tempfile
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from pact.control.config import INFERENCE_RUNTIMES

RUNTIMES = INFERENCE_RUNTIMES[1:]  # what load_policy takes: auto is resolved before it
GRAPH_RUNTIMES = RUNTIMES[1:]  # the exported graph's runtimes
# controller.inference_runtime=auto takes OpenVINO only where its chunks are torch's within this
# (normalised chunk units, the tests' own tolerance in tests/model/test_model_graph.py); float32
# rounding gives about 1e-7 (max |dq| 5e-7 rad, docs/results/speed.md).
AUTO_TOLERANCE = 1e-5

# OpenVINO's precision hint per runtime: bf16 moves the chunks by 5-10 mrad, past issue 31's
# 1e-3 rad tolerance, so it is a runtime of its own, never the float32 one's.
OPENVINO_PRECISION = {"openvino": "f32", "openvino_bf16": "bf16"}
ONNX_OPSET = 18


class SamplingGraph(nn.Module):
    """(image (1, 3, S, S), torque (1, 7)[, noise (1, R, d_z)][, joint_position (1, 7)]
    [, torque_change (1, 7)]) -> chunks (1, R, K+1, d_a); the deterministic policy's (1, K+1,
    d_a). Inputs are present exactly when the policy reads them (``input_names``)."""

    def __init__(self, net: nn.Module):
        super().__init__()
        self.net = net
        config = net.config
        self.input_names = (["image", "torque"] + (["noise"] if config.is_cvae else [])
                            + (["joint_position"] if config.joint_position_token else [])
                            + (["torque_change"] if config.torque_change_token else []))

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        named = dict(zip(self.input_names, inputs))
        context = self.net.encode(named["image"], named["torque"], 0.0,
                                  named.get("joint_position"), named.get("torque_change"))
        if not self.net.is_cvae:
            return self.net.decode(context)
        noise = named["noise"]
        return self.net.sample_chunks(context, noise.shape[1], noise=noise)


def graph_inputs(graph: SamplingGraph, inputs) -> dict[str, np.ndarray]:
    """A :class:`~pact.model.policy.SamplingInputs` -> {input name: float32 array}."""
    return {name: getattr(inputs, name).detach().cpu().numpy().astype(np.float32)
            for name in graph.input_names}


def export_onnx(policy, rows: int, path: Path) -> SamplingGraph:
    """Write ``policy``'s sampling pass for ``rows`` latents to ``path`` (ONNX, opset 18)."""
    graph = SamplingGraph(policy.net).eval()
    config = policy.config
    size = config.image_size
    example = {"image": torch.rand(1, 3, size, size), "torque": torch.zeros(1, config.torque_dim),
               "noise": torch.zeros(1, rows, config.latent_dim),
               "joint_position": torch.zeros(1, config.action_dim),
               "torque_change": torch.zeros(1, config.torque_dim)}
    args = tuple(example[name] for name in graph.input_names)
    # The exporter reports its progress on stdout and warns about torch internals: neither is
    # the caller's business (the robot's policy process keeps stdout for its wire).
    with warnings.catch_warnings(), contextlib.redirect_stdout(io.StringIO()), torch.no_grad(), \
            _quiet_loggers("torch.onnx", "onnxscript", "onnx_ir"):
        warnings.simplefilter("ignore")
        torch.onnx.export(graph, args, str(path), dynamo=True, opset_version=ONNX_OPSET,
                          input_names=graph.input_names, output_names=["chunks"],
                          verbose=False)
    return graph


@contextlib.contextmanager
def _quiet_loggers(*names: str):
    loggers = [logging.getLogger(name) for name in names]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.ERROR)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)


def _missing(runtime: str, module: str) -> ImportError:
    how = ("pip install 'pact[runtimes]'" if module == "onnxruntime" else
           "a dependency of pact's")
    return ImportError(f"inference runtime {runtime!r} needs the {module} package ({how}; "
                       "jobs/setup.sh installs it)")


class OnnxRuntimeSession:
    """An ONNX file on ONNX Runtime's CPU provider: {input name: array} -> the first output."""

    def __init__(self, path: Path, threads: int):
        try:
            import onnxruntime
        except ImportError:
            raise _missing("onnxruntime", "onnxruntime") from None
        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        options.log_severity_level = 3  # errors only
        self.session = onnxruntime.InferenceSession(str(path), options,
                                                    providers=["CPUExecutionProvider"])

    def __call__(self, feed: dict[str, np.ndarray]) -> np.ndarray:
        return self.session.run(None, feed)[0]


class OpenVinoSession:
    """An ONNX file compiled by OpenVINO for the CPU under ``precision`` (f32 | bf16)."""

    def __init__(self, path: Path, threads: int, precision: str = "f32"):
        try:
            import openvino
        except ImportError:
            raise _missing("openvino", "openvino") from None
        compiled = openvino.Core().compile_model(str(path), "CPU", {
            "INFERENCE_NUM_THREADS": threads, "INFERENCE_PRECISION_HINT": precision,
            "PERFORMANCE_HINT": "LATENCY"})
        self.output = compiled.outputs[0]
        self.request = compiled.create_infer_request()

    def __call__(self, feed: dict[str, np.ndarray]) -> np.ndarray:
        return np.asarray(self.request.infer(feed)[self.output])


def graph_cache_dir() -> Path:
    """Where exported graphs are kept: ``$PACT_CACHE_DIR/graphs``, else
    ``$XDG_CACHE_HOME/pact/graphs`` (``~/.cache/pact/graphs``). A cache only: safe to delete."""
    root = os.environ.get("PACT_CACHE_DIR") or str(
        Path(os.environ.get("XDG_CACHE_HOME") or "~/.cache").expanduser() / "pact")
    return Path(root).expanduser() / "graphs"


def graph_key(policy, rows: int) -> str:
    """What the exported graph depends on: the weights, the model config, the row count, torch
    and the opset."""
    digest = hashlib.sha256(json.dumps(
        [policy.config.to_dict(), rows, torch.__version__, ONNX_OPSET],
        sort_keys=True, default=str).encode())
    for name, tensor in sorted(policy.net.state_dict().items()):
        digest.update(name.encode())
        digest.update(tensor.detach().cpu().contiguous().view(-1).view(torch.uint8).numpy())
    return digest.hexdigest()[:32]


def exported_graph(policy, rows: int) -> tuple[SamplingGraph, Path]:
    """``policy``'s sampling pass for ``rows`` latents as an ONNX file in the graph cache,
    exported only when no process has exported these weights before (the exporter takes
    3-6 s at small size; every eval worker, calibration and the robot's policy process would
    pay it again). Written to a temporary folder and renamed into place, so a reader never sees
    half a file; the policy directory is never written."""
    entry = graph_cache_dir() / graph_key(policy, rows)
    path = entry / "sampling.onnx"
    if not path.is_file():
        entry.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{entry.name}.", dir=entry.parent))
        try:
            export_onnx(policy, rows, tmp / path.name)
            try:
                tmp.rename(entry)
            except OSError:  # another process got there first: its file is the same graph
                pass
        finally:
            shutil.rmtree(tmp, ignore_errors=True)
    return SamplingGraph(policy.net).eval(), path


def compile_graph(policy, rows: int, runtime: str, threads: int):
    """(the SamplingGraph, a session: {name: array} -> chunks) for ``rows`` latents; ``runtime``
    is one of GraphPolicy's."""
    graph, path = exported_graph(policy, rows)
    if runtime == "onnxruntime":
        return graph, OnnxRuntimeSession(path, threads)
    return graph, OpenVinoSession(path, threads, OPENVINO_PRECISION[runtime])


class GraphPolicy:
    """A :class:`~pact.model.policy.Policy` whose ``sample`` runs on ``runtime``.

    threads: the runtime's intra-op threads (None: torch's current setting, which the eval
    workers and the robot's policy process set to 1).
    """

    def __init__(self, policy, runtime: str, threads: int | None = None):
        if runtime not in GRAPH_RUNTIMES:
            raise ValueError(f"inference runtime {runtime!r}: expected one of {RUNTIMES}")
        self.policy = policy
        self.runtime = runtime
        self.threads = int(threads or torch.get_num_threads())
        self._compiled: dict[int, tuple[SamplingGraph, Any]] = {}

    def __getattr__(self, name: str) -> Any:  # everything but sample is the torch policy's
        policy = self.__dict__.get("policy")
        if policy is None:  # half-built (copy, unpickling): no attribute to lend yet
            raise AttributeError(name)
        return getattr(policy, name)

    def compiled(self, rows: int) -> tuple[SamplingGraph, Any]:
        if rows not in self._compiled:
            self._compiled[rows] = compile_graph(self.policy, rows, self.runtime, self.threads)
        return self._compiled[rows]

    def prepare(self, num_samples: int, prior_mean_first: bool = False) -> None:
        """Export and compile ahead of the first ``sample`` (3-4 s at small size, 10-12 s at paper
        size, measured by the bench)."""
        self.compiled(num_samples + int(prior_mean_first) if self.policy.is_stochastic else 1)

    def sample(self, image: np.ndarray, torque: np.ndarray, num_samples: int = 10,
               generator: torch.Generator | None = None,
               joint_position: np.ndarray | None = None, prior_mean_first: bool = False,
               torque_change: np.ndarray | None = None) -> np.ndarray:
        """``Policy.sample``'s contract: -> (M[+1], K+1, d_a) normalised chunks."""
        inputs = self.policy.sampling_inputs(image, torque, num_samples, generator,
                                             joint_position, prior_mean_first, torque_change)
        rows = inputs.rows if self.policy.is_stochastic else 1
        graph, session = self.compiled(rows)
        chunks = session(graph_inputs(graph, inputs))
        if not self.policy.is_stochastic:  # (1, K+1, d_a): one chunk, repeated as torch does
            return np.repeat(chunks, inputs.rows, axis=0).astype(np.float32)
        return chunks[0].astype(np.float32)


# ---------------------------------------------------------------- controller.inference_runtime=auto
_AUTO_CHOICES: dict[tuple, tuple[str, str]] = {}


def _probe_observation(config, seed: int = 0) -> dict[str, Any]:
    """A random observation of the policy's input sizes (what ``sample`` takes as keywords)."""
    rng = np.random.default_rng(seed)
    size = int(config.image_size)
    probe: dict[str, Any] = {
        "image": rng.integers(0, 256, size=(size, size, 3), dtype=np.uint8),
        "torque": rng.normal(0.0, 2.0, size=int(config.torque_dim))}
    if config.joint_position_token:
        probe["joint_position"] = rng.normal(0.0, 0.5, size=int(config.action_dim))
    if config.torque_change_token:
        probe["torque_change"] = rng.normal(0.0, 1.0, size=int(config.torque_dim))
    return probe


def choose_runtime(policy, num_samples: int, prior_mean_first: bool = False,
                   key: Any = None) -> tuple[str, str]:
    """controller.inference_runtime=auto for the torch ``policy``: (runtime, why).

    ``openvino`` where the package imports and the exported graph's chunks for one probe
    observation (the same latents) lie within AUTO_TOLERANCE of torch's, else ``torch``. The
    probe compiles the graph once (3-4 s at small size); ``key`` (e.g. the policy's fingerprint)
    caches the choice for this process.
    """
    cache_key = None if key is None else (key, num_samples, prior_mean_first)
    if cache_key in _AUTO_CHOICES:
        return _AUTO_CHOICES[cache_key]
    try:
        import openvino  # noqa: F401
    except ImportError:
        choice = ("torch", "auto: openvino is not installed")
    else:
        members = getattr(policy, "members", [policy])
        probe = _probe_observation(members[0].config)
        graph = policy.with_runtime("openvino")
        graph.prepare(num_samples, prior_mean_first)

        def chunks(p) -> np.ndarray:
            return p.sample(num_samples=num_samples, generator=torch.Generator().manual_seed(0),
                            prior_mean_first=prior_mean_first, **probe)

        difference = float(np.max(np.abs(chunks(graph) - chunks(policy))))
        if np.isfinite(difference) and difference <= AUTO_TOLERANCE:
            choice = ("openvino", f"auto: openvino float32 within {difference:.1e} of torch")
        else:
            choice = ("torch", f"auto: openvino's graph is {difference:.1e} from torch's chunks "
                               f"(> {AUTO_TOLERANCE:.0e})")
    if cache_key is not None:
        _AUTO_CHOICES[cache_key] = choice
    return choice
