"""Typed schema of the config tree, registered in Hydra's ConfigStore.

Every section is a documented dataclass and the dataclasses are the defaults
(``pact/config/stages.py`` for the stages, ``pact/model/config.py``, ``pact/control/config.py``);
``conf/**/*.yaml`` only selects and overrides. Registered here:

- ``config_schema``: the root (listed first in ``conf/config.yaml``'s defaults);
- ``controller/base_adaptive`` and ``controller/base_fixed``: the two controller schemas, each
  ``conf/controller/*.yaml`` starts its defaults list with one;
- ``controller/profile/{low,medium,high}``: Table I from ``pact.control.profiles``
  (``profile@gains: medium`` in a defaults list).

A misspelt key (``controller.sigma_mni=0.1``) or a wrong type (``trainer.lr=fast``) fails while
composing, with Hydra's message naming the key; :func:`validate_config` then builds every typed
section, so a bad value (``controller.gamma=2``) fails naming its key before any stage starts.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from pact.common.errors import PactError
from pact.common.layout import DEFAULT_HARNESS
from pact.config.bench import BenchConfig
from pact.config.diagnose import DiagnoseConfig
from pact.config.mechanism import MechanismConfig
from pact.config.pipeline import PipelineConfig
from pact.config.stages import (
    LOGGER_KINDS,
    CalibrateConfig,
    DataConfig,
    EvalConfig,
    LoggerConfig,
    PathsConfig,
    ReportConfig,
    TrainerConfig,
)
from pact.control.config import (
    AdaptiveControllerConfig,
    ControllerConfig,
    FixedControllerConfig,
    profile_config,
)
from pact.control.profiles import TABLE_I
from pact.model.config import EnsembleConfig, ModelConfig
from pact.robot.config import RobotBridgeConfig
from sim.config import HumanConfig, SimConfig, as_human_config, as_sim_config

__all__ = ["LOGGER_KINDS", "TYPED_SECTIONS", "ConfigSchema", "validate_config"]


@dataclass
class ConfigSchema:
    """The root of the config tree.

    Args:
        seed: seeds training, the collection plan and the evaluation partners.
        preset_name: the preset (smoke | small | paper): the sizes; names the runs and report
            folders.
        recipe_name: the recipe (paper | measured, set by ``recipe=``): the training choices.
        preset_recipe: the recipe the preset's numbers were measured with, which it selects by
            default (``preset=small``: measured); another recipe's runs, reports and evals sit in
            ``<preset>_<recipe>`` folders (``preset=small recipe=paper``: ``small_paper``).
        harness_name: the harness (v1 | v2 | v3: partner model, sensing and scoring, set by
            ``harness=``);
            runs, reports and stores of different harnesses never share a folder.
        policy: an exported policy directory for calibrate / eval, or a scripted policy
            (expert, hold, wrong); null: the preset's trained policy.
        exp_name: the condition (proposed | ablation | factr | expert), set by +exp=...
        ckpt_path: a Lightning checkpoint to resume training from exactly (null: the run's own
            last.ckpt, if any).
        sweep: python -m pact.report sweep=<multirun dir> (the same as report.sweep).
        paths: where artefacts live (PathsConfig).
        logger: experiment logging (LoggerConfig).
        eval: the evaluation protocol (EvalConfig).
        data: the demonstration store (DataConfig).
        sim: the simulated world (sim/config.py).
        human: the partner model (sim/config.py).
        controller: gains, signal and loop (AdaptiveControllerConfig | FixedControllerConfig).
        model: the policy network (ModelConfig).
        trainer: optimisation and the Lightning Trainer (TrainerConfig).
        calibrate: sigma_min / sigma_max calibration (CalibrateConfig).
        report: the report stage (ReportConfig).
        pipeline: the pipeline's stages (PipelineConfig).
        bench: the bench stage (BenchConfig).
        mechanism: the mechanism gate (MechanismConfig).
        robot: the real-FR3 bridge of pact.deploy (RobotBridgeConfig).
        diagnose: the offline fit diagnosis (DiagnoseConfig).
        ensemble: ensemble disagreement, +exp=ensemble (EnsembleConfig).
    """

    seed: int = 0
    preset_name: str = "small"
    recipe_name: str = "paper"
    preset_recipe: str = "paper"
    harness_name: str = DEFAULT_HARNESS
    policy: Any = None  # exported policy dir, or a scripted policy name (hold, wrong)
    exp_name: str = "none"
    ckpt_path: Any = None
    sweep: Any = None
    paths: PathsConfig = field(default_factory=PathsConfig)
    logger: LoggerConfig = field(default_factory=LoggerConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    data: DataConfig = field(default_factory=DataConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    human: HumanConfig = field(default_factory=HumanConfig)
    # base_adaptive or base_fixed, picked by the controller option's defaults list
    controller: ControllerConfig = MISSING
    model: ModelConfig = field(default_factory=ModelConfig)
    trainer: TrainerConfig = field(default_factory=TrainerConfig)
    calibrate: CalibrateConfig = field(default_factory=CalibrateConfig)
    report: ReportConfig = field(default_factory=ReportConfig)
    pipeline: PipelineConfig = field(default_factory=PipelineConfig)
    bench: BenchConfig = field(default_factory=BenchConfig)
    mechanism: MechanismConfig = field(default_factory=MechanismConfig)
    robot: RobotBridgeConfig = field(default_factory=RobotBridgeConfig)
    diagnose: DiagnoseConfig = field(default_factory=DiagnoseConfig)
    ensemble: EnsembleConfig = field(default_factory=EnsembleConfig)


# The sections validate_config builds with OmegaConf; sim and human are built by sim/'s own
# loader (sim/ imports nothing from pact or Hydra), which names the key the same way.
TYPED_SECTIONS = ("paths", "logger", "eval", "data", "controller", "model", "trainer",
                  "calibrate", "report", "pipeline", "bench", "mechanism", "robot",
                  "diagnose", "ensemble")


def register_configs() -> None:
    """Store the schemas and Table I's profiles in Hydra's ConfigStore (idempotent)."""
    store = ConfigStore.instance()
    store.store(name="config_schema", node=ConfigSchema)
    store.store(group="controller", name="base_adaptive", node=AdaptiveControllerConfig)
    store.store(group="controller", name="base_fixed", node=FixedControllerConfig)
    for name in TABLE_I:
        store.store(group="controller/profile", name=name, node=profile_config(name))


register_configs()


def validate_config(cfg: DictConfig) -> None:
    """Build every typed section, so a bad value fails naming its key (PactError)."""
    for section in TYPED_SECTIONS:
        if section not in cfg:
            continue
        try:
            OmegaConf.to_object(cfg[section])
        except ValueError as err:  # a __post_init__ check: the message names the key
            raise PactError(str(err)) from None
        except OmegaConfBaseException as err:  # e.g. an interpolation that does not resolve
            raise PactError(f"{section}: {err}") from None
    for section, build in (("sim", as_sim_config), ("human", as_human_config)):
        if section in cfg:
            try:
                build(OmegaConf.to_container(cfg[section], resolve=True))
            except ValueError as err:  # sim.config_loader.ConfigError names sim.<key>
                raise PactError(str(err)) from None
