"""The Table II analogue: success counts, rates, Wilson intervals, failures, and the paper beside.

Everything here is computed from the ``trials`` of each results.json; the paper's numbers are
the only constants (its Table II), and whether the simulation reproduces the paper's ordering is
decided from the computed rates, never written in.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

from pact.common.paper import TABLE_II, TABLE_II_AVERAGE, TABLE_II_DIRECTIONS
from pact.common.results import Count, mcnemar_exact, paired_discordance, summarise
from pact.reporting.inputs import CONDITION_LABELS, CONDITIONS, EvalRun
from pact.reporting.stats import format_interval, intervals_overlap

# Paper Table II (pact.common.paper): column order, (successes, trials) per direction, and the
# average rate as printed.
PAPER_DIRECTIONS = TABLE_II_DIRECTIONS
PAPER_TABLE = TABLE_II
PAPER_AVERAGE_PRINTED = TABLE_II_AVERAGE
# "0.95 > 0.83 > 0.69", in the paper's (descending) condition order
PAPER_ORDERING_TEXT = " > ".join(f"{TABLE_II_AVERAGE[e]:.2f}" for e in TABLE_II_AVERAGE)


@dataclass
class ConditionSummary:
    """Success statistics of one condition (one eval run or the paper's row)."""

    exp_name: str
    by_direction: dict[str, Count]
    failure_reasons: Counter = field(default_factory=Counter)
    mean_peak_torque: float | None = None  # mean over trials of max_j peak |tau_ext_j| (N m)

    @property
    def total(self) -> Count:
        return Count(sum(c.successes for c in self.by_direction.values()),
                     sum(c.trials for c in self.by_direction.values()))

    @property
    def label(self) -> str:
        return CONDITION_LABELS.get(self.exp_name, self.exp_name)


def summarise_run(run: EvalRun) -> ConditionSummary:
    """Counts per direction, failure causes, mean peak |tau_ext|
    (``pact.common.results.summarise``)."""
    summary = summarise(run.trials)
    return ConditionSummary(
        exp_name=run.exp_name,
        by_direction=summary.by_direction,
        failure_reasons=Counter(summary.failure_reasons),
        mean_peak_torque=summary.mean_peak_torque,
    )


def paper_summary(exp_name: str) -> ConditionSummary:
    return ConditionSummary(
        exp_name=exp_name,
        by_direction={d: Count(*PAPER_TABLE[exp_name][d]) for d in PAPER_DIRECTIONS},
    )


def ordered_directions(summaries: list[ConditionSummary]) -> list[str]:
    """The paper's column order, then any other direction found, sorted."""
    found = {d for s in summaries for d in s.by_direction}
    return [d for d in PAPER_DIRECTIONS if d in found] + sorted(found - set(PAPER_DIRECTIONS))


SUCCESS_COLUMNS_HEAD = ("Method", "Source")


def success_table(summaries: dict[str, ConditionSummary], directions: list[str]) -> tuple[
        list[str], list[list[str]]]:
    """Table II analogue: one 'sim' row per available condition and one 'paper' row each.

    Cells are 'k/n' per direction, the pooled average rate and its Wilson 95 % interval.
    """
    columns = [*SUCCESS_COLUMNS_HEAD, *(d.capitalize() for d in directions), "Avg. rate",
               "Avg. Wilson 95 %"]
    rows: list[list[str]] = []
    for exp in CONDITIONS:
        label = CONDITION_LABELS[exp]
        if exp in summaries:
            s = summaries[exp]
            cells = [s.by_direction[d].fraction() if d in s.by_direction else "-"
                     for d in directions]
            rows.append([label, "sim", *cells, f"{s.total.rate:.2f}",
                         format_interval(s.total.wilson95)])
        else:
            rows.append([label, "sim", *("missing" for _ in directions), "missing", "missing"])
        paper = paper_summary(exp)
        cells = [paper.by_direction[d].fraction() if d in paper.by_direction else "-"
                 for d in directions]
        rows.append([label, "paper", *cells, f"{PAPER_AVERAGE_PRINTED[exp]:.2f}",
                     format_interval(paper.total.wilson95)])
    return columns, rows


def wilson_table(summaries: dict[str, ConditionSummary], directions: list[str]) -> tuple[
        list[str], list[list[str]]]:
    columns = ["Method", *(d.capitalize() for d in directions)]
    rows = []
    for s in summaries.values():
        rows.append([s.label, *(format_interval(s.by_direction[d].wilson95)
                                if d in s.by_direction else "-" for d in directions)])
    return columns, rows


def failure_table(summaries: dict[str, ConditionSummary]) -> tuple[list[str], list[list[str]]]:
    reasons = sorted({r for s in summaries.values() for r in s.failure_reasons})
    columns = ["Method", "Failures", *reasons]
    rows = [[s.label, str(s.total.trials - s.total.successes),
             *(str(s.failure_reasons.get(r, 0)) for r in reasons)] for s in summaries.values()]
    return columns, rows


def _rates_text(summaries: dict[str, ConditionSummary], order: list[str]) -> str:
    return " > ".join(f"{summaries[e].label} ({summaries[e].total.rate:.2f})" for e in order)


def ordering_statement(summaries: dict[str, ConditionSummary]) -> tuple[bool | None, str]:
    """Does the simulation give the paper's Proposed > Ablation > FACTR average ordering?

    Returns (reproduced or None when it cannot be decided, a plain-language paragraph).
    """
    missing = [CONDITION_LABELS[e] for e in CONDITIONS if e not in summaries]
    if missing:
        available = [e for e in CONDITIONS if e in summaries]
        text = (f"The paper's ordering (Proposed > Ablation > FACTR by average success rate) "
                f"cannot be checked: missing condition(s) {', '.join(missing)}.")
        if len(available) == 2:
            a, b = available
            ra, rb = summaries[a].total.rate, summaries[b].total.rate
            relation = ">" if ra > rb else ("=" if ra == rb else "<")
            agrees = ra > rb  # CONDITIONS is in the paper's descending order
            text += (f" Of the available pair, {summaries[a].label} ({ra:.2f}) {relation} "
                     f"{summaries[b].label} ({rb:.2f}), which "
                     f"{'agrees' if agrees else 'does not agree'} with the paper.")
        return None, text
    rates = {e: summaries[e].total.rate for e in CONDITIONS}
    reproduced = rates["proposed"] > rates["ablation"] > rates["factr"]
    by_rate = sorted(CONDITIONS, key=lambda e: -rates[e])
    if reproduced:
        text = ("**The simulation reproduces the paper's ordering** of the average success rate: "
                f"{_rates_text(summaries, list(CONDITIONS))} (paper: {PAPER_ORDERING_TEXT}).")
    else:
        sim_order = " >= ".join(f"{summaries[e].label} ({rates[e]:.2f})" for e in by_rate)
        text = ("**The simulation does not reproduce the paper's ordering** "
                f"Proposed > Ablation > FACTR (paper: {PAPER_ORDERING_TEXT}); it gives "
                f"{sim_order}.")
    overlapping = [
        f"{summaries[a].label}/{summaries[b].label}"
        for a, b in (("proposed", "ablation"), ("ablation", "factr"), ("proposed", "factr"))
        if intervals_overlap(summaries[a].total.wilson95, summaries[b].total.wilson95)
    ]
    if overlapping:
        text += (" The Wilson 95 % intervals of " + ", ".join(overlapping) + " overlap, so at "
                 f"{summaries['proposed'].total.trials} trials per condition these differences "
                 "are not statistically resolved.")
    else:
        text += " No two conditions' Wilson 95 % intervals overlap."
    text += " " + _direction_statement(summaries)
    return reproduced, text


def _direction_statement(summaries: dict[str, ConditionSummary]) -> str:
    """The paper's per-direction claims: FACTR below Proposed in every direction, and the
    largest spread between methods in the forward direction."""
    proposed, factr = summaries["proposed"], summaries["factr"]
    shared = [d for d in ordered_directions(list(summaries.values()))
              if all(d in s.by_direction for s in summaries.values())]
    if not shared:
        return ""
    below = [d for d in shared if factr.by_direction[d].rate < proposed.by_direction[d].rate]
    spread = {d: max(s.by_direction[d].rate for s in summaries.values())
              - min(s.by_direction[d].rate for s in summaries.values()) for d in shared}
    widest = max(shared, key=lambda d: spread[d])
    ties = [d for d in shared if spread[d] == spread[widest]]
    return (f"Per direction, FACTR is below Proposed in {len(below)} of {len(shared)} directions "
            f"({', '.join(below) or 'none'}; paper: all four), and the largest spread between "
            f"methods is in {' / '.join(ties)} ({spread[widest]:.2f}; paper: forward, 0.67).")


def paired_statement(runs: dict[str, EvalRun]) -> str:
    """Exact McNemar tests of each pair of conditions over trials paired by partner seed: with
    paired seeds, the discordant pairs resolve differences that overlapping Wilson intervals
    cannot. Empty when no pair shares seeds."""
    parts = []
    for a, b in (("proposed", "ablation"), ("proposed", "factr"), ("ablation", "factr")):
        if a not in runs or b not in runs:
            continue
        only_a, only_b, pairs = paired_discordance(runs[a].trials, runs[b].trials)
        if pairs:
            parts.append(f"{CONDITION_LABELS[a]} vs {CONDITION_LABELS[b]}: {only_a} vs {only_b} "
                         f"of {pairs} paired trials, p = {mcnemar_exact(only_a, only_b):.3g}")
    if not parts:
        return ""
    return ("Paired by partner seed (exact McNemar on the discordant pairs: trials only the first "
            "/ only the second condition succeeded): " + "; ".join(parts) + ".")
