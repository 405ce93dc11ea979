"""Harness v4's outcome columns (issue 41), read from the trials of a sweep's runs.

- **Grip loss apart.** A drop or a release (``sim.task.GRIP_LOSS``) is the contact model's
  failure, not the robot's: every table gives it its own count beside the robot's failures.
- **The unintended-motion sensitivity.** Each v4 trial records its outcome with unintended
  motion read at 3 cm (the rule) and at 5 and 10 cm (``details.outcome_by_unintended_m``); the
  success at each threshold, and each run against its reference run trial for trial (exact
  McNemar), come from the same trials. Results without the record (v1-v3) have no columns here.
"""

from __future__ import annotations

from typing import Any

from pact.common.results import TrialResult, mcnemar_exact, paired_discordance
from pact.reporting import comparison
from sim.task import failure_class

OUTCOMES_KEY = "outcome_by_unintended_m"


def thresholds(runs: list) -> list[str]:
    """The thresholds (m, as the trials key them) any trial of these runs records, ascending."""
    seen = {m for r in runs for t in r.run.trials for m in (t.details.get(OUTCOMES_KEY) or {})}
    return sorted(seen, key=float)


def success_at(threshold: str):
    """The outcome function for ``paired_discordance``: success with motion read there."""
    def outcome(trial: TrialResult) -> bool:
        return (trial.details.get(OUTCOMES_KEY) or {}).get(threshold) == "success"
    return outcome


def class_counts(trials: list[TrialResult]) -> dict[str, int]:
    """{"robot": failures the robot's, "grip_loss": drops and releases}."""
    classes = [failure_class(t.failure_reason) for t in trials if not t.success]
    return {"robot": classes.count("robot"), "grip_loss": classes.count("grip_loss")}


def sensitivity(runs: list, swept: list[str], reference: str) -> dict[str, dict[str, Any]]:
    """{run name: {threshold: {successes, trials, paired (against the reference run, or
    None)}}} for every run whose trials record the thresholds."""
    refs = comparison.reference_runs(runs, swept, reference) if reference else {}
    out: dict[str, dict[str, Any]] = {}
    for run in runs:
        for m in thresholds([run]):
            outcome = success_at(m)
            entry = {"successes": sum(map(outcome, run.run.trials)),
                     "trials": len(run.run.trials), "paired": None}
            ref = refs.get(run.name)
            if ref is not None:
                only_ref, only_this, pairs = paired_discordance(ref.run.trials, run.run.trials,
                                                                outcome)
                entry["paired"] = {"only_reference": only_ref, "only_this": only_this,
                                   "pairs": pairs, "p": mcnemar_exact(only_ref, only_this)}
            out.setdefault(run.name, {})[m] = entry
    return out


def pooled(runs: list, per_run: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """{condition: {failure_classes, successes_by_unintended_m: {threshold: successes, trials,
    paired pooled}}}: the runs of each condition summed, discordant pairs summed per run."""
    out: dict[str, dict[str, Any]] = {}
    for run in runs:
        entry = out.setdefault(comparison.condition_of(run),
                               {"failure_classes": {"robot": 0, "grip_loss": 0},
                                "successes_by_unintended_m": {}})
        for key, n in class_counts(run.run.trials).items():
            entry["failure_classes"][key] += n
        for m, cell in per_run.get(run.name, {}).items():
            total = entry["successes_by_unintended_m"].setdefault(
                m, {"successes": 0, "trials": 0, "paired": None})
            total["successes"] += cell["successes"]
            total["trials"] += cell["trials"]
            if cell["paired"] is not None:
                paired = total["paired"] or {"only_reference": 0, "only_this": 0, "pairs": 0}
                for key in ("only_reference", "only_this", "pairs"):
                    paired[key] += cell["paired"][key]
                paired["p"] = mcnemar_exact(paired["only_reference"], paired["only_this"])
                total["paired"] = paired
    return out


def trial_rows(run) -> list[dict[str, Any]]:
    """Every trial's outcome and failure class (the committed claim's per-trial record)."""
    return [{"seed": t.seed, "direction": t.direction, "success": bool(t.success),
             "failure_reason": t.failure_reason, "failure_class": failure_class(t.failure_reason),
             **({OUTCOMES_KEY: t.details[OUTCOMES_KEY]} if OUTCOMES_KEY in t.details else {})}
            for t in run.run.trials]


def sensitivity_text(cells: dict[str, Any] | None) -> str:
    """"3 cm 52/60, 5 cm 55/60, 10 cm 57/60" for one run (or "-")."""
    if not cells:
        return "-"
    return ", ".join(f"{float(m) * 100:g} cm {c['successes']}/{c['trials']}"
                     for m, c in cells.items())
