"""Adaptive stiffness from the spread of sampled action chunks: plain NumPy, no torch/pybullet.

The same code drives the simulated and (in principle) a real FR3:

- ``deviation``: per_offset_sigma -> weighted_sigma -> ema_update -> min_max_normalise,
  ``ActionDeviationSignal`` (the EMA state) and ``calibrate_thresholds``;
- ``stiffness``: alpha_target_from_sigma, slew_limit, stiffness_blend, ``AdaptiveStiffness``,
  ``FixedGains`` and ``gain_controller_from_config``;
- ``ensemble``: ``TemporalEnsembler`` (ACT-style exponential weights);
- ``runtime``: ``PolicyRuntime``, the policy's scheduler with its fault handling (an agent);
- ``runtime_records``: its event names, per-step records and in-flight entries;
- ``loop``: the episode runner (``TickSchedule``, ``interpolate_target``, ``run_step``,
  ``run_episode``): the one 500 Hz loop that the sim, a replay and a real robot share;
- ``recorder``: ``EpisodeRecorder``, one row per 30 Hz step for datasets and traces;
- ``replay``: ``ReplayRobot``, a recorded episode as a robot (offline calibration);
- ``profiles``: the paper's Table I gains.
- ``config``: the typed ``controller`` config section (plain dataclasses; ``pact.config.registry``
  registers them with Hydra).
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
from pact.control.loop import TickSchedule, interpolate_target, run_episode, run_step
from pact.control.recorder import EpisodeRecorder
from pact.control.replay import ReplayRobot
from pact.control.runtime import PolicyRuntime, RuntimeConfig
from pact.control.runtime_records import FAULT_EVENTS, StepRecord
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
    "EpisodeRecorder",
    "FixedGains",
    "PolicyRuntime",
    "ReplayRobot",
    "RuntimeConfig",
    "StepRecord",
    "TemporalEnsembler",
    "TickSchedule",
    "alpha_target_from_sigma",
    "calibrate_thresholds",
    "ema_update",
    "ensemble_weights",
    "gain_controller_from_config",
    "interpolate_target",
    "min_max_normalise",
    "offset_weights",
    "per_offset_sigma",
    "run_episode",
    "run_step",
    "slew_limit",
    "stiffness_blend",
    "weighted_sigma",
]
