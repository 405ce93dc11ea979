"""The policy runtime: the paper's control loop as pure logic, independent of simulator and torch.

Per 30 Hz observation step the caller does::

    runtime.on_observation(step, image, external_torque)   # may run one inference
    q_d = runtime.joint_target(step)                        # (7,), always finite, within limits
    for _ in range(runtime.ticks_in_step(step)):            # 16 or 17 ticks at 500 Hz
        K, D = runtime.tick()                               # between the low and high profiles
        ...  # interpolate toward q_d, tau = K (q_d - q) - D qdot

What happens inside, with the paper's defaults (all ``RuntimeConfig`` fields):

- Inference every 4 observation steps: ``sample_fn`` gives M chunks (M, k+1, d_a) in normalised
  action space. All M go to the gain controller's ``observe`` (the action-deviation signal);
  sample 0 is the control candidate, de-normalised and stored (30 steps) in the ensembler.
- Every 12 steps (400 ms) a 12-step segment of ensembled targets is dispatched; the targets
  served until the next dispatch come from that segment.
- Optionally a result is applied only after its measured latency (``delay_by_latency``), as a
  real robot would feel it; while a result is in flight the next inference waits (one worker).

Faults, none of which ever reaches the robot as a non-finite or out-of-limit command:

- bad inputs (missing / non-finite / implausible torque, missing / non-finite / black / frozen
  image): inference is skipped (retried at the next step with valid inputs);
- ``sample_fn`` raising, a NaN policy output, a non-finite de-normalised target, a result later
  than ``late_after_steps``.

On every fault the gain controller's ``fault()`` sends alpha toward the low, compliant profile;
the next valid inference sets the target again and alpha comes back by the slew limiter. With
``hold_on_fault`` the rest of the dispatched segment is dropped and the last valid target held
until a step with valid inputs dispatches a fresh segment. Every event is counted in ``events``
and each step has a ``StepRecord`` in ``log``.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from pact.control.ensemble import TemporalEnsembler
from pact.control.profiles import NUM_JOINTS
from pact.control.stiffness import AdaptiveStiffness, FixedGains

# Event names counted in ``PolicyRuntime.events``; the first group are faults.
FAULT_EVENTS = (
    "missing_torque",
    "nonfinite_torque",
    "torque_out_of_range",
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

SampleFn = Callable[[Any, np.ndarray], np.ndarray]
DenormalizeFn = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class RuntimeConfig:
    """Rates and fault handling of the loop; defaults are the paper's."""

    obs_hz: float = 30.0
    control_hz: float = 500.0
    inference_every: int = 4  # observation steps between inference events (7.5 Hz)
    dispatch_every: int = 12  # observation steps per dispatched segment (400 ms)
    ensemble_window: int = 30  # steps of each candidate kept for ensembling (1 s)
    ensemble_decay: float = 0.25
    ensemble_max_predictions: int = 8
    num_samples: int | None = None  # expected M; None accepts any
    delay_by_latency: bool = False  # apply a result floor(latency * obs_hz) steps late
    late_after_steps: int | None = None  # a result delayed more than this is a fault
    hold_on_fault: bool = True  # hold the last valid target on a fault step
    black_image_max: int | None = 8  # integer image whose brightest pixel is <= this is black
    frozen_image_steps: int = 0  # this many identical consecutive frames = frozen (0: off)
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
        cls, cfg: Mapping[str, Any], delay_by_latency: bool = False
    ) -> RuntimeConfig:
        """From a resolved ``conf/controller/*.yaml`` mapping (keys named as in the YAML)."""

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
                delay_by_latency=bool(delay_by_latency),
                late_after_steps=_optional_int(get("safety", "late_after_steps")),
                hold_on_fault=bool(get("safety", "hold_on_fault")),
                black_image_max=_optional_int(get("safety", "black_image_max")),
                frozen_image_steps=int(get("safety", "frozen_image_steps")),
                external_torque_limit=None if limit is None else tuple(
                    float(x) for x in np.atleast_1d(limit)),
            )
        except (TypeError, ValueError) as error:
            raise ValueError(f"controller config: {error}") from None


def _optional_int(value: Any) -> int | None:
    return None if value is None else int(value)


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
class _InFlight:
    """An inference result waiting for its latency to pass."""

    obs_step: int
    apply_step: int
    chunks: np.ndarray  # (M, k+1, d_a), normalised, finite
    joint_chunk: np.ndarray  # (k+1, 7), de-normalised control candidate
    late: bool


