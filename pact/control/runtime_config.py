"""Rates and fault handling of the policy runtime (``PolicyRuntime``), flattened for the loop.

``RuntimeConfig.from_mapping`` reads a resolved ``controller`` config section (the typed
``pact.control.config.ControllerConfig``); its defaults are that schema's defaults, so there is
one source of them. Plain Python and NumPy.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pact.control.config import ControllerConfig
from pact.control.profiles import NUM_JOINTS

_DEFAULT = ControllerConfig()  # the single source of the runtime's defaults


@dataclass(frozen=True)
class RuntimeConfig:
    """Rates and fault handling of the loop; defaults are the paper's."""

    obs_hz: float = float(_DEFAULT.rates.obs_hz)
    control_hz: float = float(_DEFAULT.rates.control_hz)
    inference_every: int = _DEFAULT.inference_every  # observation steps between inferences
    dispatch_every: int = _DEFAULT.dispatch_every  # observation steps per dispatched segment
    ensemble_window: int = _DEFAULT.ensemble.window  # steps of each candidate kept (1 s)
    ensemble_decay: float = _DEFAULT.ensemble.decay
    ensemble_max_predictions: int = _DEFAULT.ensemble.max_predictions
    num_samples: int | None = None  # expected M; None accepts any
    # controller.execute == prior_mean: sample_fn returns M + 1 chunks, row 0 the prior-mean
    # chunk that drives the robot and rows 1..M the samples that drive the signal
    execute_prior_mean: bool = False
    delay_by_latency: bool = False  # apply a result floor(latency * obs_hz) steps late
    # the latency delay_by_latency applies (s), fixed so a trial is reproducible; None: measured
    inference_latency_s: float | None = None
    late_after_steps: int | None = _DEFAULT.safety.late_after_steps  # later than this: a fault
    hold_on_fault: bool = _DEFAULT.safety.hold_on_fault  # hold the last valid target on a fault
    black_image_max: int | None = _DEFAULT.safety.black_image_max  # brightest pixel <= this: black
    frozen_image_steps: int = _DEFAULT.safety.frozen_image_steps  # identical frames: frozen
    external_torque_limit: tuple[float, ...] | None = None  # |tau_ext| beyond this: implausible

    def __post_init__(self) -> None:
        for name in ("obs_hz", "control_hz"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"rates.{name}={value}: must be a positive rate in Hz")
        for name in ("inference_every", "dispatch_every", "ensemble_window",
                     "ensemble_max_predictions"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name}={getattr(self, name)}: must be >= 1")
        latency = self.inference_latency_s
        if latency is not None and not (math.isfinite(latency) and latency >= 0):
            raise ValueError(f"inference_latency_s={latency}: must be >= 0 s or None (measured)")
        if self.num_samples is not None and self.num_samples < 1:
            raise ValueError(f"num_samples={self.num_samples}: must be >= 1")
        if self.late_after_steps is not None and self.late_after_steps < 0:
            raise ValueError(f"late_after_steps={self.late_after_steps}: must be >= 0 or null")
        if self.frozen_image_steps < 0:
            raise ValueError(f"frozen_image_steps={self.frozen_image_steps}: must be >= 0")
        if self.dispatch_every > self.ensemble_window:
            raise ValueError(
                f"dispatch_every={self.dispatch_every} > ensemble window {self.ensemble_window}: "
                "a segment would reach past every stored prediction"
            )
        if self.external_torque_limit is not None:
            limit = np.asarray(self.external_torque_limit, dtype=np.float64)
            if limit.shape not in ((), (NUM_JOINTS,)) or np.any(~(limit > 0)):
                raise ValueError(
                    f"external_torque_limit={self.external_torque_limit}: expected a positive "
                    f"number or {NUM_JOINTS} of them"
                )

    @classmethod
    def from_mapping(
        cls, cfg: Mapping[str, Any], delay_by_latency: bool = False,
        inference_latency_s: float | None = None,
    ) -> RuntimeConfig:
        """From a resolved ``conf/controller/*.yaml`` mapping (keys named as in the YAML) and the
        eval's ``delay_by_latency`` / ``inference_latency_s`` (``pact.schema.EvalConfig``)."""

        def get(section: str | None, key: str) -> Any:
            node = cfg if section is None else cfg.get(section)
            where = key if section is None else f"{section}.{key}"
            if not isinstance(node, Mapping) or key not in node:
                raise ValueError(f"controller.{where}: missing")
            return node[key]

        limit = get("safety", "external_torque_limit")
        try:
            return cls(
                obs_hz=float(get("rates", "obs_hz")),
                control_hz=float(get("rates", "control_hz")),
                inference_every=int(get(None, "inference_every")),
                dispatch_every=int(get(None, "dispatch_every")),
                ensemble_window=int(get("ensemble", "window")),
                ensemble_decay=float(get("ensemble", "decay")),
                ensemble_max_predictions=int(get("ensemble", "max_predictions")),
                num_samples=int(get(None, "num_samples")),
                execute_prior_mean=_execute_mode(get(None, "execute")) == "prior_mean",
                delay_by_latency=bool(delay_by_latency),
                inference_latency_s=None if inference_latency_s is None
                else float(inference_latency_s),
                late_after_steps=_optional_int(get("safety", "late_after_steps")),
                hold_on_fault=bool(get("safety", "hold_on_fault")),
                black_image_max=_optional_int(get("safety", "black_image_max")),
                frozen_image_steps=int(get("safety", "frozen_image_steps")),
                external_torque_limit=None if limit is None else tuple(
                    float(x) for x in np.atleast_1d(limit)),
            )
        except (TypeError, ValueError) as error:
            raise ValueError(f"controller config: {error}") from None


def _execute_mode(value: Any) -> str:
    from pact.control.config import EXECUTE_MODES

    if value not in EXECUTE_MODES:
        raise ValueError(f"execute={value!r}: expected one of {EXECUTE_MODES}")
    return str(value)


def _optional_int(value: Any) -> int | None:
    return None if value is None else int(value)
