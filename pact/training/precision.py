"""trainer.precision=auto and trainer.attention_kernel=auto: the fastest training step that the
machine computes natively (issue 40).

On a CPU with native bf16 (avx512_bf16 or AMX), bf16-mixed with explicit attention runs a small
step 2.14x faster than float32 with torch's kernels (docs/results/speed.md) and trained policies
no worse in closed loop; elsewhere bf16 is emulated and float32 is kept. On a GPU, bf16-mixed
where the GPU computes bf16 (Ampere and later), float32 otherwise, with torch's fused kernels
(explicit attention is a CPU measure). ``32-true`` / ``fused`` stay runnable by name.

The resolved values are what the run records (run.json's config) and hashes, so a policy trained
on one kind of CPU is not taken for one trained on the other.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

NATIVE_BF16_FLAGS = ("avx512_bf16", "amx_bf16")


def cpu_has_native_bf16(cpuinfo: str | Path = "/proc/cpuinfo") -> bool:
    """Whether the CPU's flags (Linux /proc/cpuinfo) include a native bf16 instruction set."""
    try:
        text = Path(cpuinfo).read_text()
    except OSError:  # not Linux: no claim of native bf16
        return False
    flags = set()
    for line in text.splitlines():
        if line.startswith("flags"):
            flags.update(line.partition(":")[2].split())
    return any(flag in flags for flag in NATIVE_BF16_FLAGS)


def _on_gpu(accelerator: str) -> bool:
    import torch

    return accelerator in ("gpu", "cuda") or (accelerator == "auto" and torch.cuda.is_available())


def resolve_precision(precision: str, attention_kernel: str, accelerator: str = "auto",
                      native_bf16: bool | None = None) -> tuple[str, str]:
    """(precision, attention_kernel) with each ``auto`` resolved for this machine."""
    gpu = _on_gpu(accelerator)
    if precision == "auto":
        if gpu:
            import torch

            precision = "bf16-mixed" if torch.cuda.is_bf16_supported() else "32-true"
        else:
            native = cpu_has_native_bf16() if native_bf16 is None else native_bf16
            precision = "bf16-mixed" if native else "32-true"
    if attention_kernel == "auto":
        attention_kernel = "explicit" if precision == "bf16-mixed" and not gpu else "fused"
    return precision, attention_kernel


def resolved_trainer(trainer: dict[str, Any]) -> dict[str, Any]:
    """The trainer section with trainer.precision / trainer.attention_kernel resolved."""
    precision, kernel = resolve_precision(str(trainer.get("precision", "auto")),
                                          str(trainer.get("attention_kernel", "auto")),
                                          str(trainer.get("accelerator", "auto")))
    return {**trainer, "precision": precision, "attention_kernel": kernel}
