"""trainer.precision=auto / trainer.attention_kernel=auto (pact/training/precision.py): bf16-mixed
with explicit attention where the CPU computes bf16 natively, float32 with torch's kernels
elsewhere; names given by hand pass through; the run hashes what was resolved."""

from __future__ import annotations

import pytest

from pact.config.stages import TrainerConfig
from pact.training.precision import cpu_has_native_bf16, resolve_precision, resolved_trainer

AVX512_BF16 = "processor\t: 0\nflags\t\t: fpu sse2 avx2 avx512f avx512_bf16 avx512_vnni\n"
AMX = "flags\t\t: fpu avx2 avx512f amx_bf16 amx_tile amx_int8\n"
AVX2_ONLY = "flags\t\t: fpu sse2 avx2 fma\n"
AVX512_NO_BF16 = "flags\t\t: fpu avx2 avx512f avx512bw avx512vl\n"


@pytest.mark.parametrize("cpuinfo,native", [(AVX512_BF16, True), (AMX, True),
                                            (AVX2_ONLY, False), (AVX512_NO_BF16, False)])
def test_native_bf16_is_read_off_the_cpu_flags(tmp_path, cpuinfo, native):
    path = tmp_path / "cpuinfo"
    path.write_text(cpuinfo)
    assert cpu_has_native_bf16(path) is native
    assert cpu_has_native_bf16(tmp_path / "missing") is False


def test_auto_resolves_by_the_cpu_and_named_values_pass_through():
    cpu = dict(accelerator="cpu")
    assert resolve_precision("auto", "auto", **cpu, native_bf16=True) == ("bf16-mixed", "explicit")
    assert resolve_precision("auto", "auto", **cpu, native_bf16=False) == ("32-true", "fused")
    assert resolve_precision("32-true", "auto", **cpu, native_bf16=True) == ("32-true", "fused")
    assert resolve_precision("bf16-mixed", "fused", **cpu, native_bf16=True) == (
        "bf16-mixed", "fused")
    assert resolve_precision("auto", "fused", **cpu, native_bf16=True) == ("bf16-mixed", "fused")


def test_the_defaults_are_auto_and_a_bad_kernel_names_the_key():
    assert (TrainerConfig().precision, TrainerConfig().attention_kernel) == ("auto", "auto")
    with pytest.raises(ValueError, match=r"trainer.attention_kernel='flash'"):
        TrainerConfig(attention_kernel="flash")


def test_the_train_hash_is_the_resolved_one(monkeypatch):
    # auto on a float32 machine hashes as 32-true / fused did: its runs stay up to date
    from pact.training import precision

    monkeypatch.setattr(precision, "cpu_has_native_bf16", lambda: False)
    base = {"max_steps": 10, "accelerator": "cpu"}
    assert resolved_trainer({**base, "precision": "auto", "attention_kernel": "auto"}) == \
        resolved_trainer({**base, "precision": "32-true", "attention_kernel": "fused"})
    monkeypatch.setattr(precision, "cpu_has_native_bf16", lambda: True)
    assert resolved_trainer({**base, "precision": "auto", "attention_kernel": "auto"})[
        "precision"] == "bf16-mixed"
