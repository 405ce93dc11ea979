"""Paired tests on the outcome measures (issue 29), pooled per condition over a sweep's runs.

Every condition's trials are paired with the reference condition's trial of the same partner
population and seed (the runs ``comparison.paired_tests`` pairs), and for each measure of
``pact.reporting.measures.MEASURES`` the report gives, over the pairs where both trials have it:

- the medians (and inter-quartile ranges) of the condition and of the reference;
- the paired differences d = this - reference: mean with a normal 95 % interval, median;
- Wilcoxon's signed-rank test on d (zeros dropped, average ranks for ties, the normal
  approximation with the tie correction: n >= 20 pairs here), two-sided p;
- effect sizes: Cohen's d_z = mean(d) / sd(d) and the matched-pairs rank-biserial correlation
  r = (W+ - W-) / (W+ + W-).

Success gets the paired difference of rates, (only this - only reference) / pairs, with its
Wald interval for paired proportions, beside the exact McNemar p the sweep report gives.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from pact.reporting.measures import MEASURES


def wilcoxon_signed_rank(differences: np.ndarray) -> dict[str, float]:
    """Two-sided signed-rank test of the paired differences (module docstring)."""
    d = np.asarray(differences, dtype=float)
    d = d[d != 0.0]
    n = d.size
    if n == 0:
        return {"n": 0, "w_plus": 0.0, "w_minus": 0.0, "p": 1.0, "rank_biserial": 0.0}
    magnitude = np.abs(d)
    order = np.argsort(magnitude, kind="mergesort")
    ranks = np.empty(n)
    sorted_values = magnitude[order]
    i = 0
    tie_term = 0.0
    while i < n:  # average ranks over ties
        j = i
        while j + 1 < n and sorted_values[j + 1] == sorted_values[i]:
            j += 1
        ranks[order[i:j + 1]] = 0.5 * (i + j) + 1.0
        t = j - i + 1
        tie_term += t ** 3 - t
        i = j + 1
    w_plus = float(ranks[d > 0].sum())
    w_minus = float(ranks[d < 0].sum())
    mean = n * (n + 1) / 4.0
    variance = n * (n + 1) * (2 * n + 1) / 24.0 - tie_term / 48.0
    z = (w_plus - mean) / math.sqrt(variance) if variance > 0 else 0.0
    return {"n": int(n), "w_plus": w_plus, "w_minus": w_minus,
            "p": float(math.erfc(abs(z) / math.sqrt(2.0))),
            "rank_biserial": (w_plus - w_minus) / (w_plus + w_minus)}


def _quartiles(values: np.ndarray) -> list[float]:
    return [float(np.percentile(values, q)) for q in (25, 50, 75)]


def paired_measure(pairs: list[tuple[float, float]]) -> dict[str, Any] | None:
    """The module docstring's statistics for (this, reference) values; None under 2 pairs."""
    if len(pairs) < 2:
        return None
    this, reference = (np.array(v, dtype=float) for v in zip(*pairs, strict=True))
    d = this - reference
    sd = float(np.std(d, ddof=1))
    half = 1.96 * sd / math.sqrt(d.size)
    mean = float(np.mean(d))
    test = wilcoxon_signed_rank(d)
    return {"pairs": int(d.size), "this_quartiles": _quartiles(this),
            "reference_quartiles": _quartiles(reference), "mean_difference": mean,
            "ci95": [mean - half, mean + half], "median_difference": float(np.median(d)),
            "wilcoxon_p": test["p"], "cohen_dz": mean / sd if sd > 0 else 0.0,
            "rank_biserial": test["rank_biserial"]}


def _measure(trial, name: str) -> float | None:
    value = (trial.details or {}).get("measures", {}).get(name)
    return float(value) if value is not None and math.isfinite(float(value)) else None


def condition_measures(runs: list, tests: dict[str, dict[str, Any]], condition_of
                       ) -> dict[str, dict[str, Any]]:
    """{condition: {"quartiles": {measure: [q1, median, q3]}, "paired": {measure: stats},
    "success_difference": {...}}}; ``tests``: the sweep's run -> reference pairing, and
    ``condition_of(run)`` the run's condition. The reference condition has no "paired"."""
    by_name = {r.name: r for r in runs}
    out: dict[str, dict[str, Any]] = {}
    values: dict[str, dict[str, list[float]]] = {}
    pairs: dict[str, dict[str, list[tuple[float, float]]]] = {}
    counts: dict[str, list[int]] = {}
    for run in runs:
        condition = condition_of(run)
        for trial in run.run.trials:
            for name in MEASURES:
                value = _measure(trial, name)
                if value is not None:
                    values.setdefault(condition, {}).setdefault(name, []).append(value)
        test = tests.get(run.name)
        if test is None:
            continue
        reference = {t.seed: t for t in by_name[test["reference"]].run.trials}
        tally = counts.setdefault(condition, [0, 0, 0])
        tally[0] += test["only_this"]
        tally[1] += test["only_reference"]
        tally[2] += test["pairs"]
        for trial in run.run.trials:
            partner = reference.get(trial.seed)
            if partner is None:
                continue
            for name in MEASURES:
                a, b = _measure(trial, name), _measure(partner, name)
                if a is not None and b is not None:
                    pairs.setdefault(condition, {}).setdefault(name, []).append((a, b))
    for condition, by_measure in values.items():
        entry = {"quartiles": {n: _quartiles(np.array(v)) for n, v in by_measure.items()}}
        if condition in pairs or condition in counts:
            entry["paired"] = {n: paired_measure(p) for n, p in pairs.get(condition, {}).items()}
            only_this, only_reference, n = counts.get(condition, [0, 0, 0])
            entry["success_difference"] = _rate_difference(only_this, only_reference, n)
        out[condition] = entry
    return out


def _rate_difference(only_this: int, only_reference: int, pairs: int) -> dict[str, Any]:
    """(only this - only reference) / pairs with the Wald interval for paired proportions."""
    if pairs == 0:
        return {"difference": float("nan"), "ci95": [float("nan")] * 2, "pairs": 0}
    diff = (only_this - only_reference) / pairs
    se = math.sqrt(max(only_this + only_reference - (only_this - only_reference) ** 2 / pairs,
                       0.0)) / pairs
    return {"difference": diff, "ci95": [diff - 1.96 * se, diff + 1.96 * se], "pairs": pairs}


def measures_table(measures: dict[str, dict[str, Any]], reference: str
                   ) -> tuple[list[str], list[list[str]]]:
    """(columns, rows): one row per (condition, measure): median [IQR], and against the
    reference the median paired difference, mean with 95 % interval, Wilcoxon p, d_z."""
    columns = ["condition", "measure", "median [IQR]",
               f"vs {reference}: median diff", "mean diff [95 %]", "Wilcoxon p", "d_z"]
    rows = []
    for condition, entry in measures.items():
        for name, (label, unit) in MEASURES.items():
            q = entry["quartiles"].get(name)
            if q is None:
                continue
            stats = (entry.get("paired") or {}).get(name)
            cells = [condition, f"{label} ({unit})", f"{q[1]:.3g} [{q[0]:.3g}, {q[2]:.3g}]"]
            if stats is None:
                cells += ["-", "-", "-", "-"]
            else:
                lo, hi = stats["ci95"]
                cells += [f"{stats['median_difference']:+.3g}",
                          f"{stats['mean_difference']:+.3g} [{lo:+.3g}, {hi:+.3g}]",
                          f"{stats['wilcoxon_p']:.2g}", f"{stats['cohen_dz']:+.2f}"]
            rows.append(cells)
    return columns, rows
