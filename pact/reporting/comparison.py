"""A sweep's runs against one reference condition (issue 17): paired McNemar, failures, timing.

A run is paired with the reference run (``exp`` = ``report.reference``) whose other swept keys
have the same values (the same partner population, say), trial for trial by partner seed. The
grouped plot draws success against one swept key (the partner population) with one line per
condition, Wilson 95 % bars.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from pact.common.results import mcnemar_exact, paired_discordance
from pact.reporting.figures import plt, save_figure
from pact.reporting.stats import format_interval, wilson_interval

CONDITION_KEY = "exp"  # the swept key naming the condition (+exp=...)


def condition_of(run) -> str:
    """A sweep run's condition: its ``+exp`` value (the job's name without one)."""
    return str(run.overrides.get(CONDITION_KEY, run.name))


def _group_key(run, swept: list[str]) -> tuple:
    return tuple((k, repr(run.overrides.get(k))) for k in swept if k != CONDITION_KEY)


def reference_runs(runs: list, swept: list[str], reference: str) -> dict[str, Any]:
    """{run name: its reference run} for every run that has one (the reference runs left out):
    the run of condition ``reference`` with the same other swept values."""
    references = {_group_key(r, swept): r for r in runs
                  if r.overrides.get(CONDITION_KEY) == reference}
    pairs = {run.name: references.get(_group_key(run, swept)) for run in runs}
    return {name: ref for name, ref in pairs.items() if ref is not None and ref.name != name}


def paired_tests(runs: list, swept: list[str], reference: str) -> dict[str, dict[str, Any]]:
    """{run name: {reference run, only_reference, only_this, pairs, p}} for every run that has a
    reference partner (the reference runs themselves are left out)."""
    references = reference_runs(runs, swept, reference)
    tests = {}
    for run in runs:
        ref = references.get(run.name)
        if ref is None:
            continue
        only_ref, only_run, pairs = paired_discordance(ref.run.trials, run.run.trials)
        tests[run.name] = {"reference": ref.name, "only_reference": only_ref,
                           "only_this": only_run, "pairs": pairs,
                           "p": mcnemar_exact(only_ref, only_run)}
    return tests


def paired_with_sweep(runs: list, others: list) -> dict[str, dict[str, Any]]:
    """{run name: that run against its namesake in another sweep of the same jobs (a variant:
    the same population and condition, another setting), trial for trial by partner seed}."""
    by_name = {o.name: o for o in others if o.run is not None}
    out = {}
    for run in runs:
        other = by_name.get(run.name)
        if other is None:
            continue
        only_other, only_this, pairs = paired_discordance(other.run.trials, run.run.trials)
        out[run.name] = {"successes": run.summary.total.successes,
                         "trials": run.summary.total.trials,
                         "other_successes": other.summary.total.successes,
                         "other_trials": other.summary.total.trials,
                         "only_other": only_other, "only_this": only_this, "pairs": pairs,
                         "p": mcnemar_exact(only_other, only_this),
                         "other_median_inference_ms": median_inference_ms(other)}
    return out


def pooled_by_condition(runs: list, tests: dict[str, dict[str, Any]]
                        ) -> dict[str, dict[str, Any]]:
    """{condition: successes, trials, rate, wilson95, and the paired test pooled over its runs}.

    Pooling sums each run's discordant pairs against its own reference run (the same partner
    population, the same seeds), so the pooled exact McNemar test counts every trial pair once;
    None for the reference condition itself.
    """
    pooled: dict[str, dict[str, Any]] = {}
    for run in runs:
        condition = condition_of(run)
        entry = pooled.setdefault(condition, {"successes": 0, "trials": 0, "runs": 0,
                                              "paired": None})
        entry["successes"] += run.summary.total.successes
        entry["trials"] += run.summary.total.trials
        entry["runs"] += 1
        test = tests.get(run.name)
        if test is not None:
            paired = entry["paired"] or {"only_reference": 0, "only_this": 0, "pairs": 0}
            for key in paired:
                paired[key] += test[key]
            entry["paired"] = paired
    for entry in pooled.values():
        entry["rate"] = entry["successes"] / entry["trials"] if entry["trials"] else float("nan")
        entry["wilson95"] = list(wilson_interval(entry["successes"], entry["trials"]))
        if entry["paired"] is not None:
            entry["paired"]["p"] = mcnemar_exact(entry["paired"]["only_reference"],
                                                 entry["paired"]["only_this"])
    return pooled


def condition_matrix(runs: list, x_key: str, tests: dict[str, dict[str, Any]],
                     pooled: dict[str, dict[str, Any]]) -> tuple[list[str], list[list[str]]]:
    """(columns, rows) of one row per condition, one column per value of ``x_key`` (the partner
    population): successes / trials and the paired test against the reference, then the
    condition's ``pooled_by_condition`` entry."""
    xs = list(dict.fromkeys(str(r.overrides.get(x_key)) for r in runs))
    cells: dict[str, dict[str, str]] = defaultdict(dict)
    for run in runs:
        total = run.summary.total
        text = f"{total.successes}/{total.trials}"
        if run.name in tests:
            text += f" ({paired_text(tests[run.name])})"
        cells[condition_of(run)][str(run.overrides.get(x_key))] = text
    rows = []
    for condition, by_x in cells.items():
        entry = pooled[condition]
        text = (f"{entry['successes']}/{entry['trials']} = {entry['rate']:.2f} "
                f"{format_interval(entry['wilson95'])}")
        if entry["paired"] is not None:
            text += f" ({paired_text(entry['paired'])})"
        rows.append([condition, *(by_x.get(x, "-") for x in xs), text])
    return [CONDITION_KEY, *xs, "pooled (Wilson 95 %; only this / only reference, McNemar p)"], rows


