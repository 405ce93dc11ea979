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
        delay_by_latency: apply a result `delay_steps(latency)` steps after its observation, as
            a real robot would feel it (false: at once).
        inference_latency_s: the latency that delay applies (s), fixed so a trial is
            reproducible; None: the measured one.
        camera_frame_age_s: how old the camera frame already is when its observation is taken
            (s), added to the inference latency (harness v4; 0: not modelled, v2 and v3).
        rounding: "floor" (v2, v3: a result landing within a step shapes that step) or "ceil"
            (v4: it first shapes the step after it lands, a whole step later).
    """

    delay_by_latency: bool = False
    inference_latency_s: float | None = None
    camera_frame_age_s: float = 0.0
    rounding: str = "floor"

    def __post_init__(self) -> None:
        latency = self.inference_latency_s
        if latency is not None and not (math.isfinite(latency) and latency >= 0):
            raise ValueError(f"inference_latency_s={latency}: must be >= 0 s or None (measured)")
        if not (math.isfinite(self.camera_frame_age_s) and self.camera_frame_age_s >= 0):
            raise ValueError(f"camera_frame_age_s={self.camera_frame_age_s}: must be >= 0 s")
        if self.rounding not in LATENCY_ROUNDINGS:
            raise ValueError(f"rounding={self.rounding!r}: expected one of {LATENCY_ROUNDINGS}")

    def delay_steps(self, measured_latency_s: float, obs_hz: float) -> int:
        """Whole observation steps between an observation and the step its result first
        shapes: (the fixed or measured latency + the frame's age) x obs_hz, rounded."""
        fixed = self.inference_latency_s
        latency = measured_latency_s if fixed is None else fixed
        steps = (latency + self.camera_frame_age_s) * obs_hz
        if self.rounding == "ceil":
            return math.ceil(steps - 1e-9)  # 0.1 s x 30 Hz is 3 steps, not 4 by float error
        return math.floor(steps)


LATENCY_ROUNDINGS = ("floor", "ceil")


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
                     inference_latency_s: float | None = None, camera_frame_age_s: float = 0.0,
                     rounding: str = "floor") -> RuntimeConfig:
        """From a resolved ``conf/controller/*.yaml`` mapping and the eval's latency settings."""
        return cls(controller_from_mapping(cfg),
                   LatencyModel(bool(delay_by_latency), None if inference_latency_s is None
                                else float(inference_latency_s), float(camera_frame_age_s),
                                str(rounding)))

    @classmethod
    def from_settings(cls, cfg: Mapping[str, Any], settings: Mapping[str, Any]) -> RuntimeConfig:
        """From a controller mapping and a stage's `latency_settings`."""
        return cls.from_mapping(cfg, delay_by_latency=settings["delay_by_latency"],
                                inference_latency_s=settings.get("inference_latency_s"),
                                camera_frame_age_s=settings.get("camera_frame_age_s", 0.0),
                                rounding=settings.get("latency_rounding", "floor"))


# A stage's latency settings beyond delay_by_latency and inference_latency_s: carried (and
# hashed) only where they differ from LatencyModel's defaults (harness v4), so the results of the
# earlier harnesses keep their hashes.
LATENCY_EXTRAS = ("camera_frame_age_s", "latency_rounding")


def latency_settings(eval_cfg: Mapping[str, Any]) -> dict[str, Any]:
    """The eval section's latency model as a stage's settings carry it (`LATENCY_EXTRAS`)."""
    settings: dict[str, Any] = {"delay_by_latency": bool(eval_cfg["delay_by_latency"]),
                                "inference_latency_s": eval_cfg["inference_latency_s"]}
    age = float(eval_cfg.get("camera_frame_age_s", 0.0) or 0.0)
    rounding = str(eval_cfg.get("latency_rounding", "floor"))
    if age:
        settings["camera_frame_age_s"] = age
    if rounding != "floor":
        settings["latency_rounding"] = rounding
    return settings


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
