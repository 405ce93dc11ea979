"""The ``bench`` section: python -m pact.bench (pact/benchmarks). Its own module, as
``pact.config.diagnose``, to keep pact/config/stages.py short."""

from __future__ import annotations

from dataclasses import dataclass, field

from pact.config.stages import _at_least, _fail

BENCH_SECTIONS = ("inference", "speed", "control", "simulation", "training", "collection",
                  "bridge")
# bridge starts franky-sim and two trainings (about 2 minutes): run when named only
DEFAULT_SECTIONS = ("inference", "speed", "control", "simulation", "training", "collection")

@dataclass
class BenchConfig:
    """``python -m pact.bench``: timings of the loop's parts against its budgets.

    Args:
        repeats: timed repeats per figure.
        warmup: untimed calls before them.
        sizes: model sizes (preset names) whose inference and training are measured.
        sections: sections run (null: inference, speed, control, simulation, training, collection;
            ``bridge``, the robot bridge against franky-sim, runs only when named).
        paper_repeats: repeats at paper size (a paper-size M = 10 sample takes about 1 s on CPU).
        threads: torch threads per measured process (2 thrash on 2 shared cores).
        thread_sweep: thread counts the run's own size is timed at again.
        isolate: one process per job, so each peak RSS is its own.
        train_steps: timed optimiser steps per size.
        max_cpu_train_batch: training batch cap on CPU (null: the preset's; its batch is
            recorded too).
        control_ticks: 500 Hz ticks per control timing run.
        collect_episodes: expert episodes recorded by the collection section.
        bridge_seconds: length of each bridge trial against franky-sim (s).
        bridge_trainings: training processes beside the bridge's second trial (0: quiet only).
        bridge_settle_s: how long the trainings run before that trial (past their start-up).
        tables_md: a markdown file (docs/results/performance.md) whose block between the
            bench markers (pact.benchmarks.table.TABLES_BEGIN / TABLES_END) is rewritten with
            this run's tables; null: none.
        speed_policy: a trained policy folder the speed section also measures (its candidates'
            distance from float32 means most on trained weights); null: random weights only.
    """

    repeats: int = 20
    warmup: int = 3
    sizes: list[str] = field(default_factory=lambda: ["smoke", "small", "paper"])
    sections: list[str] | None = None
    paper_repeats: int = 3
    threads: int = 1
    thread_sweep: list[int] = field(default_factory=lambda: [1, 2])
    isolate: bool = True
    train_steps: int = 5
    max_cpu_train_batch: int | None = 8
    control_ticks: int = 2000
    collect_episodes: int = 1
    bridge_seconds: float = 14.0
    bridge_trainings: int = 2
    bridge_settle_s: float = 30.0
    tables_md: str | None = None
    speed_policy: str | None = None

    def __post_init__(self) -> None:
        _at_least("bench", self, 1, "repeats", "paper_repeats", "threads", "train_steps",
                  "control_ticks", "collect_episodes", "max_cpu_train_batch")
        _at_least("bench", self, 0, "warmup")
        unknown = [s for s in self.sections or [] if s not in BENCH_SECTIONS]
        if unknown:
            _fail("bench.sections", list(self.sections or []),
                  f"unknown {unknown}; expected some of {list(BENCH_SECTIONS)}")
