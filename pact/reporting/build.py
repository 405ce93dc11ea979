"""``build_report(cfg)``: the pipeline's outputs -> ``${paths.report_dir}/${preset_name}/``.

Reads (docs/architecture.md): the three eval runs' results.json and traces, the Proposed policy's
calibration.json, the dataset manifest and validation episodes, and the exported CVAE policy.
Writes report.md (Table II analogue and everything around it), report.json (the same numbers,
machine-readable, with this stage's config_hash and commit), the figures as PNG and one video
per condition and direction. An input that is absent is named in the report's "Missing inputs";
a malformed one is an error naming the file and key. This module loads the inputs and draws the
figures; report.md's text is pact.reporting.sections, the inputs' table pact.reporting.provenance.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from pact.common import layout
from pact.common.errors import PactError
from pact.common.paper import SIGMA_THRESHOLDS
from pact.common.results import Calibration, TrialResult
from pact.common.utils import (
    atomic_write_json,
    atomic_write_text,
    git_commit,
    read_json,
    to_container,
)
from pact.config.stages import ReportConfig
from pact.reporting import analysis, comparison, figures, measure_tests, tables
from pact.reporting.inputs import (
    CONDITION_LABELS,
    CONDITIONS,
    EvalRun,
    load_calibration_file,
    load_results,
    load_trace,
)
from pact.reporting.markdown import render_table
from pact.reporting.provenance import provenance_rows, report_hash
from pact.reporting.sections import render_report_markdown
from pact.reporting.state import ReportState
from pact.reporting.video import write_trial_video

log = logging.getLogger(__name__)


def load_policy(path: Path) -> Any:
    """The exported CVAE policy (pact.model); tests replace this function with a fake."""
    import torch

    from pact.model import load_policy as _load

    device = "cuda" if torch.cuda.is_available() else "cpu"
    try:
        return _load(path, device=device)
    except (FileNotFoundError, ValueError) as err:
        raise PactError(f"cannot load the policy for the report: {err}") from None


def load_episode(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """One dataset episode (pact.data); tests replace this function."""
    from pact.data import load_episode as _load

    return _load(path)


def report_options(cfg: DictConfig) -> ReportConfig:
    """``cfg.report`` as the typed ``ReportConfig`` (its defaults where the tree sets nothing)."""
    given = OmegaConf.select(cfg, "report", default=None) or {}
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(ReportConfig), given))


def build_report(cfg: DictConfig) -> Path:
    """Build the report of ``cfg.preset_name``; returns the path of report.md."""
    state = ReportState(out_dir=layout.report_dir(cfg))
    state.out_dir.mkdir(parents=True, exist_ok=True)

    runs = _load_runs(cfg, state)
    summaries = {exp: tables.summarise_run(run) for exp, run in runs.items()}
    calibration = _load_calibration(cfg, state)
    manifest = _load_manifest(cfg, state)

    _model_figures(cfg, manifest, state)
    traces = _trace_figures(cfg, runs, state)
    phase_sigma = _phase_figure(runs, state)
    if calibration is not None and calibration.traces:
        state.figures["calibration"] = figures.plot_calibration(
            calibration.traces, calibration.sigma_min, calibration.sigma_max,
            calibration.paper or SIGMA_THRESHOLDS, state.out_dir / "calibration.png")
    if report_options(cfg).video:
        _videos(cfg, traces, state)
    mechanism = _load_mechanism(cfg, state)

    reproduced, ordering = tables.ordering_statement(summaries)
    paired = tables.paired_statement(runs)
    ordering = f"{ordering}\n\n{paired}" if paired else ordering
    measures, measures_text = _outcome_measures(runs)
    ordering = f"{ordering}\n\n{measures_text}" if measures_text else ordering
    provenance = provenance_rows(cfg, runs, manifest is not None)
    text = render_report_markdown(cfg, state, runs, summaries, ordering, calibration, manifest,
                                  phase_sigma, provenance, mechanism)
    report_path = state.out_dir / "report.md"
    atomic_write_text(report_path, text)
    atomic_write_json(state.out_dir / "report.json", {**_summary_json(
        cfg, state, summaries, reproduced, calibration, phase_sigma, provenance),
        "measures_by_condition": measures})
    _log(cfg, state, summaries)
    log.info("report: %s", report_path)
    return report_path


def _outcome_measures(runs: dict[str, EvalRun]) -> tuple[dict[str, Any], str]:
    """The outcome measures per condition, paired against Proposed by partner seed
    (pact.reporting.measure_tests), and their markdown; ({}, "") without measured trials."""
    as_sweep = [SimpleNamespace(name=exp, run=run, overrides={comparison.CONDITION_KEY: exp})
                for exp, run in runs.items()]
    tests = comparison.paired_tests(as_sweep, [comparison.CONDITION_KEY], "proposed")
    measures = measure_tests.condition_measures(as_sweep, tests, comparison.condition_of)
    if not measures:
        return {}, ""
    table = render_table(*measure_tests.measures_table(measures, "proposed"))
    return measures, ("Outcome measures (pact/reporting/measures.py), per condition; paired "
                      "with Proposed by partner seed:\n\n" + table)


# ---------------------------------------------------------------------------------- inputs


def _load_runs(cfg: DictConfig, state: ReportState) -> dict[str, EvalRun]:
    runs = {}
    for exp in CONDITIONS:
        path = layout.eval_dir(cfg, exp) / "results.json"
        if not path.is_file():
            state.missing.append(f"eval {exp}: {path} (run `python -m pact.eval +exp={exp}`)")
            continue
        runs[exp] = load_results(path)
        if runs[exp].exp_name != exp:
            raise PactError(f"{path}: key 'exp_name' is {runs[exp].exp_name!r}, expected {exp!r}")
    return runs


def _load_mechanism(cfg: DictConfig, state: ReportState) -> dict[str, Any] | None:
    """The mechanism gate's result, if ``python -m pact.mechanism`` ran (optional input);
    its plot is redrawn into the report folder."""
    from pact.reporting.mechanism import plot_mechanism

    path = layout.mechanism_dir(cfg) / layout.MECHANISM_NAME
    if not path.is_file():
        state.notes.append(f"no mechanism gate at {path} (`python -m pact.mechanism`)")
        return None
    result = read_json(path, "mechanism gate")
    state.figures["mechanism"] = plot_mechanism(result, state.out_dir / "mechanism.png")
    return result


def _load_calibration(cfg: DictConfig, state: ReportState) -> Calibration | None:
    from pact.common.thresholds import calibration_file

    path = layout.policy_dir(cfg, "cvae") / calibration_file(cfg)
    if not path.is_file():
        state.missing.append(f"calibration: {path} (run `python -m pact.calibrate`)")
        return None
    return load_calibration_file(path)


def _load_manifest(cfg: DictConfig, state: ReportState) -> dict[str, Any] | None:
    from pact.data import read_manifest, store_dir_of

    store = store_dir_of(cfg)
    if not (store / "manifest.json").is_file():
        state.missing.append(f"dataset: {store / 'manifest.json'} (run `python -m pact.collect`)")
        return None
    manifest = read_manifest(store)
    manifest["_store"] = store
    return manifest


# -------------------------------------------------------------------------------- figures


def _model_figures(cfg: DictConfig, manifest: dict[str, Any] | None, state: ReportState) -> None:
    """Figs. 4 and 5: they need the CVAE policy and the validation episodes."""
    policy_path = layout.policy_dir(cfg, "cvae")
    if not (policy_path / "config.json").is_file():
        state.missing.append(f"CVAE policy: {policy_path} (run `python -m pact.train "
                             "+exp=proposed`); latent_variance.png and sampled_chunks.png skipped")
        return
    if manifest is None:
        state.notes.append("latent_variance.png and sampled_chunks.png skipped: no dataset")
        return
    val = [e for e in manifest["episodes"] if e["split"] == "val"]
    if not val:
        state.missing.append("validation episodes: the manifest lists none; latent_variance.png "
                             "and sampled_chunks.png skipped")
        return
    policy = load_policy(policy_path)
    store: Path = manifest["_store"]
    limit = report_options(cfg).latent_max_episodes
    stride = report_options(cfg).latent_stride
    chosen = val if limit is None else val[: int(limit)]
    sequences = []
    for entry in chosen:
        record, _ = load_episode(store / entry["file"])
        sequences.append(analysis.latent_variance(policy, record, entry["file"], stride=stride))
    state.figures["latent_variance"] = figures.plot_latent_variance(
        sequences, state.out_dir / "latent_variance.png")
    state.notes.append(f"latent_variance.png: {len(sequences)} of {len(val)} validation episodes, "
                       f"every {stride} step(s).")

    wanted = report_options(cfg).chunk_episode
    entry = next((e for e in val if e["file"] == wanted), None) if wanted else val[0]
    if entry is None:
        raise PactError(f"report.chunk_episode={wanted!r} is not a validation episode of "
                        f"{store / 'manifest.json'}")
    record, _ = load_episode(store / entry["file"])
    chunks = analysis.sampled_chunks(
        policy, record, entry["file"], every=report_options(cfg).chunk_every,
        num_samples=report_options(cfg).chunk_samples, seed=int(cfg.seed))
    state.figures["sampled_chunks"] = figures.plot_sampled_chunks(
        chunks, state.out_dir / "sampled_chunks.png")
    state.notes.append(f"sampled_chunks.png: validation episode {entry['file']} "
                       f"({entry['direction']}, {entry['stiffness']} stiffness).")


def representative_trial(run: EvalRun, direction: str) -> TrialResult | None:
    """The first trial (lowest index) of ``direction``: chosen by rule, not by outcome."""
    rows = [t for t in run.trials if t.direction == direction]
    return min(rows, key=lambda t: t.index) if rows else None


@dataclass
class ShownTrial:
    exp: str
    direction: str
    trial: TrialResult
    trace: dict[str, np.ndarray]

    @property
    def title(self) -> str:
        outcome = "success" if self.trial.success else f"failure ({self.trial.failure_reason})"
        return (f"{CONDITION_LABELS[self.exp]}: trial {self.trial.index} "
                f"(seed {self.trial.seed}), {outcome}")


def _trace_figures(cfg: DictConfig, runs: dict[str, EvalRun], state: ReportState
                   ) -> list[ShownTrial]:
    """Fig. 6 per direction: the representative trial of every available condition."""
    directions = tables.ordered_directions([tables.summarise_run(r) for r in runs.values()])
    shown: list[ShownTrial] = []
    for direction in directions:
        columns = []
        for exp, run in runs.items():
            trial = representative_trial(run, direction)
            if trial is None:
                continue
            path = run.trace_path(trial)
            if path is None or not path.is_file():
                state.missing.append(f"trace of {exp} trial {trial.index} ({direction}): "
                                     f"{path or 'not recorded (eval.save_traces=false?)'}")
                continue
            item = ShownTrial(exp, direction, trial, load_trace(path))
            shown.append(item)
            columns.append((item.title, item.trace))
        if columns:
            state.figures[f"trial_traces_{direction}"] = figures.plot_trial_traces(
                direction, columns, state.out_dir / f"trial_traces_{direction}.png")
    return shown


def _phase_figure(runs: dict[str, EvalRun], state: ReportState) -> analysis.PhaseSigma | None:
    run = runs.get("proposed")
    if run is None:
        return None
    paths = [run.trace_path(t) for t in run.trials]
    found = [p for p in paths if p is not None and p.is_file()]
    if len(found) < len(paths):
        state.notes.append(f"sigma_vs_phase.png: {len(paths) - len(found)} of {len(paths)} "
                           "Proposed traces are missing and left out.")
    if not found:
        return None
    data = analysis.sigma_by_phase([load_trace(p) for p in found])
    state.figures["sigma_vs_phase"] = figures.plot_sigma_vs_phase(
        data, state.out_dir / "sigma_vs_phase.png")
    return data


def _videos(cfg: DictConfig, shown: list[ShownTrial], state: ReportState) -> None:
    stride = report_options(cfg).video_stride
    height = report_options(cfg).video_height
    for item in shown:
        key = f"{item.exp}_{item.direction}"
        if "frames" not in item.trace:
            state.missing.append(f"video {key}: the trace of trial {item.trial.index} has no "
                                 "camera frames (eval.render=false?)")
            continue
        state.videos[key] = write_trial_video(
            item.trace, state.out_dir / "videos" / key, f"{CONDITION_LABELS[item.exp]} "
            f"{item.direction} #{item.trial.index}", stride=stride, height=height)


# ------------------------------------------------------------------------- json and logging


def _summary_json(cfg: DictConfig, state: ReportState,
                  summaries: dict[str, tables.ConditionSummary], reproduced: bool | None,
                  calibration: dict[str, Any] | None, phase_sigma: analysis.PhaseSigma | None,
                  provenance: list[list[str]]) -> dict[str, Any]:
    conditions = {}
    for exp, s in summaries.items():
        conditions[exp] = {
            "by_direction": {d: {"successes": c.successes, "trials": c.trials, "rate": c.rate,
                                 "wilson95": list(c.wilson95)} for d, c in s.by_direction.items()},
            "average": {"successes": s.total.successes, "trials": s.total.trials,
                        "rate": s.total.rate, "wilson95": list(s.total.wilson95)},
            "failure_reasons": dict(s.failure_reasons),
            "mean_peak_abs_external_torque": s.mean_peak_torque,
        }
    return {
        "preset": layout.preset_label(cfg),
        "conditions": conditions,
        "paper_ordering_reproduced": reproduced,
        "calibration": None if calibration is None else {
            "sigma_min": calibration.sigma_min, "sigma_max": calibration.sigma_max},
        "sigma_norm_mean_per_phase": None if phase_sigma is None else {
            n.lower(): phase_sigma.mean(n) for n in analysis.PHASE_NAMES},
        "missing": state.missing,
        "figures": {k: state.rel(p) for k, p in state.figures.items()},
        "videos": {k: state.rel(p) for k, p in state.videos.items()},
        "inputs": [{"stage": r[0], "path": r[1], "config_hash": r[2], "commit": r[3],
                    "sha256": r[4]} for r in provenance],
        "config_hash": report_hash(cfg, provenance),
        "commit": git_commit(),
        "report_config": to_container(cfg.get("report")),
    }


def _log(cfg: DictConfig, state: ReportState,
         summaries: dict[str, tables.ConditionSummary]) -> None:
    if "logger" not in cfg:
        return
    from pact.common.loggers import StageLogger

    save_dir = Path(str(OmegaConf.select(cfg, "logger.dir", default=state.out_dir)))
    logger = StageLogger(cfg, f"report-{layout.preset_label(cfg)}", save_dir / "report")
    try:
        directions = tables.ordered_directions(list(summaries.values()))
        if summaries:
            columns, rows = tables.success_table(summaries, directions)
            logger.log_table("report/success_table", columns, rows)
        logger.log({f"report/{exp}/avg_rate": s.total.rate for exp, s in summaries.items()})
        for key, path in state.figures.items():
            logger.log_image(f"report/{key}", path)
    finally:
        logger.finish()
