"""The ``diagnose`` section: python -m pact.diagnose (pact/training/diagnosis.py). Its own module,
as ``pact.config.mechanism``, to keep pact/config/stages.py short."""

from __future__ import annotations

from dataclasses import dataclass

from pact.config.stages import _at_least


@dataclass
class DiagnoseConfig:
    """python -m pact.diagnose: the offline fit of a policy on its store
    (pact/training/diagnosis.py).

    Args:
        stride: every stride-th window of each split is scored (1: all of them).
    """

    stride: int = 10

    def __post_init__(self) -> None:
        _at_least("diagnose", self, 1, "stride")
