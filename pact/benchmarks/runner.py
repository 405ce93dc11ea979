"""The bench's plan: which measurement runs, with which plain arguments, in which process.

Each job (a section, or a section at one model size) runs in a fresh spawned process by default
(``bench.isolate``), so its peak resident memory is its own and no section warms the caches of
the next. Jobs get plain values only; the parent resolves the config.
"""

from __future__ import annotations

import importlib
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import get_context
from typing import Any

from omegaconf import DictConfig

from pact.common.errors import PactError
from pact.common.utils import to_container
from pact.config.bench import BENCH_SECTIONS, DEFAULT_SECTIONS, BenchConfig

SECTIONS = BENCH_SECTIONS
# Sizes whose CPU figures take seconds per call get fewer repeats (bench.paper_repeats).
SLOW_SIZES = ("paper",)


@dataclass
class Job:
    key: str  # "inference/small", "control", ...
    function: str  # "module:function" under pact.benchmarks
    kwargs: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class BenchSettings:
    repeats: int
    warmup: int
    paper_repeats: int
    sizes: list[str]
    sections: list[str]
    threads: int
    thread_sweep: list[int]
    isolate: bool
    train_steps: int
    max_cpu_train_batch: int | None
    control_ticks: int
    collect_episodes: int

    @classmethod
    def from_config(cls, cfg: DictConfig) -> BenchSettings:
        """From ``cfg.bench``; a key it lacks (or sets to null) takes the default of
        pact.config.bench.BenchConfig, and BenchConfig's checks name a bad value."""
        bench = to_container(cfg.get("bench") or {})
        defaults = BenchConfig()
        values = {key: getattr(defaults, key) if bench.get(key) is None else bench[key]
                  for key in BenchConfig.__dataclass_fields__}
        values["max_cpu_train_batch"] = bench.get("max_cpu_train_batch",
                                                  defaults.max_cpu_train_batch)
        try:
            checked = BenchConfig(**values)
        except ValueError as err:
            raise PactError(str(err)) from None
        return cls(
            repeats=int(checked.repeats), warmup=int(checked.warmup),
            paper_repeats=int(checked.paper_repeats),
            sizes=[str(s) for s in checked.sizes],
            sections=list(checked.sections or DEFAULT_SECTIONS), threads=int(checked.threads),
            thread_sweep=[int(t) for t in checked.thread_sweep],
            isolate=bool(checked.isolate), train_steps=int(checked.train_steps),
            max_cpu_train_batch=checked.max_cpu_train_batch,
            control_ticks=int(checked.control_ticks),
            collect_episodes=int(checked.collect_episodes),
        )

    def repeats_for(self, size: str) -> tuple[int, int]:
        """(repeats, warm-up) at one size: the slow sizes get paper_repeats and one warm-up."""
        if size in SLOW_SIZES:
            return min(self.repeats, self.paper_repeats), min(self.warmup, 1)
        return self.repeats, self.warmup


