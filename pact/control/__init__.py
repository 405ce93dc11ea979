"""Adaptive stiffness from the spread of sampled action chunks: plain NumPy, no torch/pybullet.

The same code drives the simulated and (in principle) a real FR3:

- ``deviation``: per_offset_sigma -> weighted_sigma -> ema_update -> min_max_normalise,
  ``ActionDeviationSignal`` (the EMA state) and ``calibrate_thresholds``;
- ``stiffness``: alpha_target_from_sigma, slew_limit, stiffness_blend, ``AdaptiveStiffness``,
  ``FixedGains`` and ``gain_controller_from_config``;
- ``ensemble``: ``TemporalEnsembler`` (ACT-style exponential weights);
- ``runtime``: ``PolicyRuntime``, the loop's scheduler with its fault handling;
- ``profiles``: the paper's Table I gains.
"""

from __future__ import annotations

from pact.control.deviation import (
    ActionDeviationSignal,
    calibrate_thresholds,
    ema_update,
    min_max_normalise,
    offset_weights,
    per_offset_sigma,
    weighted_sigma,
)
from pact.control.ensemble import TemporalEnsembler, ensemble_weights
from pact.control.runtime import FAULT_EVENTS, PolicyRuntime, RuntimeConfig, StepRecord
from pact.control.stiffness import (
    AdaptiveStiffness,
    FixedGains,
    alpha_target_from_sigma,
    gain_controller_from_config,
    slew_limit,
    stiffness_blend,
)

__all__ = [
    "FAULT_EVENTS",
    "ActionDeviationSignal",
    "AdaptiveStiffness",
    "FixedGains",
    "PolicyRuntime",
    "RuntimeConfig",
    "StepRecord",
    "TemporalEnsembler",
    "alpha_target_from_sigma",
    "calibrate_thresholds",
    "ema_update",
    "ensemble_weights",
    "gain_controller_from_config",
    "min_max_normalise",
    "offset_weights",
    "per_offset_sigma",
    "slew_limit",
    "stiffness_blend",
    "weighted_sigma",
]
