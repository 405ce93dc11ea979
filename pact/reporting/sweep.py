"""``build_sweep_report(cfg, sweep_dir)``: one table and one plot for a Hydra eval multirun.

A Hydra multirun directory holds one sub-directory per job; each job directory has
``.hydra/overrides.yaml`` (the job's command-line overrides) and the eval's ``results.json``
(directly in it, or in exactly one folder below it). Output:
``${paths.report_dir}/sweep_<name of sweep_dir>/`` with sweep.md, sweep.json and sweep.png.
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from omegaconf import DictConfig, OmegaConf

from pact.common.errors import PactError
from pact.common.layout import RESULTS_NAME, SWEEP_JSON_NAME, SWEEP_MD_NAME
from pact.common.utils import atomic_write_json, atomic_write_text, git_commit
from pact.config.stages import ReportConfig
from pact.reporting import comparison, measure_tests, outcome_classes, tables
from pact.reporting.fig5 import fig5_bands, plot_fig5
from pact.reporting.figures import plt, save_figure
from pact.reporting.inputs import EvalRun, load_results
from pact.reporting.markdown import render_table
from pact.reporting.stats import format_interval
from sim.task import GRIP_LOSS

# the harness's peak (any joint, every 2 ms tick, the whole trial), not the measures' j2/4/6 one
MEAN_PEAK_TORQUE_COLUMN = "mean peak abs(tau_ext), any joint (N m)"
MEDIAN_TIME_TO_TARGET_COLUMN = "median time to target, successes (s, onset to first reach)"


@dataclass
class SweepRun:
    name: str  # the job directory's name
    directory: Path
    overrides: dict[str, Any]  # key -> value (YAML-typed: numbers stay numbers)
    run: EvalRun | None  # None when the job left no results.json (it failed or is running)

    @property
    def summary(self) -> tables.ConditionSummary:
        assert self.run is not None
        return tables.summarise_run(self.run)


def parse_overrides(path: Path) -> dict[str, Any]:
    """``.hydra/overrides.yaml`` (a YAML list of 'key=value') -> {key: value}."""
    try:
        items = yaml.safe_load(path.read_text())
    except yaml.YAMLError as err:
        raise PactError(f"{path}: not valid YAML ({err})") from None
    if items is None:
        return {}
    if not isinstance(items, list):
        raise PactError(f"{path}: expected a list of 'key=value' overrides, got {items!r}")
    overrides = {}
    for item in items:
        if not isinstance(item, str) or "=" not in item:
            raise PactError(f"{path}: override {item!r} is not of the form key=value")
        key, value = item.split("=", 1)
        key = key.lstrip("+~")  # +key=, ++key=, ~key= all name the same key
        try:
            overrides[key] = yaml.safe_load(value)
        except yaml.YAMLError:
            overrides[key] = value
    return overrides


def _job_results(job_dir: Path) -> Path | None:
    direct = job_dir / RESULTS_NAME
    if direct.is_file():
        return direct
    found = sorted(p for p in job_dir.rglob(RESULTS_NAME) if ".hydra" not in p.parts)
    if len(found) > 1:
        raise PactError(f"{job_dir}: several results.json below this sweep job "
                        f"({', '.join(str(p.relative_to(job_dir)) for p in found)}); expected one")
    return found[0] if found else None


def find_sweep_runs(sweep_dir: Path) -> list[SweepRun]:
    """Every job directory of a multirun (found by its .hydra/overrides.yaml), in name order."""
    jobs = sorted({p.parent.parent for p in sweep_dir.rglob(".hydra/overrides.yaml")})
    runs = []
    for job in jobs:
        results = _job_results(job)
        runs.append(SweepRun(
            name=str(job.relative_to(sweep_dir)) if job != sweep_dir else job.name,
            directory=job,
            overrides=parse_overrides(job / ".hydra" / "overrides.yaml"),
            run=load_results(results) if results else None,
        ))
    return runs


def swept_keys(runs: list[SweepRun]) -> tuple[list[str], dict[str, Any]]:
    """Keys whose value differs between runs (in first-seen order), and the fixed ones."""
    keys: list[str] = []
    for r in runs:
        keys += [k for k in r.overrides if k not in keys]
    swept, fixed = [], {}
    for key in keys:
        values = {repr(r.overrides.get(key)) for r in runs}
        if len(values) > 1:
            swept.append(key)
        else:
            fixed[key] = runs[0].overrides.get(key)
    return swept, fixed


def build_sweep_report(cfg: DictConfig, sweep_dir: str | Path) -> Path:
    """Aggregate an eval multirun; returns the path of sweep.md."""
    sweep_dir = Path(str(sweep_dir)).expanduser().resolve()
    if not sweep_dir.is_dir():
        raise PactError(f"report.sweep={str(sweep_dir)!r}: no such directory")
    runs = find_sweep_runs(sweep_dir)
    if not runs:
        raise PactError(f"{sweep_dir}: no sweep jobs found (expected sub-directories with "
                        ".hydra/overrides.yaml, as `python -m pact.eval -m ...` writes)")
    done = [r for r in runs if r.run is not None]
    if not done:
        raise PactError(f"{sweep_dir}: none of the {len(runs)} sweep jobs has a results.json")
    out_dir = Path(str(cfg.paths.report_dir)).expanduser().resolve() / f"sweep_{sweep_dir.name}"
    out_dir.mkdir(parents=True, exist_ok=True)
    swept, fixed = swept_keys(done)
    directions = tables.ordered_directions([r.summary for r in done])

    reference = str(OmegaConf.select(cfg, "report.reference", default=ReportConfig.reference)
                    or "")
    tests = comparison.paired_tests(done, swept, reference) if reference else {}
    columns = ["Run", *swept, *(d.capitalize() for d in directions), "Avg. rate", "Wilson 95 %",
               MEAN_PEAK_TORQUE_COLUMN, MEDIAN_TIME_TO_TARGET_COLUMN,
               "median inference (ms)", "failures", "grip loss"]
    per_threshold = outcome_classes.sensitivity(done, swept, reference)
    if per_threshold:
        columns.append("success with unintended motion at")
    if tests:
        columns.append(f"vs {reference}: only this / only it, McNemar p")
    rows = []
    for r in done:
        s = r.summary
        time_to_target = comparison.median_time_to_target_of_successes(r)
        inference_ms = comparison.median_inference_ms(r)
        rows.append([r.name, *(str(r.overrides.get(k, "-")) for k in swept),
                     *(s.by_direction[d].fraction() if d in s.by_direction else "-"
                       for d in directions),
                     f"{s.total.rate:.2f}", format_interval(s.total.wilson95),
                     "n/a" if s.mean_peak_torque is None else f"{s.mean_peak_torque:.2f}",
                     "n/a" if time_to_target is None else f"{time_to_target:.2f}",
                     "n/a" if inference_ms is None else f"{inference_ms:.1f}",
                     comparison.failure_text({k: v for k, v in s.failure_reasons.items()
                                              if k not in GRIP_LOSS}),
                     str(outcome_classes.class_counts(r.run.trials)["grip_loss"]),
                     *([outcome_classes.sensitivity_text(per_threshold.get(r.name))]
                       if per_threshold else []),
                     *([comparison.paired_text(tests.get(r.name))] if tests else [])])
    plot_path = plot_sweep(done, swept, out_dir / "sweep.png")
    others = [k for k in swept if k != comparison.CONDITION_KEY]
    by_condition = comparison.CONDITION_KEY in swept and len(others) == 1
    grouped = (comparison.plot_grouped(done, others[0], out_dir / "sweep_by_condition.png")
               if by_condition else None)
    pooled = comparison.pooled_by_condition(done, tests)
    matrix = comparison.condition_matrix(done, others[0], tests, pooled) if by_condition else None
    measures = measure_tests.condition_measures(done, tests, comparison.condition_of)
    for condition, entry in measures.items():  # the paired rate difference beside McNemar's p
        if condition in pooled and "success_difference" in entry:
            pooled[condition]["success_difference"] = entry["success_difference"]
    for condition, entry in outcome_classes.pooled(done, per_threshold).items():  # v4's columns
        pooled[condition].update(entry if per_threshold else
                                 {"failure_classes": entry["failure_classes"]})
    conditions: dict[str, list] = {reference: []} if reference else {}  # the reference first
    for r in done:
        conditions.setdefault(comparison.condition_of(r), []).append(r.run)
    conditions = {c: runs for c, runs in conditions.items() if runs}
    fig5 = plot_fig5(fig5_bands(conditions), out_dir / "sweep_fig5.png")
    paired_with = OmegaConf.select(cfg, "report.paired_with", default=None)
    variant = _paired_with(done, paired_with) if paired_with else None

    text = [f"# Sweep report: `{sweep_dir}`", "",
            f"{len(done)} of {len(runs)} jobs have results.", ""]
    failed = [r.name for r in runs if r.run is None]
    if failed:
        text += ["Jobs without results.json (failed or unfinished): " + ", ".join(failed), ""]
    if fixed:
        text += ["Fixed overrides: " + ", ".join(f"`{k}={v}`" for k, v in fixed.items()), ""]
    text += [render_table(columns, rows), "",
             "Each plot point pools every run with that value of the key (marginal over the "
             "other swept keys); error bars are Wilson 95 % intervals.", "",
             f"![success and peak torque against each swept key]({plot_path.name})", "",
             *([f"![success against {others[0]}, per condition]({grouped.name})", ""]
               if grouped else []),
             *([f"Each condition against {others[0]}, then pooled over it (the pooled test "
                "sums each run's discordant pairs with its own reference run):", "",
                render_table(*matrix), ""] if matrix else []),
             *([f"Paired tests: each run against the `{reference}` run with the same "
                f"{', '.join(others) or 'settings'}, trial for trial by partner seed (exact "
                "McNemar on the discordant pairs).", ""] if tests else []),
             *(_measures_text(measures, reference) if measures else []),
             *(_paired_with_text(variant, paired_with) if variant else []),
             *([f"![Fig. 5 over trials: |tau_ext| at joints 2, 4, 6]({fig5.name})", ""]
               if fig5 else []),
             f"commit `{git_commit()}`", ""]
    report_path = out_dir / SWEEP_MD_NAME
    atomic_write_text(report_path, "\n".join(text))
    atomic_write_json(out_dir / SWEEP_JSON_NAME, {
        "sweep_dir": str(sweep_dir),
        "swept_keys": swept,
        "fixed": fixed,
        "reference": reference or None,
        "runs": [{"name": r.name, "overrides": r.overrides,
                  "successes": r.summary.total.successes, "trials": r.summary.total.trials,
                  "rate": r.summary.total.rate, "wilson95": list(r.summary.total.wilson95),
                  "mean_peak_abs_external_torque": r.summary.mean_peak_torque,
                  # before: median_time_to_target_s, over s after the start (another idea)
                  "median_time_to_target_of_successes_s":
                      comparison.median_time_to_target_of_successes(r),
                  "median_inference_latency_ms": comparison.median_inference_ms(r),
                  "failure_reasons": dict(r.summary.failure_reasons),
                  "failure_classes": outcome_classes.class_counts(r.run.trials),
                  **({"successes_by_unintended_m": per_threshold[r.name],
                      "trials_outcomes": outcome_classes.trial_rows(r)}
                     if r.name in per_threshold else {}),
                  "paired_vs_reference": tests.get(r.name),
                  "config_hash": r.run.data.get("config_hash"), "commit": r.run.data.get("commit")}
                 for r in done],
        "by_condition": pooled,
        "measures_by_condition": measures,
        **({"paired_with": {"sweep_dir": str(paired_with), "runs": variant}} if variant else {}),
        "failed": failed,
        "commit": git_commit(),
    })
    _log_sweep(cfg, sweep_dir.name, columns, rows, plot_path)
    return report_path


def _paired_with(done: list[SweepRun], paired_with: str) -> dict[str, dict[str, Any]]:
    other_dir = Path(str(paired_with)).expanduser().resolve()
    if not other_dir.is_dir():
        raise PactError(f"report.paired_with={str(paired_with)!r}: no such directory")
    pairs = comparison.paired_with_sweep(done, find_sweep_runs(other_dir))
    if not pairs:
        raise PactError(f"report.paired_with={str(paired_with)!r}: no run there has the name "
                        "of a run here (population/condition)")
    return pairs


def _paired_with_text(variant: dict[str, dict[str, Any]], paired_with: str) -> list[str]:
    columns = ["Run", "there", "here", "only there / only here", "McNemar p",
               "median inference there (ms)"]
    rows = [[name, f"{t['other_successes']}/{t['other_trials']}",
             f"{t['successes']}/{t['trials']}",
             f"{t['only_other']} / {t['only_this']}", f"{t['p']:.3g}",
             "n/a" if t["other_median_inference_ms"] is None
             else f"{t['other_median_inference_ms']:.1f}"] for name, t in variant.items()]
    return [f"Each run against its namesake in `{paired_with}` (report.paired_with), trial for "
            "trial by partner seed (exact McNemar on the discordant pairs):", "",
            render_table(columns, rows), ""]


def _measures_text(measures: dict[str, dict[str, Any]], reference: str) -> list[str]:
    """The outcome measures section (pact.reporting.measure_tests), pooled per condition."""
    return ["## Outcome measures, pooled per condition", "",
            "Per trial (pact/reporting/measures.py); paired with the reference run's trial of "
            "the same partner population and seed. Medians with inter-quartile ranges; the "
            "paired difference is this condition minus the reference.", "",
            render_table(*measure_tests.measures_table(measures, reference or "-")), ""]


def _sort_values(values: list[Any]) -> list[Any]:
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    return sorted(values) if numeric else values


def plot_sweep(runs: list[SweepRun], swept: list[str], path: Path) -> Path:
    """Per swept key: pooled success rate (Wilson bars) and mean peak |tau_ext| per value."""
    keys = swept or ["run"]
    fig, axes = plt.subplots(2, len(keys), figsize=(5.5 * len(keys), 8), squeeze=False,
                             layout="constrained")
    for col, key in enumerate(keys):
        groups: dict[Any, list[SweepRun]] = defaultdict(list)
        for r in runs:
            value = r.name if key == "run" else r.overrides.get(key)
            groups[value if not isinstance(value, (list, dict)) else str(value)].append(r)
        values = _sort_values(list(groups))
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
        x = np.asarray(values, float) if numeric else np.arange(len(values))
        rate, low, high, peak = [], [], [], []
        for value in values:
            point, below, above = comparison.pooled_rate_with_error_bars(groups[value])
            rate.append(point)
            low.append(below)
            high.append(above)
            peaks = [r.summary.mean_peak_torque for r in groups[value]
                     if r.summary.mean_peak_torque is not None]
            peak.append(np.mean(peaks) if peaks else np.nan)
        axes[0, col].errorbar(x, rate, yerr=[low, high], fmt="o-", capsize=4)
        axes[0, col].set_ylim(-0.05, 1.05)
        axes[0, col].set_ylabel("success rate")
        axes[0, col].set_title(key)
        axes[1, col].plot(x, peak, "s-", color="tab:red")
        axes[1, col].set_ylabel("mean peak |tau_ext|, any joint (N m)")
        axes[1, col].set_xlabel(key)
        if not numeric:
            for ax in axes[:, col]:
                ax.set_xticks(x, [str(v) for v in values], rotation=30, ha="right")
    fig.suptitle(f"Sweep over {', '.join(keys)} ({len(runs)} runs)")
    return save_figure(fig, path)


def _log_sweep(cfg: DictConfig, name: str, columns: list[str], rows: list[list[str]],
               plot_path: Path) -> None:
    if "logger" not in cfg:
        return
    from pact.common.loggers import StageLogger

    save_dir = Path(str(OmegaConf.select(cfg, "logger.dir", default=plot_path.parent)))
    logger = StageLogger(cfg, f"sweep-{name}", save_dir / f"sweep_{name}")
    try:
        logger.log_table("sweep/table", columns, rows)
        logger.log_image("sweep/plot", plot_path)
    finally:
        logger.finish()
