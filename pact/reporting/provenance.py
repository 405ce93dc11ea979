"""Where the report's inputs came from: each stage output's config hash, commit and digest.

The rows go to report.md's Provenance table and report.json's ``inputs``; :func:`report_hash`
folds them into the report's own config hash, so ``python -m pact.report`` is up to date only
while every input is exactly the one it was built from.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from pact.common import layout
from pact.common.utils import config_hash, output_dir
from pact.data.episode_file import sha256_file
from pact.reporting.inputs import CONDITIONS, EvalRun, read_provenance


def provenance_rows(cfg: DictConfig, runs: dict[str, EvalRun], have_manifest: bool
                    ) -> list[list[str]]:
    """One row per stage output: stage, path, config_hash, commit, sha256 (or "missing")."""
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
    return config_hash(cfg.get("report"), layout.preset_label(cfg),
                       [(row[2], row[4]) for row in provenance])
