"""What ``PolicyRuntime`` counts and keeps: its event names, the per-step ``StepRecord`` and the
in-flight queue's entries (``InFlight``). Plain Python and NumPy."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from pact.control.input_checks import TORQUE_FAULTS

# Event names counted in ``PolicyRuntime.events``; the first group are faults.
FAULT_EVENTS = (
    *TORQUE_FAULTS,
    "missing_image",
    "nonfinite_image",
    "black_image",
    "frozen_image",
    "inference_error",
    "nonfinite_policy_output",
    "nonfinite_joint_target",
    "inference_late",
)
OTHER_EVENTS = (
    "inference",  # an inference ran and returned usable chunks
    "inference_skipped",  # one was due but the inputs were bad
    "inference_deferred",  # one was due but the previous result was still in flight
    "result_applied",  # a result reached the gain controller and the ensembler
    "dispatch",  # a segment of ensembled targets was dispatched
    "target_held",  # a step served the last valid target (fault, or nothing covered it)
    "target_clipped",  # a served target was clipped to the joint limits
    "fault_step",  # a step with at least one fault
)

@dataclass
class StepRecord:
    """What the runtime did at one observation step (one row of the trial log)."""

    step: int
    inference: bool = False  # an inference ran at this step (successful or not)
    latency_s: float = math.nan  # its measured latency
    applied_from_step: int | None = None  # observation step of a result applied at this step
    sigma_norm: float = math.nan  # the gain controller's answer to that result
    alpha_target: float = math.nan  # after this step's events
    dispatched: bool = False
    target_held: bool = False
    target_clipped: bool = False
    faults: list[str] = field(default_factory=list)
    error: str | None = None  # the message of a sample_fn exception

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass
class InFlight:
    """An inference result waiting for its latency to pass (or, pending, for its answer)."""

    obs_step: int
    apply_step: int | None  # None while pending
    chunks: np.ndarray | None  # (M, k+1, d_a), normalised, finite; None while pending
    joint_chunk: np.ndarray | None  # (k+1, 7), de-normalised control candidate
    late: bool
    external_torque: np.ndarray  # (7,) the tau_ext it was inferred from (a force signal reads it)
    pending: Any = None  # a robot's pending answer (poll / overdue), None once resolved
    record: StepRecord | None = None  # the launching step's record (latency filled on arrival)