def plan_jobs(cfg: DictConfig, settings: BenchSettings, specs: dict[str, dict[str, Any]]
              ) -> list[Job]:
    """The jobs of the chosen sections; sizes come from ``specs`` (pact.benchmarks.sizes)."""
    sim, human = to_container(cfg.sim), to_container(cfg.human)
    controller, model = to_container(cfg.controller), to_container(cfg.model)
    num_samples = int(cfg.controller.num_samples)
    seed = int(cfg.seed)
    jobs: list[Job] = []
    for section in settings.sections:
        if section == "inference":
            for size, spec in specs.items():
                repeats, warmup = settings.repeats_for(size)
                # The run's own size also sweeps thread counts (cheap sizes only).
                sweep = (settings.thread_sweep if size == str(cfg.preset_name)
                         and size not in SLOW_SIZES else [])
                jobs.append(Job(f"inference/{size}", "inference:bench_inference", dict(
                    model=spec["model"], camera=spec["camera"], repeats=repeats, warmup=warmup,
                    num_samples=num_samples, threads=settings.threads, thread_sweep=sweep,
                    ensemble_members=int(cfg.ensemble.members))))
        elif section == "speed":
            for size, spec in specs.items():
                repeats, warmup = settings.repeats_for(size)
                jobs.append(Job(f"speed/{size}", "speed:bench_speed_size", dict(
                    model=spec["model"], camera=spec["camera"], repeats=repeats, warmup=warmup,
                    num_samples=num_samples)))
            if cfg.bench.get("speed_policy"):
                jobs.append(Job("speed/trained", "speed:bench_speed_size", dict(
                    camera=(int(cfg.sim.camera.height), int(cfg.sim.camera.width)),
                    repeats=settings.repeats, warmup=settings.warmup, num_samples=num_samples,
                    policy_dir=str(cfg.bench.speed_policy))))
        elif section == "control":
            jobs.append(Job("control", "control:bench_control", dict(
                controller_cfg=controller, repeats=settings.repeats, warmup=settings.warmup,
                ticks=settings.control_ticks, num_samples=num_samples,
                chunk_size=int(cfg.model.chunk_size))))
        elif section == "simulation":
            jobs.append(Job("simulation", "simulation:bench_simulation", dict(
                sim_cfg=sim, human_cfg=human, controller_cfg=controller, model=model,
                seed=seed)))
        elif section == "training":
            for size, spec in specs.items():
                repeats, warmup = settings.repeats_for(size)
                jobs.append(Job(f"training/{size}", "training:bench_training", dict(
                    model=spec["model"], trainer=spec["trainer"],
                    steps=min(settings.train_steps, repeats), warmup=min(warmup, 1),
                    # Only the slow sizes are capped: smoke and small train on CPUs as set.
                    max_cpu_batch=(settings.max_cpu_train_batch if size in SLOW_SIZES
                                   else None), threads=settings.threads,
                    seed=seed)))
        elif section == "bridge":
            jobs.append(Job("bridge", "bridge:bench_bridge", dict(
                model=model, trainer=to_container(cfg.trainer), preset=str(cfg.preset_name),
                seconds=float(cfg.bench.bridge_seconds),
                trainings=int(cfg.bench.bridge_trainings),
                settle_s=float(cfg.bench.bridge_settle_s))))
        elif section == "collection":
            jobs.append(Job("collection", "collection:bench_collection", dict(
                data=to_container(cfg.data), sim_cfg=sim, human_cfg=human, seed=seed,
                episodes=settings.collect_episodes)))
    return jobs


def run_job(job: Job, threads: int) -> dict[str, Any]:
    """Run one job here; adds its wall time and this process's peak RSS (MB)."""
    from pact.benchmarks.timing import peak_rss_mb, set_threads

    set_threads(threads)
    module_name, function_name = job.function.split(":")
    function = getattr(importlib.import_module(f"pact.benchmarks.{module_name}"), function_name)
    started = time.perf_counter()
    result = function(**job.kwargs)
    result["job_wall_s"] = time.perf_counter() - started
    result["peak_rss_mb"] = peak_rss_mb()
    return result


def run_jobs(jobs: list[Job], settings: BenchSettings, echo=print) -> dict[str, dict[str, Any]]:
    """{job key: result or {"error": ...}}; every job runs even when an earlier one failed."""
    results: dict[str, dict[str, Any]] = {}
    context = get_context("spawn")
    for job in jobs:
        started = time.perf_counter()
        echo(f"bench: {job.key} ...")
        try:
            if settings.isolate:
                with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
                    results[job.key] = pool.submit(run_job, job, settings.threads).result()
            else:
                results[job.key] = run_job(job, settings.threads)
            results[job.key]["isolated"] = settings.isolate
        except Exception as err:  # reported in bench.json, raised after the others ran
            results[job.key] = {"error": f"{type(err).__name__}: {err}",
                                "traceback": traceback.format_exc(limit=8)}
        echo(f"bench: {job.key} done in {time.perf_counter() - started:.1f} s")
    return results
