"""report.md, section by section, from what build_report computed and loaded.

Each section says when its input is missing instead of leaving it out, so a partial pipeline
still gives a readable report. The paper's numbers beside the simulation's are constants here
(calibration) and in pact.reporting.tables (Table II).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from omegaconf import DictConfig

from pact.common import layout
from pact.common.layout import CALIBRATION_NAME
from pact.common.paper import CALIBRATION_EPISODES, CALIBRATION_MARGINS, SIGMA_THRESHOLDS
from pact.common.results import Calibration
from pact.common.utils import git_commit
from pact.reporting import analysis, tables
from pact.reporting.inputs import CONDITION_LABELS, CONDITIONS, EvalRun
from pact.reporting.markdown import render_table
from pact.reporting.provenance import report_hash
from pact.reporting.state import ReportState


def render_report_markdown(cfg: DictConfig, state: ReportState, runs: dict[str, EvalRun],
                           summaries: dict[str, tables.ConditionSummary], ordering: str,
                           calibration: Calibration | None,
                           manifest: dict[str, Any] | None,
                           phase_sigma: analysis.PhaseSigma | None,
                           provenance: list[list[str]],
                           mechanism: dict[str, Any] | None = None) -> str:
    """report.md: missing inputs, the Table II analogue, then one section per topic."""
    preset = layout.preset_label(cfg)
    out: list[str] = [f"# pact report: preset `{preset}`", ""]
    if state.missing:
        out += ["## Missing inputs", "",
                "The report is built from what exists; these inputs were not found:", ""]
        out += [f"- {m}" for m in state.missing] + [""]

    out += ["## Success rates (paper Table II analogue)", ""]
    directions = tables.ordered_directions(
        [*summaries.values(), *(tables.paper_summary(e) for e in CONDITIONS)])
    if summaries:
        columns, rows = tables.success_table(summaries, directions)
        out += [render_table(columns, rows), ""]
        out += ["Cells are successes/trials per direction; 'Avg. rate' pools all trials of a "
                "condition (for the paper: the printed value; its FACTR counts pool to 41/60 = "
                "0.683, printed as 0.69). Wilson 95 % score intervals.", "", ordering, ""]
        columns, rows = tables.wilson_table(summaries, directions)
        out += ["### Wilson 95 % intervals per direction (simulation)", "",
                render_table(columns, rows), ""]
        columns, rows = tables.failure_table(summaries)
        out += ["### Failure reasons (simulation)", "", render_table(columns, rows), ""]
        rows = [[s.label, "n/a" if s.mean_peak_torque is None else f"{s.mean_peak_torque:.2f}"]
                for s in summaries.values()]
        out += ["### Mean peak external torque", "",
                render_table(["Method", "mean over trials of max_j peak abs(tau_ext_j) (N m)"],
                             rows), ""]
    else:
        out += ["No eval run was found, so there is no table yet.", "", ordering, ""]

    if mechanism is not None:
        from pact.reporting.mechanism import mechanism_markdown

        body = mechanism_markdown(mechanism).replace("\n## Premises", "\n### Premises")
        out += ["## Mechanism gate (scripted followers, no learned policy)", "",
                *body.splitlines()[1:], "![mechanism gate](mechanism.png)", ""]
    out += _calibration_section(calibration)
    out += _latency_section(runs)
    out += _phase_section(phase_sigma)
    out += _figures_section(state)
    out += _seeds_section(cfg, runs, manifest)
    out += ["## Provenance", "",
            render_table(["Stage", "Output", "config_hash", "commit", "sha256"], provenance), "",
            f"This report: config_hash `{report_hash(cfg, provenance)}`, commit "
            f"`{git_commit()}`.", ""]
    return "\n".join(out)


def _calibration_section(calibration: Calibration | None) -> list[str]:
    out = ["## Calibration (sigma_min / sigma_max)", ""]
    if calibration is None:
        return out + [f"{CALIBRATION_NAME} is missing.", ""]
    paper = {**SIGMA_THRESHOLDS, **(calibration.paper or {})}
    rows = [["sigma_min", f"{calibration.sigma_min:.4f}", f"{paper['sigma_min']:.3f}"],
            ["sigma_max", f"{calibration.sigma_max:.4f}", f"{paper['sigma_max']:.3f}"]]
    for key, value in CALIBRATION_MARGINS.items():
        if getattr(calibration, key) is not None:
            rows.append([key, f"{float(getattr(calibration, key)):.2f}", f"{value:.2f}"])
    rows.append(["validation episodes used", str(len(calibration.traces)),
                 str(CALIBRATION_EPISODES)])
    out += [render_table(["Quantity", "simulation", "paper"], rows), ""]
    if calibration.traces:
        out += ["![sigma_EMA of the calibration episodes](calibration.png)", ""]
    return out


def _latency_section(runs: dict[str, EvalRun]) -> list[str]:
    rows = []
    for exp, run in runs.items():
        latency = run.data.get("inference_latency_ms") or {}
        rows.append([CONDITION_LABELS[exp], _fmt(latency.get("median")), _fmt(latency.get("p90"))])
    if not rows:
        return []
    return ["## Inference latency", "",
            render_table(["Method", "median (ms)", "p90 (ms)"], rows), "",
            "Paper: one inference every 4 observation steps (about 133 ms budget).", ""]


def _fmt(value: Any, digits: int = 1) -> str:
    return "n/a" if value is None else f"{float(value):.{digits}f}"


def _phase_section(data: analysis.PhaseSigma | None) -> list[str]:
    out = ["## sigma_norm per task phase (all Proposed trials)", ""]
    if data is None:
        return out + ["No Proposed traces, so no phase summary.", ""]
    rows = []
    for name in analysis.PHASE_NAMES:
        values = data.values[name]
        rows.append([name.lower(), str(len(values)), _fmt(data.mean(name), 3),
                     _fmt(np.median(values) if len(values) else None, 3)])
    out += [render_table(["Phase", "steps", "mean sigma_norm", "median sigma_norm"], rows), ""]
    before = np.concatenate([data.values["LIFT"], data.values["PAUSE"]])
    during = data.values["DETERMINATION"]
    if len(before) and len(during):
        mean_before, mean_during = float(np.mean(before)), float(np.mean(during))
        verdict = "rises" if mean_during > mean_before else "does not rise"
        out += [f"sigma_norm {verdict} at direction determination: mean {mean_during:.3f} in "
                f"the determination phase against {mean_before:.3f} in lift + pause "
                f"(pooled over {data.trials} trials; the paper expects a rise).", ""]
    else:
        out += ["Not enough finite sigma_norm samples in lift/pause and determination to "
                "compare them.", ""]
    out += ["![sigma_norm per phase](sigma_vs_phase.png)", ""]
    return out


def _figures_section(state: ReportState) -> list[str]:
    out = ["## Figures", ""]
    captions = {
        "latent_variance": "Latent variance per dimension, prior and posterior (paper Fig. 4)",
        "sampled_chunks": "Prior samples against ground truth (paper Fig. 5)",
    }
    for key, path in state.figures.items():
        if key in ("sigma_vs_phase", "calibration"):
            continue  # shown in their own sections
        caption = captions.get(key)
        if caption is None and key.startswith("trial_traces_"):
            caption = (f"Representative trials, {key.removeprefix('trial_traces_')} (paper "
                       "Fig. 6; the first trial of that direction in each condition, chosen by "
                       "rule, not by outcome)")
        out += [f"### {caption or key}", "", f"![{key}]({state.rel(path)})", ""]
    out += [f"- {note}" for note in state.notes]
    out += [""]
    if state.videos:
        out += ["## Videos", "", "Camera view of each representative trial with sigma_norm, "
                "alpha and the partner's force overlaid.", ""]
        out += [f"- [{key}]({state.rel(path)})" for key, path in state.videos.items()] + [""]
    return out


def _seed_text(seeds: list[int]) -> str:
    if not seeds:
        return "n/a"
    if len(seeds) <= 6:
        return ", ".join(map(str, seeds))
    return f"{min(seeds)}..{max(seeds)} ({len(seeds)} seeds)"


def _seeds_section(cfg: DictConfig, runs: dict[str, EvalRun], manifest: dict[str, Any] | None
                   ) -> list[str]:
    rows = []
    for exp, run in runs.items():
        seeds = [t.seed for t in run.trials if t.seed is not None]
        rows.append([f"eval {exp}", str(run.data.get("human_model", "not recorded")),
                     str(run.data.get("seed", "n/a")), _seed_text(seeds)])
    if manifest is not None:
        models = sorted({e["human_model"] for e in manifest["episodes"]})
        seeds = [e["seed"] for e in manifest["episodes"]]
        rows.append(["collect", ", ".join(models) or "n/a", str(cfg.seed), _seed_text(seeds)])
    if not rows:
        return ["## Human model and seeds", "", "No eval run or dataset to read them from.", ""]
    out = ["## Human model and seeds", "",
           render_table(["Stage", "human model", "run seed", "trial seeds"], rows), ""]
    seed_lists = {exp: [t.seed for t in sorted(run.trials, key=lambda t: t.index)]
                  for exp, run in runs.items()}
    if len(seed_lists) > 1:
        same = len({tuple(s) for s in seed_lists.values()}) == 1
        out += [f"The conditions {'met the same' if same else 'did NOT meet the same'} partner "
                "seeds trial by trial (the paper's protocol compares conditions on the same "
                "partners).", ""]
    return out
