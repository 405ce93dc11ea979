"""The report stage (``python -m pact.report``): tables, figures and videos of the pipeline.

Entry points::

    build_report(cfg) -> Path            # ${paths.report_dir}/${preset_name}/report.md
    build_sweep_report(cfg, dir) -> Path  # ${paths.report_dir}/sweep_<dir name>/sweep.md
"""

from pact.reporting.build import build_report
from pact.reporting.stats import wilson_interval
from pact.reporting.sweep import build_sweep_report

__all__ = ["build_report", "build_sweep_report", "wilson_interval"]
