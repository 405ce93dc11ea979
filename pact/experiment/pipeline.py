"""``python -m pact.pipeline preset=small``: from nothing to the paper's table and figures.

Stages: collect -> train proposed -> [DAgger rounds] -> train factr -> calibrate -> eval proposed,
ablation, factr -> report. Each stage is the same function its own entry point runs, composed
with that stage's ``+exp=...`` on top of the pipeline's overrides, and each skips when its output
exists and records the same config hash, so a re-run after an interrupt resumes where it stopped.

DAgger rounds (``pipeline.dagger_rounds``, issue 15; 0 in the paper's presets): round r collects
``<data.name>_dagger<r>`` with round r-1's policy driving and the expert labelling
(``collect_dagger<r>``, pact.experiment.dagger), then trains on the expert store plus rounds 1..r
into ``<paths.runs_dir>_dagger<r>`` (``train_dagger<r>``; with ``pipeline.dagger_steps`` it
fine-tunes round r-1's weights). Every later stage reads the last round's runs: the printed
commands of each stage (logged) are what runs it alone.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from rich.console import Console
from rich.table import Table

from pact.common.errors import PactError
from pact.config.cli import CONF_DIR

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Stage:
    name: str
    module: str  # pact.<module>.run(cfg)
    exp: str | None  # +exp=... composed on top of the pipeline's overrides
    after_dagger: bool = True  # reads the last DAgger round's runs and stores
    per_round: bool = False  # runs once per DAgger round (none when dagger_rounds = 0)


STAGES = (
    Stage("collect", "collect", None, after_dagger=False),
    Stage("train_proposed", "train", "proposed", after_dagger=False),
    Stage("collect_dagger", "collect", None, per_round=True),
    Stage("train_dagger", "train", "proposed", per_round=True),
    Stage("train_factr", "train", "factr"),
    Stage("calibrate", "calibrate", "proposed"),
    Stage("eval_proposed", "eval", "proposed"),
    Stage("eval_ablation", "eval", "ablation"),
    Stage("eval_factr", "eval", "factr"),
    Stage("eval_oracle", "eval", "oracle"),  # issue 15's competence check; not in the default
    Stage("report", "report", None),
)


@dataclass(frozen=True)
class PlannedStage:
    name: str  # the stage's name, with the round for a per-round stage (train_dagger1)
    stage: Stage
    overrides: tuple[str, ...]  # on top of the pipeline's own


def _round_runs_dir(base: DictConfig, round_number: int) -> str:
    root = str(Path(str(base.paths.runs_dir)).expanduser().resolve())
    return root if round_number == 0 else f"{root}_dagger{round_number}"


def round_overrides(base: DictConfig, round_number: int) -> list[str]:
    """What points a stage at round r's runs and data (round 0: the expert store alone)."""
    if round_number == 0:
        return []
    stores = [*base.data.aggregate,
              *(f"{base.data.name}_dagger{i}" for i in range(1, round_number + 1))]
    return [f"paths.runs_dir={_round_runs_dir(base, round_number)}",
            f"data.aggregate=[{','.join(stores)}]"]


def first_training_overrides(base: DictConfig, stage: Stage) -> list[str]:
    """train_proposed's steps when DAgger rounds follow it (pipeline.first_steps): it only
    drives round 1's rollouts, and round 1 fine-tunes it."""
    steps = base.pipeline.first_steps
    if stage.name != "train_proposed" or steps is None or int(base.pipeline.dagger_rounds) == 0:
        return []
    return [f"trainer.max_steps={int(steps)}"]


def _round_stage_overrides(base: DictConfig, overrides: list[str], stage: Stage,
                           round_number: int) -> list[str]:
    if stage.module == "collect":  # round r-1's policy drives, the expert labels
        return [f"data.name={base.data.name}_dagger{round_number}", "data.dagger.policy=auto",
                f"data.dagger.round={round_number}",
                f"paths.runs_dir={_round_runs_dir(base, round_number - 1)}"]
    if base.pipeline.dagger_steps is None:  # a full training from scratch
        return round_overrides(base, round_number)
    from pact.common import layout

    previous = compose_stage([*overrides, *round_overrides(base, round_number - 1)], stage.exp)
    return [*round_overrides(base, round_number),  # fine-tune round r-1's weights
            f"trainer.init_from={layout.policy_dir(previous)}",
            f"trainer.max_steps={int(base.pipeline.dagger_steps)}"]


