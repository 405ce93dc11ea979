"""The `eval` section's typed config (re-exported by ``pact.config.stages`` with the others)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from pact.common import paper
from pact.control.runtime_config import LATENCY_ROUNDINGS


def _fail(key: str, value: object, rule: str) -> None:
    raise ValueError(f"{key}={value!r}: {rule}")


@dataclass
class EvalConfig:
    """The evaluation protocol (trials cycle through the directions; the same seeds across
    conditions, so each condition meets the same partners).

    Args:
        name: the eval option's name (default | faults_light | faults_heavy).
        trials_per_direction: trials per direction (paper: 15, 60 per condition).
        directions: the cycle's order (paper: right, forward, left, backward).
        seed_offset: added to trial seeds, so eval partners never reuse a demonstration seed.
        render: render the camera (learned policies need it; scripted ones can skip it).
        save_traces: write each trial's per-step trace (traces/trial_NNN.npz).
        delay_by_latency: apply each inference result floor(latency x obs_hz) steps after its
            observation (harness v2: true).
        inference_latency_s: the latency delay_by_latency applies (s), the same for every result,
            so a trial is reproducible; null: each result's measured wall-clock latency (not
            reproducible). Harness v2: 0.047 (conf/harness/v2.yaml says why).
        camera_frame_age_s: the camera frame's age added to that latency (s; harness v4: 0.033).
        latency_rounding: floor | ceil, how the delay becomes whole steps
            (pact.control.runtime_config.LatencyModel; harness v4: ceil).
        num_workers: parallel trial processes (0 or 1: serial); results identical to serial.
        faults: sensor-fault injection, probabilities per 30 Hz step (keys:
        pact/experiment/faults.py).
        phase_oracle: privileged: the gains come from the harness's true phase (low while the
            direction is determined, high otherwise; pact.experiment.agents.PhaseOracleGains), the
            targets from the policy (+exp=oracle).
    """

    name: str = "default"
    trials_per_direction: int = paper.EVAL_TRIALS_PER_DIRECTION
    directions: list[str] = field(default_factory=lambda: list(paper.DIRECTIONS))
    seed_offset: int = 100_000
    render: bool = True
    save_traces: bool = True
    delay_by_latency: bool = False
    inference_latency_s: float | None = None
    camera_frame_age_s: float = 0.0
    latency_rounding: str = "floor"
    num_workers: int = 1
    faults: dict[str, Any] = field(default_factory=dict)
    phase_oracle: bool = False

    def __post_init__(self) -> None:
        for key, minimum in (("trials_per_direction", 1), ("num_workers", 0)):  # 0, 1: serial
            value = getattr(self, key)  # an unresolved "${...}" default: no check
            if isinstance(value, (int, float)) and value < minimum:
                _fail(f"eval.{key}", value, f"must be >= {minimum}")
        latency = self.inference_latency_s
        if latency is not None and not (math.isfinite(latency) and latency >= 0):
            _fail("eval.inference_latency_s", latency, "must be >= 0 s or null")
        if not (math.isfinite(self.camera_frame_age_s) and self.camera_frame_age_s >= 0):
            _fail("eval.camera_frame_age_s", self.camera_frame_age_s, "must be >= 0 s")
        if self.latency_rounding not in LATENCY_ROUNDINGS:
            _fail("eval.latency_rounding", self.latency_rounding,
                  f"expected one of {list(LATENCY_ROUNDINGS)}")
        unknown = [d for d in self.directions if d not in paper.DIRECTIONS]
        if not self.directions or unknown:
            _fail("eval.directions", list(self.directions),
                  f"expected a non-empty list of {list(paper.DIRECTIONS)}")
