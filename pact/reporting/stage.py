"""``python -m pact.report``: report.md, figures and videos of a preset's pipeline outputs.

``python -m pact.report sweep=<multirun dir>`` aggregates a Hydra eval sweep instead.
Everything is built by :mod:`pact.reporting`; this is its entry point.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig


def up_to_date(cfg: DictConfig) -> bool:
    """report.json was built from exactly the stage outputs that exist now."""
    from pact.common import layout
    from pact.common.utils import read_json
    from pact.reporting.build import _load_runs
    from pact.reporting.provenance import provenance_rows, report_hash
    from pact.reporting.state import ReportState

    out = layout.report_dir(cfg)
    if cfg.get("sweep") or cfg.report.get("sweep"):
        return False
    if not ((out / layout.REPORT_MD_NAME).is_file() and (out / layout.REPORT_JSON_NAME).is_file()):
        return False
    runs = _load_runs(cfg, ReportState(out_dir=out))
    digest = report_hash(cfg, provenance_rows(cfg, runs, True))
    return read_json(out / layout.REPORT_JSON_NAME, "report summary").get("config_hash") == digest


def run(cfg: DictConfig) -> Path:
    from pact.reporting import build_report, build_sweep_report

    sweep = cfg.get("sweep") or cfg.report.get("sweep")
    path = build_sweep_report(cfg, sweep) if sweep else build_report(cfg)
    print(f"report: {path}")
    return path
