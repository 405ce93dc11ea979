"""The report stage (``python -m pact.report``): tables, figures and videos of the pipeline.

Entry points::

    build_report(cfg) -> Path            # ${paths.report_dir}/${preset_name}/report.md
    build_sweep_report(cfg, dir) -> Path  # ${paths.report_dir}/sweep_<dir name>/sweep.md

They load on first use (PEP 562), so a module of this package that needs no plotting (the trial
measures, ``pact.reporting.measures``, which every trial worker imports) does not bring
matplotlib and the report builders along with it.
"""

from importlib import import_module

_ENTRY_POINTS = {"build_report": "pact.reporting.build",
                 "build_sweep_report": "pact.reporting.sweep",
                 "wilson_interval": "pact.reporting.stats"}

__all__ = list(_ENTRY_POINTS)


def __getattr__(name: str):
    if name in _ENTRY_POINTS:
        return getattr(import_module(_ENTRY_POINTS[name]), name)
    raise AttributeError(f"module 'pact.reporting' has no attribute {name!r}")
