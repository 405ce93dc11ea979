"""The sweep report (``pact.report sweep=<multirun dir>``) on synthetic multirun outputs: the
table, the plot, the pairing of every run with the reference condition."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

import report_fakes as fakes  # noqa: E402

from pact.common.errors import PactError  # noqa: E402
from pact.reporting import build_sweep_report  # noqa: E402
from pact.reporting.figures import DPI  # noqa: E402
from pact.reporting.markdown import find_table  # noqa: E402


def _png_shape(path: Path) -> tuple[int, int]:
    import cv2

    image = cv2.imread(str(path))
    assert image is not None, path
    return image.shape[:2]


def _write_job(sweep: Path, name: str, overrides: list[str], exp_seed: int | None) -> None:
    job = sweep / name
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text("".join(f"- {o}\n" for o in overrides))
    if exp_seed is not None:
        src = fakes.write_eval_run(sweep / f"_src{name}", "proposed", seed=exp_seed).parent
        shutil.copytree(src, job / "eval_proposed")
        shutil.rmtree(sweep / f"_src{name}")


def test_sweep_report(tmp_path):
    sweep = tmp_path / "multirun" / "eval" / "2025-01-01_00-00-00"
    jobs = [("0_a", ["controller.sigma_max=0.1", "+exp=proposed", "human=v1"], 0),
            ("1_b", ["controller.sigma_max=0.2", "+exp=proposed", "human=v1"], 1),
            ("2_c", ["controller.sigma_max=0.3", "+exp=proposed", "human=v1"], None)]
    for name, overrides, seed in jobs:
        _write_job(sweep, name, overrides, seed)
    cfg = fakes.make_cfg(tmp_path, logger_kind="none")
    report = build_sweep_report(cfg, sweep)
    assert report == tmp_path / "report" / "sweep_2025-01-01_00-00-00" / "sweep.md"
    text = report.read_text()
    table = find_table(text, "Run", ["controller.sigma_max"])
    assert [r["controller.sigma_max"] for r in table] == ["0.1", "0.2"]
    assert [r["Forward"] for r in table] == ["3/3", "3/3"]
    assert table[0]["Avg. rate"] == f"{11 / 12:.2f}"
    assert "2_c" in text.split("Jobs without results.json")[1].splitlines()[0]
    assert "`exp=proposed`" in text and "`human=v1`" in text
    assert float(table[0]["mean peak abs(tau_ext), any joint (N m)"]) > 0
    plot = report.parent / "sweep.png"
    assert plot.stat().st_size > 10_000 and _png_shape(plot) == (8 * DPI, round(5.5 * DPI))
    summary = json.loads((report.parent / "sweep.json").read_text())
    assert summary["swept_keys"] == ["controller.sigma_max"]
    assert summary["runs"][1]["overrides"]["controller.sigma_max"] == 0.2


def test_sweep_without_jobs_is_an_error(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(PactError, match="no sweep jobs found"):
        build_sweep_report(fakes.make_cfg(tmp_path), tmp_path / "empty")


# ------------------------------------------------ conditions x populations (jobs/signals.sh)


def _write_comparison_job(sweep: Path, name: str, exp: str, human: str,
                          successes: list[bool], latency_ms: float = 12.5,
                          resisted: list[float] | None = None) -> None:
    job = sweep / name
    (job / ".hydra").mkdir(parents=True)
    (job / ".hydra" / "overrides.yaml").write_text(f"- +exp={exp}\n- human={human}\n")
    trials = [{"index": i, "direction": "right", "seed": 100_000 + i, "success": ok,
               "failure_reason": None if ok else "torque_limit",
               "peak_abs_external_torque": [1.0 + i] * 7, "duration_s": 14.0, "steps": 420,
               # first reach 6 s after the start; the partner's onset came 4 s before it
               "details": {"first_reach_at_s": 6.0 + i if ok else None,
                           "measures": ({"resisted_work_j": resisted[i], "time_to_target_s": None}
                                        if resisted else
                                        {"time_to_target_s": 2.0 + i if ok else None})}}
              for i, ok in enumerate(successes)]
    (job / f"eval_{exp}").mkdir()
    (job / f"eval_{exp}" / "results.json").write_text(json.dumps({
        "exp_name": exp, "config_hash": f"h-{name}", "commit": "c", "trials": trials,
        "inference_latency_ms": {"median": latency_ms, "p90": latency_ms, "count": 100}}))


def test_sweep_report_pairs_every_condition_with_the_reference_per_population(tmp_path):
    sweep = tmp_path / "multirun" / "eval" / "2025-01-02_00-00-00"
    reference = [True] * 8 + [False] * 2
    other = [False] * 6 + [True] * 4  # only the reference: 6; only the other: 2
    # jobs/signals.sh's layout: one sub-directory per population, one below it per condition
    for exp, human, outcome, latency in [
            ("proposed_closed_loop", "v2", reference, 30.0), ("force", "v2", other, 4.0),
            ("proposed_closed_loop", "gentle", other, 31.0), ("force", "gentle", other, 5.0)]:
        _write_comparison_job(sweep, f"{human}/{exp}", exp, human, outcome, latency)
    report = build_sweep_report(fakes.make_cfg(tmp_path, logger_kind="none"), sweep)
    table = {row["Run"]: row for row in find_table(report.read_text(), "Run", ["exp"])}
    column = "vs proposed_closed_loop: only this / only it, McNemar p"
    assert table["v2/force"][column] == "2 / 6, p = 0.289"  # 2 P[Bin(8, 1/2) <= 2]
    assert table["gentle/force"][column] == "0 / 0, p = 1"  # paired with gentle's own
    assert table["v2/proposed_closed_loop"][column] == "-"
    assert table["v2/force"]["failures"] == "torque_limit 6"
    # the successes' times from the onset, 2.0 ... 9.0 s (not 6.0 ... 13.0 s after the start)
    column = "median time to target, successes (s, onset to first reach)"
    assert table["v2/proposed_closed_loop"][column] == "5.50"
    assert table["v2/force"]["median inference (ms)"] == "4.0"
    assert (report.parent / "sweep_by_condition.png").stat().st_size > 10_000
    summary = json.loads((report.parent / "sweep.json").read_text())
    paired = {r["name"]: r["paired_vs_reference"] for r in summary["runs"]}
    assert paired["v2/force"]["reference"] == "v2/proposed_closed_loop"
    latency = {r["name"]: r["median_inference_latency_ms"] for r in summary["runs"]}
    assert latency["gentle/proposed_closed_loop"] == 31.0
    medians = {r["name"]: r["median_time_to_target_of_successes_s"] for r in summary["runs"]}
    assert medians["v2/proposed_closed_loop"] == 5.5
    # the per-condition matrix: one column per population, then pooled over them
    matrix = {row["exp"]: row for row in find_table(report.read_text(), "exp", ["v2", "gentle"])}
    pooled = "pooled (Wilson 95 %; only this / only reference, McNemar p)"
    assert matrix["force"]["v2"] == "4/10 (2 / 6, p = 0.289)"
    assert matrix["force"]["gentle"] == "4/10 (0 / 0, p = 1)"
    assert matrix["force"][pooled] == "8/20 = 0.40 [0.22, 0.61] (2 / 6, p = 0.289)"
    assert matrix["proposed_closed_loop"][pooled] == "12/20 = 0.60 [0.39, 0.78]"
    by_condition = summary["by_condition"]
    assert by_condition["force"]["paired"] == {"only_reference": 6, "only_this": 2, "pairs": 20,
                                               "p": pytest.approx(0.2890625)}
    assert by_condition["proposed_closed_loop"]["paired"] is None


def test_sweep_report_pairs_the_outcome_measures_pooled_over_populations(tmp_path):
    sweep = tmp_path / "multirun" / "claim"
    base = [0.1 * i for i in range(10)]
    more = [b + 0.5 + 0.01 * i for i, b in enumerate(base)]  # 0.5-0.59 J more, every pair
    for exp, human, outcome, resisted in [
            ("proposed", "v3", [True] * 10, base), ("factr", "v3", [True] * 9 + [False], more),
            ("proposed", "v3_patient", [True] * 10, base),
            ("factr", "v3_patient", [True] * 10, more)]:
        _write_comparison_job(sweep, f"{human}/{exp}", exp, human, outcome, resisted=resisted)
    cfg = fakes.make_cfg(tmp_path, logger_kind="none", reference="proposed")
    report = build_sweep_report(cfg, sweep)
    summary = json.loads((report.parent / "sweep.json").read_text())
    factr = summary["measures_by_condition"]["factr"]
    stats = factr["paired"]["resisted_work_j"]
    assert stats["pairs"] == 20  # both populations, each paired with its own reference
    assert stats["median_difference"] == pytest.approx(0.545)
    assert stats["ci95"][0] > 0.5 and stats["wilcoxon_p"] < 1e-3 and stats["rank_biserial"] == 1
    assert "time_to_target_s" not in factr["paired"]  # None in every trial: not a measure here
    assert "paired" not in summary["measures_by_condition"]["proposed"]
    assert summary["by_condition"]["factr"]["success_difference"]["difference"] == -0.05
    rows = find_table(report.read_text(), "condition", ["measure"])
    row = next(r for r in rows if r["condition"] == "factr")
    assert row["vs proposed: median diff"] == "+0.545" and row["d_z"].startswith("+")


def test_sweep_report_pairs_each_run_with_its_namesake_in_another_sweep(tmp_path):
    baseline, variant = tmp_path / "multirun" / "claim", tmp_path / "multirun" / "claim_variant"
    there = [True] * 8 + [False] * 2
    here = [False] * 3 + [True] * 7  # only there: 3 (trials 0-2); only here: 2 (trials 8-9)
    for sweep, outcome, latency in ((baseline, there, 20.0), (variant, here, 8.0)):
        for exp in ("proposed", "ablation"):
            _write_comparison_job(sweep, f"v3/{exp}", exp, "v3", outcome, latency)
    cfg = fakes.make_cfg(tmp_path, logger_kind="none", reference="proposed",
                         paired_with=str(baseline))
    report = build_sweep_report(cfg, variant)
    table = {row["Run"]: row for row in find_table(report.read_text(), "Run", ["there"])}
    assert table["v3/ablation"]["there"] == "8/10" and table["v3/ablation"]["here"] == "7/10"
    assert table["v3/ablation"]["only there / only here"] == "3 / 2"
    assert table["v3/ablation"]["McNemar p"] == "1"
    assert table["v3/proposed"]["median inference there (ms)"] == "20.0"
    summary = json.loads((report.parent / "sweep.json").read_text())
    assert summary["paired_with"]["runs"]["v3/proposed"]["only_other"] == 3
    with pytest.raises(PactError, match=r"report.paired_with=.*nowhere.*no such directory"):
        build_sweep_report(fakes.make_cfg(tmp_path, logger_kind="none",
                                          paired_with=str(tmp_path / "nowhere")), variant)