class PolicyRuntime:
    """Scheduler of inference, ensembling, dispatch and gains for one robot (see module doc)."""

    def __init__(
        self,
        sample_fn: SampleFn,
        denormalize_fn: DenormalizeFn,
        gains: AdaptiveStiffness | FixedGains,
        joint_lower: np.ndarray,
        joint_upper: np.ndarray,
        config: RuntimeConfig | None = None,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        self.sample_fn = sample_fn
        self.denormalize_fn = denormalize_fn
        self.gains = gains
        self.config = config or RuntimeConfig()
        self.joint_lower = np.asarray(joint_lower, dtype=np.float64)
        self.joint_upper = np.asarray(joint_upper, dtype=np.float64)
        for name, limit in (("joint_lower", self.joint_lower), ("joint_upper", self.joint_upper)):
            if limit.shape != (NUM_JOINTS,) or not np.all(np.isfinite(limit)):
                raise ValueError(f"{name}: expected {NUM_JOINTS} finite values, got {limit}")
        if np.any(self.joint_lower > self.joint_upper):
            raise ValueError(f"joint_lower {self.joint_lower} exceeds joint_upper "
                             f"{self.joint_upper}")
        self._torque_limit = (
            None if self.config.external_torque_limit is None
            else np.asarray(self.config.external_torque_limit, dtype=np.float64)
        )
        self.clock = clock
        self.ensembler = TemporalEnsembler(
            self.config.ensemble_decay, self.config.ensemble_window,
            self.config.ensemble_max_predictions,
        )
        self.events: Counter[str] = Counter()
        self.log: list[StepRecord] = []
        self.latencies_s: list[float] = []
        self._ready = False

    # ------------------------------------------------------------------ trial lifecycle
    def reset(self, joint_position: np.ndarray) -> None:
        """Start a trial holding ``joint_position`` (7,), the robot's measured q."""
        q = np.asarray(joint_position, dtype=np.float64)
        if q.shape != (NUM_JOINTS,) or not np.all(np.isfinite(q)):
            raise ValueError(f"reset: joint_position must be {NUM_JOINTS} finite values, got {q}")
        self._held_target = np.clip(q, self.joint_lower, self.joint_upper)
        self.gains.reset()
        self.ensembler.reset()
        self.events.clear()
        self.log.clear()
        self.latencies_s.clear()
        self._in_flight: list[_InFlight] = []
        self._segment: dict[int, np.ndarray | None] = {}
        self._inference_due_step: int | None = None  # None: due at the first step
        self._dispatch_due_step: int | None = None
        self._redispatch = False  # a fault dropped the segment: dispatch at the next valid step
        self._last_step: int | None = None
        self._previous_image: np.ndarray | None = None
        self._identical_frames = 0
        self._ready = True

    def ticks_in_step(self, step: int) -> int:
        """500 Hz ticks in 30 Hz step n: round((n+1) f_c / f_o) - round(n f_c / f_o)."""
        ratio = self.config.control_hz / self.config.obs_hz
        return round((step + 1) * ratio) - round(step * ratio)

    # ------------------------------------------------------------------ the 30 Hz step
    def on_observation(
        self,
        step: int,
        image: np.ndarray | None,
        external_torque: np.ndarray | None,
        extra_delay_steps: int = 0,
    ) -> StepRecord:
        """Take the observation of ``step``; run inference and dispatch when due.

        ``extra_delay_steps`` delays this step's inference result further (fault injection).
        Returns this step's log record (also appended to ``log``).
        """
        if not self._ready:
            raise RuntimeError("PolicyRuntime.reset(joint_position) must be called first")
        if self._last_step is not None and step <= self._last_step:
            raise ValueError(f"step {step} after step {self._last_step}: steps must increase")
        self._last_step = step
        record = StepRecord(step)
        self.log.append(record)

        self._apply_arrived_results(step, record)
        inputs_valid = self._check_inputs(image, external_torque, record)

        if self._inference_due_step is None or step >= self._inference_due_step:
            if not inputs_valid:
                self.events["inference_skipped"] += 1
            elif self._in_flight:
                self.events["inference_deferred"] += 1
            else:
                self._infer(step, image, external_torque, extra_delay_steps, record)
                self._inference_due_step = step + self.config.inference_every
                self._apply_arrived_results(step, record)  # a result without delay lands now

        holding = bool(record.faults) and self.config.hold_on_fault
        if record.faults:
            self.events["fault_step"] += 1
            self.gains.fault()
        if holding:
            self._segment = {}  # serve the last valid target until inputs are valid again
            self._redispatch = True
        elif (
            self._redispatch
            or self._dispatch_due_step is None
            or step >= self._dispatch_due_step
        ):
            self._dispatch(step, record)
        record.alpha_target = self.gains.alpha_target
        return record

    def joint_target(self, step: int) -> np.ndarray:
        """The commanded q_d (7,) for ``step``: finite and within the joint limits."""
        if step != self._last_step:
            raise ValueError(
                f"joint_target({step}) must follow on_observation({step}); last step was "
                f"{self._last_step}"
            )
        record = self.log[-1]
        target = self._segment.get(step)
        if target is None:
            self.events["target_held"] += 1
            record.target_held = True
            return self._held_target.copy()
        clipped = np.clip(target, self.joint_lower, self.joint_upper)
        if np.any(clipped != target):
            self.events["target_clipped"] += 1
            record.target_clipped = True
        self._held_target = clipped
        return clipped.copy()

    def tick(self) -> tuple[np.ndarray, np.ndarray]:
        """One 500 Hz control step -> (K (7,), D (7,))."""
        return self.gains.tick()

    # ------------------------------------------------------------------ summaries
    def latency_percentiles(self) -> dict[str, float]:
        """Median and p90 of the measured inference latencies (s); NaN before any inference."""
        if not self.latencies_s:
            return {"median_s": math.nan, "p90_s": math.nan, "count": 0}
        values = np.asarray(self.latencies_s)
        return {
            "median_s": float(np.median(values)),
            "p90_s": float(np.percentile(values, 90)),
            "count": len(values),
        }

    # ------------------------------------------------------------------ internals
    def _fault(self, name: str, record: StepRecord) -> None:
        self.events[name] += 1
        record.faults.append(name)

    def _check_inputs(
        self, image: np.ndarray | None, external_torque: np.ndarray | None, record: StepRecord
    ) -> bool:
        faults_before = len(record.faults)
        if external_torque is None:
            self._fault("missing_torque", record)
        else:
            torque = np.asarray(external_torque, dtype=np.float64)
            if torque.shape != (NUM_JOINTS,):
                raise ValueError(
                    f"external_torque must have shape ({NUM_JOINTS},), got {torque.shape}"
                )
            if not np.all(np.isfinite(torque)):
                self._fault("nonfinite_torque", record)
            elif self._torque_limit is not None and np.any(np.abs(torque) > self._torque_limit):
                self._fault("torque_out_of_range", record)
        if image is None:
            self._fault("missing_image", record)
            self._identical_frames = 0
        else:
            frame = np.asarray(image)
            if frame.dtype.kind == "f" and not np.all(np.isfinite(frame)):
                self._fault("nonfinite_image", record)
            elif (
                frame.dtype.kind in "ui"
                and self.config.black_image_max is not None
                and frame.size > 0
                and frame.max() <= self.config.black_image_max
            ):
                self._fault("black_image", record)
            if self.config.frozen_image_steps > 0:
                if self._previous_image is not None and np.array_equal(frame, self._previous_image):
                    self._identical_frames += 1
                else:
                    self._identical_frames = 0
                self._previous_image = frame.copy()
                if self._identical_frames >= self.config.frozen_image_steps:
                    self._fault("frozen_image", record)
        return len(record.faults) == faults_before

    def _infer(
        self,
        step: int,
        image: np.ndarray,
        external_torque: np.ndarray,
        extra_delay_steps: int,
        record: StepRecord,
    ) -> None:
        record.inference = True
        start = self.clock()
        try:
            chunks = self.sample_fn(image, external_torque)
        except Exception as error:  # the loop goes on; KeyboardInterrupt still stops it
            record.error = f"{type(error).__name__}: {error}"
            self._fault("inference_error", record)
            return
        latency = self.clock() - start
        record.latency_s = latency
        self.latencies_s.append(latency)

        chunks = np.asarray(chunks, dtype=np.float64)
        self._check_chunk_shape(chunks)
        if not np.all(np.isfinite(chunks)):
            self._fault("nonfinite_policy_output", record)
            return
        joint_chunk = np.asarray(self.denormalize_fn(chunks[0]), dtype=np.float64)
        if joint_chunk.ndim != 2 or joint_chunk.shape[1] != NUM_JOINTS:
            raise ValueError(
                f"denormalize_fn must return (k+1, {NUM_JOINTS}) joint targets, got "
                f"{joint_chunk.shape}"
            )
        if not np.all(np.isfinite(joint_chunk)):
            self._fault("nonfinite_joint_target", record)
            return
        self.events["inference"] += 1
        delay = int(extra_delay_steps)
        if self.config.delay_by_latency:
            delay += math.floor(latency * self.config.obs_hz)
        late = self.config.late_after_steps is not None and delay > self.config.late_after_steps
        self._in_flight.append(_InFlight(step, step + delay, chunks, joint_chunk, late))

    def _check_chunk_shape(self, chunks: np.ndarray) -> None:
        # A wrong shape is a wiring bug, not a sensor fault: fail loudly.
        if chunks.ndim != 3 or chunks.shape[0] < 1:
            raise ValueError(f"sample_fn must return chunks (M, k+1, d_a), got {chunks.shape}")
        expected = self.config.num_samples
        if expected is not None and chunks.shape[0] != expected:
            raise ValueError(
                f"sample_fn returned M={chunks.shape[0]} samples, controller.num_samples={expected}"
            )

    def _apply_arrived_results(self, step: int, record: StepRecord) -> None:
        while self._in_flight and self._in_flight[0].apply_step <= step:
            result = self._in_flight.pop(0)
            record.sigma_norm = self.gains.observe(result.chunks)
            record.applied_from_step = result.obs_step
            self.ensembler.add(result.obs_step, result.joint_chunk)
            self.events["result_applied"] += 1
            if result.late:
                self._fault("inference_late", record)

    def _dispatch(self, step: int, record: StepRecord) -> None:
        self.ensembler.prune(step)
        self._segment = {
            s: self.ensembler.target(s) for s in range(step, step + self.config.dispatch_every)
        }
        self._dispatch_due_step = step + self.config.dispatch_every
        # Nothing to send yet (no result has arrived): try again at the next step.
        self._redispatch = all(target is None for target in self._segment.values())
        if not self._redispatch:
            self.events["dispatch"] += 1
            record.dispatched = True
