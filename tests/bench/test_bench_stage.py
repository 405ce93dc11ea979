"""pact.bench: the smoke bench runs and writes every field; the pieces compute what they say.

No test here checks a timing against a threshold: the figures depend on the machine and its load.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pact.benchmarks.runner import BenchSettings
from pact.benchmarks.table import goals
from pact.benchmarks.timing import summarise, time_calls
from pact.common.errors import PactError

ROOT = Path(__file__).resolve().parents[2]


def compose(*overrides: str):
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    import pact.config.registry  # noqa: F401  registers the schema

    with initialize_config_dir(config_dir=str(ROOT / "conf"), version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides))


def _positive(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value) and value > 0


def _check_summary(summary: dict, where: str) -> None:
    for key in ("median", "p90", "mean", "min", "max"):
        assert _positive(summary[key]), f"{where}.{key} = {summary.get(key)!r}"
    assert summary["p90"] >= summary["median"] >= summary["min"], where
    assert summary["n"] >= 1 and summary["unit"], where


def test_smoke_bench_writes_every_field(tmp_path: Path) -> None:
    """The whole bench at the smoke preset (smoke and small sizes, few repeats)."""
    env = {**os.environ, "WANDB_MODE": "offline", "HYDRA_FULL_ERROR": "1"}
    overrides = [
        "preset=smoke", f"paths.output_dir={tmp_path}", "bench.repeats=2", "bench.warmup=1",
        "bench.sizes=[smoke,small]", "++bench.train_steps=2", "++bench.thread_sweep=[1]",
        "++bench.control_ticks=200", "sim.camera.renderer=tiny",
    ]
    out = subprocess.run([sys.executable, "-m", "pact.bench", *overrides], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-3000:]
    path = tmp_path / "bench" / "bench.json"
    assert str(path) in out.stdout
    assert "goals" in out.stdout  # the printed table
    report = json.loads(path.read_text())

    assert report["preset"] == "smoke"
    machine = report["machine"]
    for key in ("cpu_model", "torch_threads", "torch_version", "device"):
        assert machine[key], key
    assert set(report["sizes"]) == {"smoke", "small"}
    assert report["sizes"]["small"]["d_model"] == int(compose("preset=small").model.d_model)

    sections = report["sections"]
    assert set(sections) == {"inference", "speed", "control", "simulation", "training",
                             "collection"}
    for size in ("smoke", "small"):
        cpu = sections["inference"][size]["devices"]["cpu"]
        for key in ("batched", "sequential", "deterministic", "encode", "decode_m",
                    "signal_spread", "signal_force", "signal_ensemble"):
            _check_summary(cpu[key], f"inference.{size}.{key}")
        assert cpu["ensemble_members"] == 3  # ensemble.members: issue 17's signal costs
        assert 0 < cpu["batched_over_sequential"] < 10
        training = sections["training"][size]
        _check_summary(training["seconds_per_step"], f"training.{size}")
        assert _positive(training["samples_per_s"]) and _positive(training["peak_rss_mb"])
        assert training["batch_size"] >= 1
        assert set(training["candidates"]) == {"bf16_mixed", "explicit_attention",
                                               "bf16_mixed_explicit_attention", "no_dropout",
                                               "defaults"}
        # the baseline is the paper's float32 step; the defaults row says what auto chose
        assert training["precision"] == "32-true"
        assert training["defaults"]["precision"] in ("bf16-mixed", "32-true")
        for name, step in training["candidates"].items():
            _check_summary(step, f"training.{size}.candidates.{name}")
    assert "1" in sections["inference"]["smoke"]["thread_sweep_batched"]  # the run's own size
    for size in ("smoke", "small"):
        speed = sections["speed"][size]
        assert speed["weights"] == "random"
        assert speed["model"]["d_model"] == report["sizes"][size]["d_model"]
        assert _positive(speed["multiply_adds_g"])
        _check_summary(speed["float32"], f"speed.{size}.float32")
        roof = speed["roofline"]
        peaks = roof["peak_gmacs_per_s"]
        assert set(peaks) == {"float32", "bfloat16", "float32_onnxruntime", "float32_openvino"}
        assert all(_positive(v) for v in peaks.values()) and _positive(roof["roofline_ratio"])
        # the machine's peak is the fastest float32 matmul of the three libraries
        machine = roof["machine_float32_peak"]
        assert peaks[machine] == max(v for k, v in peaks.items() if k.startswith("float32"))
        assert roof["roofline_ratio"] == pytest.approx(peaks[machine]
                                                       / roof["achieved_gmacs_per_s"])
        assert roof["torch_roofline_ratio"] == pytest.approx(peaks["float32"]
                                                             / roof["achieved_gmacs_per_s"])
        assert set(speed["candidates"]) == {"bf16_autocast", "bf16_weights", "int8_dynamic",
                                            "onnxruntime", "openvino", "openvino_bf16",
                                            "defaults"}
        assert speed["defaults"]["inference_runtime"] in ("openvino", "torch")
        for name, candidate in speed["candidates"].items():
            _check_summary(candidate, f"speed.{size}.{name}")
            assert candidate["prepare_s"] >= 0
            # a float32 graph on another runtime stays within rounding of torch; a lower
            # precision moves the chunks; the flag follows the stated tolerance
            if name in ("onnxruntime", "openvino", "defaults"):
                assert candidate["max_abs_dq_rad"] < 1e-4 and candidate["within_tolerance"]
                assert candidate["roofline_ratio"] == pytest.approx(
                    peaks[machine] / candidate["achieved_gmacs_per_s"])
            else:
                assert candidate["max_abs_dq_rad"] > 0
            assert candidate["within_tolerance"] == (
                candidate["max_abs_dq_rad"] <= speed["tolerance"]["max_abs_dq_rad"]
                and candidate["sigma_rel_error"] <= speed["tolerance"]["sigma_rel_error"])

    control = sections["control"]
    assert set(control["cases"]) == {"slewing_plain", "slewing_preallocated", "settled_plain",
                                     "settled_preallocated"}
    for name, summary in control["cases"].items():
        _check_summary(summary, f"control.{name}")
    simulation = sections["simulation"]
    assert _positive(simulation["contact"]["ticks_per_s"])
    assert simulation["contact"]["carry_ticks"] > 0
    for key in ("scripted_trial", "policy_trial"):
        assert _positive(simulation[key]["realtime_factor"]), key
        assert simulation[key]["steps"] > 0
    scripted = simulation["scripted_trial"]
    assert scripted["frames"] == scripted["steps"]  # one rendered frame a step
    assert simulation["policy_trial"]["inference_events"] > 0
    collection = sections["collection"]
    assert _positive(collection["episodes_per_minute"])
    assert collection["bytes_per_episode"]["median"] > 1000

    expected_jobs = {"inference/smoke", "inference/small", "speed/smoke", "speed/small",
                     "control", "simulation", "training/smoke", "training/small", "collection",
                     "bench process"}
    assert set(report["memory_peak_rss_mb"]) == expected_jobs
    assert all(_positive(v) for v in report["memory_peak_rss_mb"].values())
    names = {g["name"]: g for g in report["goals"]}
    assert set(names) == {"batched_over_sequential/smoke", "batched_over_sequential/small",
                          "m10_median_ms/small", "m10_p90_ms/paper", "m10_roofline_ratio/paper",
                          "control_tick_us"}
    paper_goals = {"m10_p90_ms/paper", "m10_roofline_ratio/paper"}  # paper size not benched
    assert all(names[n]["met"] is None for n in paper_goals)
    assert all(isinstance(g["met"], bool) for n, g in names.items() if n not in paper_goals)
    small = sections["speed"]["small"]
    where = names["m10_median_ms/small"]["where"].removeprefix("speed.small.")
    quickest = small["float32"] if where == "float32" else small["candidates"][
        where.removeprefix("candidates.")]
    assert names["m10_median_ms/small"]["value"] == quickest["median"]
    assert quickest["median"] == min([small["float32"]["median"]] + [
        c["median"] for c in small["candidates"].values() if c["within_tolerance"]])


def test_sections_subset_runs_only_those(tmp_path: Path) -> None:
    from pact.benchmarks.suite import run

    cfg = compose("preset=smoke", f"paths.output_dir={tmp_path}", "++bench.sections=[control]",
                  "bench.repeats=2", "bench.warmup=0", "++bench.isolate=false",
                  "++bench.control_ticks=100")
    path = run(cfg)
    report = json.loads(path.read_text())
    assert set(report["sections"]) == {"control"}
    assert report["sizes"] == {}
    met = {g["name"]: g["met"] for g in report["goals"]}
    assert isinstance(met["control_tick_us"], bool)
    assert met["m10_median_ms/small"] is None  # not measured, and said so
    assert report["settings"]["isolate"] is False


def test_unknown_section_is_named() -> None:
    cfg = compose("preset=smoke", "++bench.sections=[control,gpu_magic]")
    with pytest.raises(PactError, match="gpu_magic"):
        BenchSettings.from_config(cfg)


def test_paper_size_gets_fewer_repeats() -> None:
    settings = BenchSettings.from_config(compose("bench.repeats=20", "++bench.paper_repeats=3"))
    assert settings.repeats_for("paper") == (3, 1)
    assert settings.repeats_for("small") == (20, settings.warmup)


def test_run_overrides_apply_to_its_own_size_only() -> None:
    from pact.benchmarks.sizes import size_specs

    cfg = compose("preset=small", "model.d_model=64")
    specs = size_specs(cfg, ["small", "smoke"])
    assert specs["small"]["model"]["d_model"] == 64
    assert specs["smoke"]["model"]["d_model"] == int(compose("preset=smoke").model.d_model)
    assert specs["smoke"]["camera"] == (int(compose("preset=smoke").sim.camera.height),
                                        int(compose("preset=smoke").sim.camera.width))


def test_summarise_median_and_p90() -> None:
    summary = summarise([0.001 * i for i in range(1, 11)])  # 1..10 ms
    assert summary["median"] == pytest.approx(5.5)
    assert summary["p90"] == pytest.approx(9.1)
    assert (summary["min"], summary["max"], summary["n"], summary["unit"]) == (1.0, 10.0, 10, "ms")
    with pytest.raises(ValueError):
        summarise([])


def test_time_calls_runs_warmup_then_repeats() -> None:
    calls = []
    durations = time_calls(lambda: calls.append(1), repeats=4, warmup=2)
    assert len(calls) == 6 and len(durations) == 4
    assert all(d >= 0 for d in durations)


def test_goals_met_and_missed() -> None:
    def inference(batched: float, sequential: float) -> dict:
        return {"devices": {"cpu": {"batched": {"median": batched},
                                    "batched_over_sequential": batched / sequential}}}

    def speed(float32: float, candidate_p90: float, within: bool, ratio: float) -> dict:
        return {"float32": {"median": float32, "p90": float32},
                "candidates": {"int8_dynamic": {"median": candidate_p90, "p90": candidate_p90,
                                                "within_tolerance": within,
                                                "roofline_ratio": 1.6}},
                "roofline": {"roofline_ratio": ratio}}

    sections = {"inference": {"small": inference(40.0, 100.0), "smoke": inference(2.0, 10.0)},
                "speed": {"small": speed(25.0, 10.0, True, 1.2),
                          "paper": speed(290.0, 100.0, False, 1.4)},
                "control": {"worst_median_us": 4.0}}
    found = {g["name"]: g for g in goals(sections)}
    assert {name: g["met"] for name, g in found.items()} == {
        "batched_over_sequential/small": False, "batched_over_sequential/smoke": True,
        "m10_median_ms/small": True, "m10_p90_ms/paper": False,
        "m10_roofline_ratio/paper": True, "control_tick_us": True}
    assert found["m10_median_ms/small"]["value"] == 10.0  # its candidate is within tolerance
    # a candidate out of tolerance never counts, however fast
    assert found["m10_p90_ms/paper"]["value"] == 290.0
    sections["speed"]["paper"]["candidates"]["int8_dynamic"]["within_tolerance"] = True
    found = {g["name"]: g for g in goals(sections)}
    assert found["m10_p90_ms/paper"]["value"] == 100.0
    # the roofline goal follows the pass the latency goal counts (here 1.6 > 1.5: missed)
    assert found["m10_roofline_ratio/paper"]["value"] == 1.6
    assert found["m10_roofline_ratio/paper"]["met"] is False
    # the small goal counts the fastest pass within tolerance too
    sections["speed"]["small"]["candidates"]["int8_dynamic"]["within_tolerance"] = False
    small = {g["name"]: g for g in goals(sections)}["m10_median_ms/small"]
    assert small["value"] == 25.0 and small["met"] is False
    assert {g["name"]: g["met"] for g in goals({})} == {
        "m10_median_ms/small": None, "m10_p90_ms/paper": None, "m10_roofline_ratio/paper": None,
        "control_tick_us": None}


def test_multiply_adds_are_counted_in_inference_mode() -> None:
    import torch

    from pact.benchmarks.speed import pass_multiply_adds

    layer, x = torch.nn.Linear(4, 3), torch.ones(5, 4)

    def call() -> None:
        with torch.inference_mode():
            layer(x)

    assert pass_multiply_adds(call) == 5 * 4 * 3


def test_tables_command_line_names_no_machine_path() -> None:
    from pact.benchmarks.suite import command_line

    assert command_line(["preset=small", "bench.speed_policy=/home/me/outputs/policy",
                         "paths.output_dir=/tmp/x", "bench.tables_md=docs/results/performance.md",
                         "bench.sizes=[small,paper]"]) == (
        "python -m pact.bench preset=small bench.speed_policy=<path> bench.sizes=[small,paper]")


def test_tables_block_is_rewritten_and_only_it(tmp_path: Path) -> None:
    from pact.benchmarks.table import TABLES_BEGIN, TABLES_END, write_tables_block

    report = {"commit": "abc1234", "created": "2026-12-24T00:00:00+00:00",
              "machine": {"cpu_model": "CPU", "cpu_count": 2, "torch_threads": 1,
                          "torch_version": "2.13.0", "load_average_1min": 0.5},
              "sections": {"control": {"cases": {"settled_plain": {
                  "median": 3.0, "p90": 4.0, "unit": "us"}},
                  "observe_per_inference": {"median": 1.0, "p90": 2.0, "unit": "us"}}},
              "memory_peak_rss_mb": {"control": 100.0}, "goals": []}
    doc = tmp_path / "performance.md"
    doc.write_text(f"# top\n{TABLES_BEGIN}\nold table\n{TABLES_END}\n## after\n")
    write_tables_block(str(doc), report, "python -m pact.bench")
    text = doc.read_text()
    assert text.startswith("# top\n") and text.endswith(f"{TABLES_END}\n## after\n")
    assert "old table" not in text
    assert "| control | tick + impedance law, settled_plain | 3 |" in text
    assert "`python -m pact.bench` at commit abc1234" in text
    write_tables_block(str(doc), report, "python -m pact.bench")
    assert doc.read_text() == text  # idempotent
    # a figure's own | never splits its markdown cell
    report["sections"]["control"]["cases"] = {"a |b| c": {"median": 1.0, "p90": 2.0, "unit": "us"}}
    write_tables_block(str(doc), report, "python -m pact.bench")
    assert "| control | tick + impedance law, a \\|b\\| c | 1 | 2 | us |" in doc.read_text()
    bare = tmp_path / "NOTES.md"
    bare.write_text("no markers\n")
    with pytest.raises(PactError, match="NOTES.md"):
        write_tables_block(str(bare), report, "python -m pact.bench")
    assert bare.read_text() == "no markers\n"  # nothing lost


@pytest.mark.slow
@pytest.mark.xdist_group("franky_sim")  # its fixed port: tests/robot/robot_test_utils.py
def test_bridge_section_times_the_reference_against_franky_sim(tmp_path: Path) -> None:
    """The bridge section runs the real bridge twice (quiet, beside a training) and reports the
    tick lateness it read from each trial's timing file, with its goals."""
    pytest.importorskip("franky_sim")
    from pact.benchmarks.suite import run

    cfg = compose("preset=smoke", f"paths.output_dir={tmp_path}", "++bench.sections=[bridge]",
                  "++bench.isolate=false", "++bench.bridge_seconds=3",
                  "++bench.bridge_trainings=1", "++bench.bridge_settle_s=5")
    report = json.loads(run(cfg).read_text())
    bridge = report["sections"]["bridge"]
    for name in ("quiet", "beside_1_trainings"):
        trial = bridge[name]
        assert "error" not in trial, trial
        assert trial["tick_late_ms"]["max"] >= trial["tick_late_ms"]["p99"] >= 0
        assert trial["reference_gap_wall_ms"]["median"] > 0
        assert 0 < trial["robot_clock_per_wall"] < 2
        assert trial["events"]["inference"] > 0
    met = {g["name"]: g["met"] for g in report["goals"]}
    assert isinstance(met["bridge_tick_late_p99_ms/quiet"], bool)
