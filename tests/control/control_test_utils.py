"""Test helper: a ``RuntimeConfig`` from the flat names the runtime tests speak in."""

from __future__ import annotations

import dataclasses

from pact.control.config import ControllerConfig, SafetyConfig
from pact.control.runtime_config import LatencyModel, RuntimeConfig

SAFETY_KEYS = {f.name for f in dataclasses.fields(SafetyConfig)}
LATENCY_KEYS = {f.name for f in dataclasses.fields(LatencyModel)}


def runtime_config(*, execute_prior_mean: bool = False, external_torque_limit=None,
                   **settings) -> RuntimeConfig:
    """The paper's controller with ``settings`` applied by name: safety keys into
    ``controller.safety``, ``delay_by_latency`` / ``inference_latency_s`` into the latency model,
    the rest into the controller. tau_ext's plausibility limit is off unless given (the fake
    policies encode the step number in tau_ext)."""
    safety = {k: settings.pop(k) for k in list(settings) if k in SAFETY_KEYS}
    latency = {k: settings.pop(k) for k in list(settings) if k in LATENCY_KEYS}
    limit = None if external_torque_limit is None else list(external_torque_limit)
    controller = ControllerConfig(
        execute="prior_mean" if execute_prior_mean else "sample",
        safety=SafetyConfig(external_torque_limit=limit, **safety), **settings)
    return RuntimeConfig(controller, LatencyModel(**latency))
