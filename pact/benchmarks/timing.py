"""Repeated timing with warm-up, peak memory and the record of the machine a figure came from."""

from __future__ import annotations

import os
import platform
import resource
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np


def summarise(seconds: list[float], scale: float = 1e3, unit: str = "ms") -> dict[str, Any]:
    """Durations (s) -> {median, p90, mean, min, max, n, unit} in ``unit`` (ms by default)."""
    if not seconds:
        raise ValueError("summarise: no durations to summarise")
    values = np.asarray(seconds, dtype=np.float64) * scale
    return {
        "median": float(np.median(values)),
        "p90": float(np.percentile(values, 90)),
        "mean": float(values.mean()),
        "min": float(values.min()),
        "max": float(values.max()),
        "n": int(values.size),
        "unit": unit,
    }


def time_calls(fn: Callable[[], object], repeats: int, warmup: int,
               synchronize: Callable[[], None] | None = None) -> list[float]:
    """Wall seconds of ``repeats`` calls of ``fn`` after ``warmup`` untimed ones.

    ``synchronize`` (e.g. torch.cuda.synchronize) runs before each clock read, so an
    asynchronous device is timed to the end of its work.
    """
    if repeats < 1:
        raise ValueError(f"repeats must be >= 1, got {repeats}")
    sync = synchronize or (lambda: None)
    for _ in range(max(0, warmup)):
        fn()
    sync()
    durations = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        sync()
        durations.append(time.perf_counter() - start)
    return durations


def peak_rss_mb() -> float:
    """This process's peak resident set size so far (MB); Linux reports ru_maxrss in KiB."""
    maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    divisor = 1024 * 1024 if sys.platform == "darwin" else 1024  # macOS reports bytes
    return maxrss / divisor


def cpu_model() -> str:
    """'model name' of /proc/cpuinfo (Linux), else what platform knows."""
    try:
        with open("/proc/cpuinfo") as handle:
            for line in handle:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_info(threads: int) -> dict[str, Any]:
    """What every figure depends on: CPU, cores, torch threads and version, accelerator."""
    import torch

    info: dict[str, Any] = {
        "cpu_model": cpu_model(),
        "cpu_count": os.cpu_count(),
        "torch_threads": int(threads),
        "torch_version": torch.__version__,
        "python": platform.python_version(),
        "platform": platform.platform(),
        "device": "cpu",
        "cuda_available": bool(torch.cuda.is_available()),
        "cuda_device": None,
        # Other processes on the same cores slow every figure; the load says how busy it was.
        "load_average_1min": os.getloadavg()[0] if hasattr(os, "getloadavg") else None,
    }
    if info["cuda_available"]:
        info["device"] = "cuda"
        info["cuda_device"] = torch.cuda.get_device_name(0)
    return info


def set_threads(threads: int) -> None:
    """Torch intra-op threads for this process (inter-op left alone: it is set once only)."""
    import torch

    if threads < 1:
        raise ValueError(f"bench.threads={threads}: must be >= 1")
    torch.set_num_threads(int(threads))
