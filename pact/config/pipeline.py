"""The ``pipeline`` section: the stages ``python -m pact.pipeline`` runs, and its DAgger rounds."""

from __future__ import annotations

from dataclasses import dataclass, field

from pact.config.stages import _at_least

DEFAULT_STAGES = ("collect", "train_proposed", "collect_dagger", "train_dagger", "train_factr",
                  "calibrate", "eval_proposed", "eval_ablation", "eval_factr", "report")


@dataclass
class PipelineConfig:
    """``python -m pact.pipeline``.

    Args:
        stages: the stages run, in pipeline order (names: pact/experiment/pipeline.py STAGES; the
            optional eval_oracle runs the phase oracle, issue 15's competence check).
        dagger_rounds: DAgger rounds after the first training (0: the paper's pipeline). Round
            r collects ``<data.name>_dagger<r>`` with round r-1's policy driving
            (pact.experiment.dagger) and trains on the expert store plus rounds 1..r into
            ``<paths.runs_dir>_dagger<r>``; FACTR, calibration, evaluation and the report use the
            last round's.
        dagger_steps: optimiser steps of a round's training, which then starts from round
            r-1's weights (trainer.init_from; null: trainer.max_steps from scratch).
        first_steps: optimiser steps of the first training (train_proposed) when DAgger rounds
            follow; that policy only drives round 1's rollouts (null: trainer.max_steps).
            Without rounds it is the evaluated policy and trains trainer.max_steps.
    """

    stages: list[str] = field(default_factory=lambda: list(DEFAULT_STAGES))
    dagger_rounds: int = 0
    dagger_steps: int | None = None
    first_steps: int | None = None

    def __post_init__(self) -> None:
        _at_least("pipeline", self, 0, "dagger_rounds")
        _at_least("pipeline", self, 1, "dagger_steps", "first_steps")
