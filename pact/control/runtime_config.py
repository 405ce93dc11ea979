"""What the policy runtime (``PolicyRuntime``) reads: the controller's own typed config, and the
eval's latency model. Plain Python and NumPy.

There is one source of the loop's settings: ``pact.control.config.ControllerConfig`` (rates,
inference and dispatch periods, M, the executed chunk, ensembling, safety), the same dataclass the
Hydra schema validates. ``RuntimeConfig`` holds it, it does not copy it; ``from_mapping`` builds
it from a resolved ``controller`` section.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from pact.control.config import ControllerConfig


@dataclass(frozen=True)
class LatencyModel:
    """When an inference result is applied (the eval's settings, ``pact.config.stages.EvalConfig``).

    Args:
        delay_by_latency: apply a result floor(latency * obs_hz) steps after its observation, as
            a real robot would feel it (false: at once).
        inference_latency_s: the latency that delay applies (s), fixed so a trial is
            reproducible; None: the measured one.
    """

    delay_by_latency: bool = False
    inference_latency_s: float | None = None

    def __post_init__(self) -> None:
        latency = self.inference_latency_s
        if latency is not None and not (math.isfinite(latency) and latency >= 0):
            raise ValueError(f"inference_latency_s={latency}: must be >= 0 s or None (measured)")


@dataclass(frozen=True)
class RuntimeConfig:
    """The controller config (the paper's by default) and the latency model of one runtime."""

    controller: ControllerConfig = field(default_factory=ControllerConfig)
    latency: LatencyModel = field(default_factory=LatencyModel)

    @property
    def execute_prior_mean(self) -> bool:
        """controller.execute == prior_mean: sample_fn returns M + 1 chunks, row 0 the prior-mean
        chunk that drives the robot and rows 1..M the samples that drive the signal."""
        return self.controller.execute == "prior_mean"

    @classmethod
    def from_mapping(cls, cfg: Mapping[str, Any], delay_by_latency: bool = False,
                     inference_latency_s: float | None = None) -> RuntimeConfig:
        """From a resolved ``conf/controller/*.yaml`` mapping and the eval's latency settings."""
        return cls(controller_from_mapping(cfg),
                   LatencyModel(bool(delay_by_latency), None if inference_latency_s is None
                                else float(inference_latency_s)))


# The keys the loop reads; a controller section without one of them is refused, naming it.
# (Other ControllerConfig fields are the gain controller's: a mapping may leave them out.)
LOOP_KEYS = ("num_samples", "execute", "inference_every", "dispatch_every", "rates", "ensemble",
             "safety")


def controller_from_mapping(cfg: Mapping[str, Any]) -> ControllerConfig:
    """The ``ControllerConfig`` of a resolved controller section (its kind's own keys, such as
    ``low`` / ``high`` / ``gains``, are the gain controller's and are left out)."""
    return _build(ControllerConfig, cfg, "controller", required=LOOP_KEYS)


def _build(cls: type, cfg: Mapping[str, Any], where: str,
           required: tuple[str, ...] | None = None) -> Any:
    """``cls`` from the mapping's keys for its fields, sections built recursively; a missing key
    of ``required`` (None: every field) is an error naming it."""
    hints = typing.get_type_hints(cls)
    values = {}
    for f in dataclasses.fields(cls):
        if f.name not in cfg:
            if required is not None and f.name not in required:
                continue  # the schema's default
            raise ValueError(f"{where}.{f.name}: missing")
        value = cfg[f.name]
        section = hints[f.name]
        if dataclasses.is_dataclass(section):
            if not isinstance(value, Mapping):
                raise ValueError(f"{where}.{f.name}: expected a section, got {value!r}")
            value = _build(section, value, f"{where}.{f.name}")
        elif isinstance(value, list | tuple):
            value = list(value)
        values[f.name] = value
    try:
        return cls(**values)
    except TypeError as error:
        raise ValueError(f"{where}: {error}") from None
