"""The README's main job at the smoke preset, end to end, from an empty output directory.

One run of the whole pipeline (collect -> train x2 -> calibrate -> eval x3 -> report) through the
real CLI, then a second run that must skip every stage. The report's table is checked against the
results.json files it was built from, and every figure is opened.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

# A module-scoped fixture: under pytest-xdist its tests share one worker, so it is built
# once (jobs/test.sh: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("test_pipeline_smoke")

ROOT = Path(__file__).resolve().parents[2]
FIGURES = ["latent_variance", "sampled_chunks", "sigma_vs_phase", "calibration",
           *(f"trial_traces_{d}" for d in ("right", "forward", "left", "backward"))]
CONDITIONS = {"Proposed": "proposed", "Ablation": "ablation", "FACTR": "factr"}
COLUMNS = ["forward", "backward", "left", "right"]


def pipeline(out: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "WANDB_MODE": "offline", "MPLBACKEND": "Agg"}
    return subprocess.run(
        [sys.executable, "-m", "pact.pipeline", "preset=smoke", f"paths.output_dir={out}"],
        cwd=ROOT, capture_output=True, text=True, env=env, timeout=900,
    )


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory) -> tuple[Path, subprocess.CompletedProcess]:
    out = tmp_path_factory.mktemp("pipeline")
    return out, pipeline(out)


def test_pipeline_produces_report_and_figures(smoke_run) -> None:
    out, result = smoke_run
    assert result.returncode == 0, result.stderr[-3000:]
    report_dir = out / "report" / "smoke"
    assert (report_dir / "report.md").is_file()
    for name in FIGURES:
        image = cv2.imread(str(report_dir / f"{name}.png"))
        assert image is not None, f"{name}.png missing or unreadable"
        assert image.shape[0] >= 300 and image.shape[1] >= 400, (name, image.shape)
        assert (report_dir / f"{name}.png").stat().st_size > 10_000, name
    videos = sorted((report_dir / "videos").glob("*.mp4"))
    assert len(videos) == 12  # 3 conditions x 4 directions
    capture = cv2.VideoCapture(str(videos[0]))
    assert capture.read()[0]
    # wandb ran offline: one run directory per logged stage, nothing waited on the network.
    assert list((out / "logs").rglob("offline-run-*"))


def test_report_table_matches_results(smoke_run) -> None:
    out, result = smoke_run
    assert result.returncode == 0, result.stderr[-3000:]
    text = (out / "report" / "smoke" / "report.md").read_text()
    for label, exp in CONDITIONS.items():
        results = json.loads((out / "runs" / "smoke" / f"eval_{exp}" / "results.json").read_text())
        row = re.search(rf"^\| {label} \| sim \| (.+) \|$", text, re.MULTILINE)
        assert row, f"no sim row for {label}"
        cells = [c.strip() for c in row.group(1).split("|")]
        for column, cell in zip(COLUMNS, cells[:4], strict=True):
            block = results["by_direction"][column]
            assert cell == f"{block['successes']}/{block['trials']}", (label, column)
        assert cells[4] == f"{results['average']['rate']:.2f}"
        # Every condition met the same partners.
        assert [t["seed"] for t in results["trials"]] == list(range(100000, 100004))
        # The defaults (controller.inference_runtime=auto): OpenVINO, chosen and recorded
        assert results["inference_runtime"] == "openvino", exp
        assert "within" in results["inference_runtime_choice"]
    run = json.loads((out / "runs" / "smoke" / "train_proposed" / "run.json").read_text())
    from pact.training.precision import resolve_precision

    assert (run["config"]["trainer"]["precision"], run["config"]["trainer"]["attention_kernel"]
            ) == resolve_precision("auto", "auto", "cpu")  # trainer.precision=auto, resolved


def test_second_run_skips_every_stage(smoke_run) -> None:
    out, first = smoke_run
    assert first.returncode == 0, first.stderr[-3000:]
    second = pipeline(out)
    assert second.returncode == 0, second.stderr[-3000:]
    rows = re.findall(r"│ (\w+)\s+│ ([^│]+?)\s+│", second.stdout)
    statuses = {stage: status for stage, status in rows}
    assert len(statuses) == 8, second.stdout
    assert all(s == "skipped (up to date)" for s in statuses.values()), statuses
