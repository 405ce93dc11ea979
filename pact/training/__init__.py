"""Training the policies with Lightning: the module, FACTR's curriculum callback, export."""

from pact.training.callbacks import CurriculumCallback, SampledChunkPlotCallback
from pact.training.export import export_policy
from pact.training.module import PolicyModule
from pact.training.trainer import build_module, build_trainer

__all__ = [
    "CurriculumCallback",
    "PolicyModule",
    "SampledChunkPlotCallback",
    "build_module",
    "build_trainer",
    "export_policy",
]
