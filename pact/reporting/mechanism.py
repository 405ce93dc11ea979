"""The mechanism gate's table, premise checks and plot (``pact.mechanism`` produces the rows).

The four premises of issue 14, each decided from the measured rows by a stated rule (never
written in), paired by partner seed across conditions:

1. ``stiff_plan_error_fails_more``: for every follower with a plan error (late, wrong-then-
   correct, still after the onset, terminal misread), the rate of physical failures
   (torque_limit, wrong_direction, left_target) at high gains exceeds that at low gains by at
   least 0.25, exact McNemar p < 0.05.
2. ``compliance_costs``: the correct follower at low gains pays a cost against high gains; the
   cost is named (the pad's sag while holding the box, its deflection while carrying, the time
   to target from the partner's onset to the first reach) with its paired mean difference and
   95 % interval; measurable when the interval lies above 0.
3. ``oracle_at_least_best_fixed``: for every follower, the phase oracle's successes >= the best
   fixed profile's.
4. ``late_follower_backward_like_others``: the correct follower 0.5 s late, at every gain
   source, succeeds backward in at least (the fewest of the other directions) - 1 trials.

Harness v4 (issue 41) reads two more, and premise 1's items also give the joint-torque stops
(torque_limit) alone at high and at low:

5. ``plan_error_can_end_trial``: every follower with a plan error fails physically (above, grip
   loss apart) in at least 0.25 of its trials at some gain source.
6. ``compliant_holds_after_misread``: for every terminal-misread follower, success at low gains
   exceeds success at high by at least 0.25, exact McNemar p < 0.05 (the paper: low stiffness
   "helped maintain the target position"); the items say which way it falls either way.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from pact.common.results import TrialResult, mcnemar_exact, paired_discordance, summarise
from pact.reporting.markdown import render_table
from pact.reporting.measures import MEASURES
from sim.task import GRIP_LOSS

# left_target (harness v3): the box reached the target and was carried off it (a misread end)
# unintended_motion (v4): more than 3 cm back or sideways after reaching (sim/task.py); grip loss
# (drop, partner_released) is the contact model's, never physical here
PHYSICAL_FAILURES = ("torque_limit", "wrong_direction", "left_target", "unintended_motion")
PLAN_ERROR_FOLLOWERS = ("late_", "wrong_", "hold_", "misread_")  # follower name prefixes
COSTS = {"pause_sag_mm": ("pad sag holding the box", 1.0, "mm"),
         "carry_deflection_mm": ("pad deflection carrying", 1.0, "mm"),
         "time_to_target_s": (MEASURES["time_to_target_s"][0], 1.0, "s")}
PEAK_FORCE = "peak_partner_force_n"  # the measures' own (pact.reporting.measures)
# metric -> the key rows written before it was renamed carry it under (peak_human_force_n: the
# same idea taken over every row, the approach and the lift included)
LEGACY_METRICS = {PEAK_FORCE: "peak_human_force_n"}


def metric(row: dict[str, Any], key: str) -> float:
    """A mechanism row's metric ``key`` (NaN where the row has none), also from rows written
    under its former name (``LEGACY_METRICS``)."""
    metrics = row["metrics"]
    value = metrics.get(key, metrics.get(LEGACY_METRICS.get(key, key)))
    return float("nan") if value is None else float(value)


def row_trial(row: dict[str, Any]) -> TrialResult:
    """The TrialResult inside one mechanism row (a trial's JSON plus condition and metrics)."""
    return TrialResult.from_json({k: v for k, v in row.items()
                                  if k not in ("condition", "metrics")}, row["condition"])


def _physical(trial: TrialResult) -> bool:
    return trial.failure_reason in PHYSICAL_FAILURES


def _paired_difference(a: list[dict], b: list[dict], key: str) -> dict[str, Any]:
    """Mean of a - b over seeds where both are finite, with a normal 95 % interval."""
    by_seed = {r["seed"]: metric(r, key) for r in b}
    diffs = np.array([metric(r, key) - by_seed[r["seed"]] for r in a
                      if r["seed"] in by_seed and math.isfinite(metric(r, key))
                      and math.isfinite(by_seed[r["seed"]])])
    if diffs.size < 2:
        return {"n": int(diffs.size), "mean": float("nan"), "ci95": [float("nan")] * 2}
    half = 1.96 * float(np.std(diffs, ddof=1)) / math.sqrt(diffs.size)
    mean = float(np.mean(diffs))
    return {"n": int(diffs.size), "mean": mean, "ci95": [mean - half, mean + half]}


def premise_checks(conditions: list[dict], trials: dict[str, list[TrialResult]],
                   rows: dict[str, list[dict]]) -> dict[str, Any]:
    followers = list(dict.fromkeys(c["follower"] for c in conditions))
    have = set(trials)
    checks: dict[str, Any] = {}

    items = []
    for f in followers:
        if not (f.startswith(PLAN_ERROR_FOLLOWERS) and {f"{f}@high", f"{f}@low"} <= have):
            continue
        high, low = trials[f"{f}@high"], trials[f"{f}@low"]
        only_high, only_low, n = paired_discordance(high, low, _physical)
        rate_high = sum(map(_physical, high)) / len(high)
        rate_low = sum(map(_physical, low)) / len(low)
        p = mcnemar_exact(only_high, only_low)
        items.append({"follower": f, "physical_failure_rate_high": rate_high,
                      "physical_failure_rate_low": rate_low, "discordant": [only_high, only_low],
                      "pairs": n, "mcnemar_p": p,
                      "torque_limit_rate_high": _rate(high, "torque_limit"),
                      "torque_limit_rate_low": _rate(low, "torque_limit"),
                      "passed": rate_high - rate_low >= 0.25 and p < 0.05})
    checks["stiff_plan_error_fails_more"] = {"items": items,
                                            "passed": bool(items) and all(i["passed"]
                                                                          for i in items)}

    costs = {}
    if {"expert@low", "expert@high"} <= have:
        for key in COSTS:
            costs[key] = _paired_difference(rows["expert@low"], rows["expert@high"], key)
    measurable = [k for k, d in costs.items() if d["n"] >= 2 and d["ci95"][0] > 0]
    checks["compliance_costs"] = {"low_minus_high": costs, "measurable": measurable,
                                  "passed": bool(measurable)}

    items = []
    for f in followers:
        fixed = {g: summarise(trials[f"{f}@{g}"]).average.successes
                 for g in ("low", "medium", "high") if f"{f}@{g}" in have}
        if f"{f}@oracle" not in have or not fixed:
            continue
        best = max(fixed, key=fixed.get)
        oracle = summarise(trials[f"{f}@oracle"]).average.successes
        only_o, only_b, _ = paired_discordance(trials[f"{f}@oracle"], trials[f"{f}@{best}"])
        items.append({"follower": f, "oracle": oracle, "best_fixed": best,
                      "best_fixed_successes": fixed[best], "mcnemar_p": mcnemar_exact(only_o,
                                                                                      only_b),
                      "passed": oracle >= fixed[best]})
    checks["oracle_at_least_best_fixed"] = {"items": items,
                                           "passed": bool(items) and all(i["passed"]
                                                                         for i in items)}

    items = []
    for name in (n for n in trials if n.startswith("late_0.5s@")):
        counts = summarise(trials[name]).by_direction
        if "backward" not in counts:
            continue
        others = [c.successes for d, c in counts.items() if d != "backward"]
        items.append({"condition": name, "backward": counts["backward"].successes,
                      "fewest_other": min(others) if others else None,
                      "passed": bool(others) and counts["backward"].successes >= min(others) - 1})
    checks["late_follower_backward_like_others"] = {"items": items,
                                                   "passed": bool(items) and all(i["passed"]
                                                                                 for i in items)}
    checks.update(_v4_checks(followers, trials))
    return checks


def _rate(trials: list[TrialResult], reason: str) -> float:
    return sum(t.failure_reason == reason for t in trials) / len(trials) if trials else math.nan


def _v4_checks(followers: list[str], trials: dict[str, list[TrialResult]]) -> dict[str, Any]:
    """Premises 5 and 6 (module docstring)."""
    items = []
    for f in (f for f in followers if f.startswith(PLAN_ERROR_FOLLOWERS)):
        rates = {name.split("@")[1]: sum(map(_physical, ts)) / len(ts)
                 for name, ts in trials.items() if name.split("@")[0] == f and ts}
        if rates:
            items.append({"follower": f, "physical_failure_rate": rates,
                          "passed": max(rates.values()) >= 0.25})
    checks = {"plan_error_can_end_trial": {
        "items": items, "passed": bool(items) and all(i["passed"] for i in items)}}
    items = []
    for f in (f for f in followers if f.startswith("misread_")):
        if not {f"{f}@high", f"{f}@low"} <= set(trials):
            continue
        low, high = trials[f"{f}@low"], trials[f"{f}@high"]
        only_low, only_high, n = paired_discordance(low, high)
        rate_low = summarise(low).average.rate
        rate_high = summarise(high).average.rate
        p = mcnemar_exact(only_low, only_high)
        items.append({"follower": f, "success_rate_low": rate_low, "success_rate_high": rate_high,
                      "discordant": [only_low, only_high], "pairs": n, "mcnemar_p": p,
                      "passed": rate_low - rate_high >= 0.25 and p < 0.05})
    checks["compliant_holds_after_misread"] = {
        "items": items, "passed": bool(items) and all(i["passed"] for i in items)}
    return checks


def _mean(rows: list[dict], key: str) -> float:
    values = [v for v in (metric(r, key) for r in rows) if math.isfinite(v)]
    return float(np.mean(values)) if values else float("nan")


def mechanism_markdown(result: dict[str, Any]) -> str:
    directions = result["directions"]
    header = ["condition", *directions, "total", "Wilson 95 %", "failures", "grip loss",
              *(f"{label} ({unit})" for label, _, unit in COSTS.values()),
              f"{MEASURES[PEAK_FORCE][0]} (N)"]
    table = []
    for condition in result["conditions"]:
        rows = [r for r in result["rows"] if r["condition"] == condition["name"]]
        trials = [row_trial(r) for r in rows]
        summary = summarise(trials, directions)
        lo, hi = summary.average.wilson95
        failures = ", ".join(f"{k} {v}" for k, v in sorted(summary.failure_reasons.items())
                             if k not in GRIP_LOSS)
        grip = sum(summary.failure_reasons.get(k, 0) for k in GRIP_LOSS)
        table.append([condition["name"], *(summary.by_direction[d].fraction() for d in directions),
                      summary.average.fraction(), f"[{lo:.2f}, {hi:.2f}]", failures or "-",
                      str(grip),
                      *(f"{_mean(rows, k) * scale:.1f}" for k, (_, scale, _) in COSTS.items()),
                      f"{_mean(rows, PEAK_FORCE):.1f}"])
    out = [f"# Mechanism gate: human={result['human_model']}, sim={result['sim']}", "",
           f"{result['trials_per_direction']} trials per direction per condition, the same "
           "partner seeds in every condition; scripted followers only (no learned policy).", "",
           render_table(header, table), "", "## Premises", ""]
    checks = result["checks"]
    for key, check in checks.items():
        untested = "items" in check and not check["items"]  # no follower this premise reads
        verdict = ("not tested (no condition it reads)" if untested
                   else "holds" if check["passed"] else "does NOT hold")
        out.append(f"- **{key}**: {verdict}")
        for item in check.get("items", []):
            out.append(f"  - {_describe(item)}")
        for cost, d in check.get("low_minus_high", {}).items():
            label, scale, unit = COSTS[cost]
            out.append(f"  - {label}, low minus high: {d['mean'] * scale:+.2f} {unit} "
                       f"[{d['ci95'][0] * scale:+.2f}, {d['ci95'][1] * scale:+.2f}] (n={d['n']})")
    out += ["", "Decision rules: `pact/reporting/mechanism.py` (module docstring).", ""]
    return "\n".join(out)


def _describe(item: dict[str, Any]) -> str:
    verdict = "ok" if item["passed"] else "FAILS"
    parts = ", ".join(f"{k}={_fmt(v)}" for k, v in item.items() if k != "passed")
    return f"{parts} -> {verdict}"


def _fmt(value: Any) -> str:
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def plot_mechanism(result: dict[str, Any], path: Path) -> Path:
    """Success and peak hand force against the gain source, one line per follower."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gains = list(dict.fromkeys(c["gains"] for c in result["conditions"]))
    followers = list(dict.fromkeys(c["follower"] for c in result["conditions"]))
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for follower in followers:
        rates, forces = [], []
        for g in gains:
            rows = [r for r in result["rows"] if r["condition"] == f"{follower}@{g}"]
            rates.append(np.mean([bool(r["success"]) for r in rows]) if rows else np.nan)
            forces.append(_mean(rows, PEAK_FORCE) if rows else np.nan)
        axes[0].plot(gains, rates, marker="o", label=follower)
        axes[1].plot(gains, forces, marker="o", label=follower)
    axes[0].set(ylabel="success rate", xlabel="gains (stiffness profile)", ylim=(-0.05, 1.05),
                title="outcome vs stiffness and plan error")
    axes[1].set(ylabel="mean peak partner force on the box after the lift (N)",
                xlabel="gains (stiffness profile)", title="force vs stiffness and plan error")
    axes[0].legend(title="follower (plan error)", fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.suptitle(f"Mechanism gate, human={result['human_model']}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
