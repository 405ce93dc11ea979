"""``python -m pact.bench [preset=...]``: what each part of the loop costs, against its budget.

The paper's loop has hard budgets: one inference every 133 ms that samples M = 10 chunks, and a
control tick every 2 ms. This stage measures, each as a median and p90 over repeated runs after
warm-up (``bench.repeats``, ``bench.warmup``):

- inference at every size of ``bench.sizes`` (batched M vs M sequential vs deterministic; CPU,
  and CUDA when present);
- the control tick (``AdaptiveStiffness.tick`` plus the impedance law);
- simulation (ticks per second in contact, real-time factor of whole trials);
- training (seconds per step, samples per second, peak memory) at every size;
- collection (episodes per minute, bytes per episode);

each in its own process (peak resident memory per process), and writes
``${paths.output_dir}/bench/bench.json`` with the machine, the goals met or missed, and a table.
``bench.sections=[control,inference]`` runs a subset. See pact/benchmarks/ for each part.
"""

from __future__ import annotations

import datetime
import logging
import sys
from pathlib import Path
from typing import Any

from omegaconf import DictConfig

from pact.common.errors import PactError
from pact.common.layout import BENCH_NAME
from pact.common.utils import atomic_write_json, config_hash, git_commit, output_dir

log = logging.getLogger(__name__)
BENCH_FILE = BENCH_NAME


def assemble(cfg: DictConfig, settings, specs: dict[str, Any],
             results: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Job results -> the bench.json document (sections keyed by size where sized)."""
    from pact.benchmarks.sizes import describe, model_config
    from pact.benchmarks.table import goals
    from pact.benchmarks.timing import machine_info, peak_rss_mb

    sections: dict[str, Any] = {}
    for key, result in results.items():
        section, _, size = key.partition("/")
        if size:
            sections.setdefault(section, {})[size] = result
        else:
            sections[section] = result
    machine = machine_info(settings.threads)
    memory = {key: result["peak_rss_mb"] for key, result in results.items()
              if "peak_rss_mb" in result}
    memory["bench process"] = peak_rss_mb()  # the parent; with bench.isolate=false, everything
    return {
        "preset": str(cfg.preset_name),
        "created": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "commit": git_commit(),
        "config_hash": config_hash(cfg.bench, cfg.model, cfg.sim, cfg.controller),
        "machine": machine,
        "settings": {k: getattr(settings, k) for k in settings.__dataclass_fields__},
        "sizes": {name: describe(model_config(spec["model"], where=f"preset {name}: model"))
                  for name, spec in specs.items()},
        "goals": goals(sections),
        "sections": sections,
        "memory_peak_rss_mb": memory,
    }


def command_line(arguments: list[str]) -> str:
    """The command that regenerates the figures, for the results doc: the arguments
    minus bench.tables_md and paths.output_dir, an absolute path value as ``<path>`` (committed docs
    carry no machine paths)."""
    kept = []
    for argument in arguments:
        key, _, value = argument.partition("=")
        if key.lstrip("+") in ("bench.tables_md", "paths.output_dir"):
            continue
        kept.append(f"{key}=<path>" if value.startswith("/") else argument)
    return " ".join(["python -m pact.bench", *kept])


def run(cfg: DictConfig) -> Path:
    from pact.benchmarks.runner import BenchSettings, plan_jobs, run_jobs
    from pact.benchmarks.sizes import size_specs
    from pact.benchmarks.table import print_table, write_tables_block

    settings = BenchSettings.from_config(cfg)
    sized = {"inference", "speed", "training"} & set(settings.sections)
    specs = size_specs(cfg, settings.sizes) if sized else {}
    jobs = plan_jobs(cfg, settings, specs)
    results = run_jobs(jobs, settings)
    report = assemble(cfg, settings, specs, results)
    out_path = output_dir(cfg) / "bench" / BENCH_FILE
    atomic_write_json(out_path, report)
    print_table(report)
    print(f"bench: {out_path}")
    if cfg.bench.get("tables_md"):
        write_tables_block(str(cfg.bench.tables_md), report, command_line(sys.argv[1:]))
        print(f"bench: tables written into {cfg.bench.tables_md}")
    failed = {k: v["error"] for k, v in results.items() if "error" in v}
    if failed:
        for key, result in results.items():
            if "error" in result:
                log.error("bench %s failed:\n%s", key, result["traceback"])
        raise PactError(f"bench sections failed (see {out_path}): {failed}")
    return out_path
