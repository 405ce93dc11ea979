"""``build_report(cfg)``: the pipeline's outputs -> ``${paths.report_dir}/${preset_name}/``.

Reads (docs/architecture.md): the three eval runs' results.json and traces, the Proposed policy's
calibration.json, the dataset manifest and validation episodes, and the exported CVAE policy.
Writes report.md (Table II analogue and everything around it), report.json (the same numbers,
machine-readable, with this stage's config_hash and commit), the figures as PNG and one video
per condition and direction. An input that is absent is named in the report's "Missing inputs";
a malformed one is an error naming the file and key.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from pact import layout
from pact.cli import PactError
from pact.data.episode_file import sha256_file
from pact.reporting import analysis, figures, tables
from pact.reporting.inputs import (
    CONDITION_LABELS,
    CONDITIONS,
    EvalRun,
    Trial,
    load_calibration_file,
    load_results,
    load_trace,
    read_provenance,
)
from pact.reporting.markdown import render_table
from pact.reporting.video import write_trial_video
from pact.utils import (
    atomic_write_json,
    atomic_write_text,
    config_hash,
    git_commit,
    output_dir,
    to_container,
)

log = logging.getLogger(__name__)

PAPER_CALIBRATION = {"sigma_min": 0.061, "sigma_max": 0.216}
PAPER_MARGINS = {"min_margin": 0.10, "max_margin": 0.40}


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


def report_option(cfg: DictConfig, key: str, default: Any) -> Any:
    """``cfg.report.<key>``, or the default when the config tree does not set it."""
    value = OmegaConf.select(cfg, f"report.{key}", default=default)
    return default if value is None else value


@dataclass
class ReportState:
    """What build_report collects on its way, for report.md and report.json."""

    out_dir: Path
    missing: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    figures: dict[str, Path] = field(default_factory=dict)
    videos: dict[str, Path] = field(default_factory=dict)

    def rel(self, path: Path) -> str:
        return str(Path(path).relative_to(self.out_dir))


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
    if calibration is not None and calibration.get("traces"):
        state.figures["calibration"] = figures.plot_calibration(
            calibration["traces"], float(calibration["sigma_min"]),
            float(calibration["sigma_max"]), calibration.get("paper") or PAPER_CALIBRATION,
            state.out_dir / "calibration.png")
    if report_option(cfg, "video", True):
        _videos(cfg, traces, state)

    reproduced, ordering = tables.ordering_statement(summaries)
    provenance = _provenance(cfg, runs, manifest is not None)
    text = _render_markdown(cfg, state, runs, summaries, ordering, calibration, manifest,
                            phase_sigma, provenance)
    report_path = state.out_dir / "report.md"
    atomic_write_text(report_path, text)
    atomic_write_json(state.out_dir / "report.json", _summary_json(
        cfg, state, summaries, reproduced, calibration, phase_sigma, provenance))
    _log(cfg, state, summaries)
    log.info("report: %s", report_path)
    return report_path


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


def _load_calibration(cfg: DictConfig, state: ReportState) -> dict[str, Any] | None:
    path = layout.policy_dir(cfg, "cvae") / "calibration.json"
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
    limit = report_option(cfg, "latent_max_episodes", None)
    stride = int(report_option(cfg, "latent_stride", 1))
    chosen = val if limit is None else val[: int(limit)]
    sequences = []
    for entry in chosen:
        record, _ = load_episode(store / entry["file"])
        sequences.append(analysis.latent_variance(policy, record, entry["file"], stride=stride))
    state.figures["latent_variance"] = figures.plot_latent_variance(
        sequences, state.out_dir / "latent_variance.png")
    state.notes.append(f"latent_variance.png: {len(sequences)} of {len(val)} validation episodes, "
                       f"every {stride} step(s).")

    wanted = report_option(cfg, "chunk_episode", None)
    entry = next((e for e in val if e["file"] == wanted), None) if wanted else val[0]
    if entry is None:
        raise PactError(f"report.chunk_episode={wanted!r} is not a validation episode of "
                        f"{store / 'manifest.json'}")
    record, _ = load_episode(store / entry["file"])
    chunks = analysis.sampled_chunks(
        policy, record, entry["file"], every=int(report_option(cfg, "chunk_every", 25)),
        num_samples=int(report_option(cfg, "chunk_samples", 10)), seed=int(cfg.seed))
    state.figures["sampled_chunks"] = figures.plot_sampled_chunks(
        chunks, state.out_dir / "sampled_chunks.png")
    state.notes.append(f"sampled_chunks.png: validation episode {entry['file']} "
                       f"({entry['direction']}, {entry['stiffness']} stiffness).")


def representative_trial(run: EvalRun, direction: str) -> Trial | None:
    """The first trial (lowest index) of ``direction``: chosen by rule, not by outcome."""
    rows = [t for t in run.trials if t.direction == direction]
    return min(rows, key=lambda t: t.index) if rows else None


@dataclass
class ShownTrial:
    exp: str
    direction: str
    trial: Trial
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
    stride = int(report_option(cfg, "video_stride", 1))
    height = int(report_option(cfg, "video_height", 240))
    for item in shown:
        key = f"{item.exp}_{item.direction}"
        if "frames" not in item.trace:
            state.missing.append(f"video {key}: the trace of trial {item.trial.index} has no "
                                 "camera frames (eval.render=false?)")
            continue
        state.videos[key] = write_trial_video(
            item.trace, state.out_dir / "videos" / key, f"{CONDITION_LABELS[item.exp]} "
            f"{item.direction} #{item.trial.index}", stride=stride, height=height)


# ------------------------------------------------------------------------------ provenance


def _provenance(cfg: DictConfig, runs: dict[str, EvalRun], have_manifest: bool
                ) -> list[list[str]]:
    from pact.data import store_dir_of

    rows = []
    sources: list[tuple[str, Path]] = [("collect", store_dir_of(cfg) / "manifest.json")]
    for kind in ("cvae", "deterministic"):
        stage = layout.TRAIN_RUN_OF_MODEL_KIND[kind]
        rows_path = layout.policy_dir(cfg, kind) / "train.json"  # written by pact.train
        sources.append((stage, rows_path))
    sources.append(("calibrate", layout.policy_dir(cfg, "cvae") / "calibration.json"))
    sources += [(f"eval_{exp}", layout.eval_dir(cfg, exp) / "results.json") for exp in CONDITIONS]
    for stage, path in sources:
        found = read_provenance(path)
        shown = _under_output_dir(cfg, path)
        if found is None:
            rows.append([stage, shown, "missing", "missing", "missing"])
        else:
            # The content digest, not only the config hash: an eval extended by more trials
            # keeps its config hash (trials are cached per seed) but changes the table.
            rows.append([stage, shown, found["config_hash"], found["commit"],
                         sha256_file(path)[:16]])
    return rows


def _under_output_dir(cfg: DictConfig, path: Path) -> str:
    """``path`` relative to paths.output_dir when it lies inside it (shorter, portable)."""
    try:
        return str(Path(path).resolve().relative_to(output_dir(cfg)))
    except ValueError:
        return str(path)


def report_hash(cfg: DictConfig, provenance: list[list[str]]) -> str:
    """This stage's config hash: its own options plus the config hash and content digest of
    every input it read."""
    return config_hash(cfg.get("report"), str(cfg.preset_name),
                       [(row[2], row[4]) for row in provenance])


# -------------------------------------------------------------------------------- markdown


def _render_markdown(cfg: DictConfig, state: ReportState, runs: dict[str, EvalRun],
                     summaries: dict[str, tables.ConditionSummary], ordering: str,
                     calibration: dict[str, Any] | None, manifest: dict[str, Any] | None,
                     phase_sigma: analysis.PhaseSigma | None,
                     provenance: list[list[str]]) -> str:
    preset = str(cfg.preset_name)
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


def _calibration_section(calibration: dict[str, Any] | None) -> list[str]:
    out = ["## Calibration (sigma_min / sigma_max)", ""]
    if calibration is None:
        return out + ["calibration.json is missing.", ""]
    paper = {**PAPER_CALIBRATION, **(calibration.get("paper") or {})}
    rows = [[key, f"{float(calibration[key]):.4f}", f"{paper[key]:.3f}"]
            for key in ("sigma_min", "sigma_max")]
    for key, value in PAPER_MARGINS.items():
        if key in calibration:
            rows.append([key, f"{float(calibration[key]):.2f}", f"{value:.2f}"])
    episodes = calibration.get("episodes") or list(calibration.get("traces") or {})
    rows.append(["validation episodes used", str(len(episodes)), "10"])
    out += [render_table(["Quantity", "simulation", "paper"], rows), ""]
    if calibration.get("traces"):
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
        "preset": str(cfg.preset_name),
        "conditions": conditions,
        "paper_ordering_reproduced": reproduced,
        "calibration": None if calibration is None else {
            k: calibration[k] for k in ("sigma_min", "sigma_max")},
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
    from pact.loggers import StageLogger

    save_dir = Path(str(OmegaConf.select(cfg, "logger.dir", default=state.out_dir)))
    logger = StageLogger(cfg, f"report-{cfg.preset_name}", save_dir / "report")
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
