"""``python -m pact.report``: report.md, figures and videos of a preset's pipeline outputs.

``python -m pact.report sweep=<multirun dir>`` aggregates a Hydra eval sweep instead.
Everything is built by :mod:`pact.reporting`; this is its entry point.
"""

from __future__ import annotations

from pathlib import Path

from omegaconf import DictConfig

from pact.cli import entry_point


def run(cfg: DictConfig) -> Path:
    from pact.reporting import build_report, build_sweep_report

    sweep = cfg.get("sweep") or cfg.report.get("sweep")
    path = build_sweep_report(cfg, sweep) if sweep else build_report(cfg)
    print(f"report: {path}")
    return path


main = entry_point(run)

if __name__ == "__main__":
    main()