def plan(overrides: list[str], wanted: list[str]) -> list[PlannedStage]:
    """The stages to run, in order, each with its overrides (per-round stages once per round)."""
    base = compose_stage(overrides, None)
    rounds = int(base.pipeline.dagger_rounds)
    final = tuple(round_overrides(base, rounds))
    planned = []
    for stage in STAGES:
        if stage.per_round:
            continue
        if stage.name in wanted:
            own = final if stage.after_dagger else tuple(first_training_overrides(base, stage))
            planned.append(PlannedStage(stage.name, stage, own))
        if stage.name == "train_proposed":  # the rounds follow the first training
            for r in range(1, rounds + 1):
                planned += [PlannedStage(f"{s.name}{r}", s,
                                         tuple(_round_stage_overrides(base, overrides, s, r)))
                            for s in STAGES if s.per_round and s.name in wanted]
    return planned


def _user_overrides() -> list[str]:
    """The pipeline's own command-line overrides, minus any +exp (each stage sets its own)."""
    try:
        overrides = list(HydraConfig.get().overrides.task)
    except ValueError:  # not running under Hydra (tests call run() directly)
        return []
    return [o for o in overrides if not o.lstrip("+~").startswith("exp=")]


def compose_stage(overrides: list[str], exp: str | None) -> DictConfig:
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    import pact.config.registry  # noqa: F401  (registers the schema)

    extra = [f"+exp={exp}"] if exp else []
    if GlobalHydra.instance().is_initialized():  # inside the pipeline's own Hydra app
        return compose(config_name="config", overrides=[*overrides, *extra])
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose(config_name="config", overrides=[*overrides, *extra])


def _stage_module(verb: str):
    """The library module behind ``python -m pact.<verb>`` (its ``run`` and ``up_to_date``)."""
    if verb == "collect":
        from pact.experiment import collection as module
    elif verb == "train":
        from pact.training import runner as module
    elif verb == "calibrate":
        from pact.experiment import calibration as module
    elif verb == "eval":
        from pact.experiment import evaluation as module
    elif verb == "report":
        from pact.reporting import stage as module
    else:
        raise ValueError(f"pipeline: no stage module for verb {verb!r}")
    return module


def _table(planned: list[PlannedStage], status: dict[str, str],
           seconds: dict[str, float]) -> Table:
    table = Table(title="pact pipeline")
    table.add_column("stage")
    table.add_column("status")
    table.add_column("wall time", justify="right")
    for step in planned:
        wall = f"{seconds[step.name]:.0f} s" if step.name in seconds else ""
        table.add_row(step.name, status.get(step.name, "pending"), wall)
    return table


def _command(step: PlannedStage, overrides: list[str]) -> str:
    exp = [f"+exp={step.stage.exp}"] if step.stage.exp else []
    return " ".join(["python -m", f"pact.{step.stage.module}", *exp, *overrides, *step.overrides])


def run(cfg: DictConfig) -> dict[str, str]:
    console = Console()
    wanted = list(cfg.pipeline.stages)
    unknown = sorted(set(wanted) - {s.name for s in STAGES})
    if unknown:
        raise PactError(f"pipeline.stages: unknown stage(s) {unknown}; "
                        f"known: {[s.name for s in STAGES]}")
    overrides = _user_overrides()
    planned = plan(overrides, wanted)
    status = {step.name: "pending" for step in planned}
    seconds: dict[str, float] = {}
    for step in planned:
        status[step.name] = "running"
        console.print(_table(planned, status, seconds))
        console.rule(f"[bold]{step.name}")
        log.info("stage %s: %s", step.name, _command(step, overrides))
        start = time.perf_counter()
        stage_cfg = compose_stage([*overrides, *step.overrides], step.stage.exp)
        module = _stage_module(step.stage.module)
        if module.up_to_date(stage_cfg):
            status[step.name] = "skipped (up to date)"
            seconds[step.name] = time.perf_counter() - start
            continue
        result = module.run(stage_cfg)
        seconds[step.name] = time.perf_counter() - start
        status[step.name] = "done"
        log.info("stage %s -> %s (%.1f s)", step.name, result, seconds[step.name])
    console.print(_table(planned, status, seconds))
    base = compose_stage(overrides, None)
    _print_outcome(console, compose_stage(
        [*overrides, *round_overrides(base, int(base.pipeline.dagger_rounds))], None))
    return status


def _print_outcome(console: Console, cfg: DictConfig) -> None:
    """The table of the three conditions and where the report is."""
    from pact.common import layout

    report = layout.report_dir(cfg) / layout.REPORT_MD_NAME
    rows = [layout.eval_dir(cfg, exp) / layout.RESULTS_MD_NAME
            for exp in ("proposed", "ablation", "factr")]
    lines = [path.read_text().splitlines() for path in rows if path.is_file()]
    if lines:
        console.print("\n".join([*lines[0][:2], *(table[2] for table in lines)]))
    if report.is_file():
        console.print(f"report: {report}")