def paired_text(test: dict[str, Any] | None) -> str:
    if test is None:
        return "-"
    return f"{test['only_this']} / {test['only_reference']}, p = {test['p']:.3g}"


def failure_text(reasons: dict[str, int]) -> str:
    return ", ".join(f"{k} {v}" for k, v in sorted(reasons.items(), key=lambda kv: -kv[1])) or "-"


def pooled_rate_with_error_bars(runs) -> tuple[float, float, float]:
    """(success rate, distance down to, distance up to its Wilson 95 % bound) of ``runs``'
    trials pooled: a plotted point with its asymmetric error bars."""
    successes = sum(r.summary.total.successes for r in runs)
    trials = sum(r.summary.total.trials for r in runs)
    lo, hi = wilson_interval(successes, trials)
    return successes / trials, successes / trials - lo, hi - successes / trials


def median_time_to_target_of_successes(run) -> float | None:
    """Median over the run's successful trials of their time to target (s, from the partner's
    onset to the first reach: ``sim.task.time_to_target_s``, each trial's
    ``details["measures"]``); None where no successful trial has one (results written before
    the measures, issue 29, have none: a trial's ``details["first_reach_at_s"]``, s after its
    start, is another idea and never stands in)."""
    times = [(t.details.get("measures") or {}).get("time_to_target_s")
             for t in run.run.trials if t.success]
    times = [float(x) for x in times if x is not None and np.isfinite(float(x))]
    return float(np.median(times)) if times else None


def median_inference_ms(run) -> float | None:
    """The median in-loop inference time (ms) over the run's trials: what its signal costs
    (M samples, N members, one sample), measured under the eval's own worker load."""
    return (run.run.data.get("inference_latency_ms") or {}).get("median")


def plot_grouped(runs: list, x_key: str, path: Path) -> Path:
    """Success against ``x_key`` (the partner population), one line per condition."""
    lines: dict[str, dict[Any, list]] = defaultdict(lambda: defaultdict(list))
    for run in runs:
        lines[str(run.overrides.get(CONDITION_KEY, run.name))][
            str(run.overrides.get(x_key))].append(run)
    xs = list(dict.fromkeys(str(r.overrides.get(x_key)) for r in runs))
    fig, ax = plt.subplots(figsize=(1.6 * len(xs) + 5, 4.5), layout="constrained")
    width = 0.6 / max(len(lines), 1)
    for i, (condition, by_x) in enumerate(lines.items()):
        rate, low, high, pos = [], [], [], []
        for j, x in enumerate(xs):
            if x not in by_x:
                continue
            point, below, above = pooled_rate_with_error_bars(by_x[x])
            rate.append(point)
            low.append(below)
            high.append(above)
            pos.append(j - 0.3 + width * (i + 0.5))
        ax.errorbar(pos, rate, yerr=[low, high], fmt="o-", capsize=3, label=condition)
    ax.set_xticks(range(len(xs)), xs)
    ax.set_xlabel(x_key)
    ax.set_ylabel("success rate (Wilson 95 %)")
    ax.set_ylim(-0.05, 1.05)
    ax.legend(fontsize=8, ncol=2)
    ax.set_title(f"success against {x_key}, per condition")
    return save_figure(fig, path)
