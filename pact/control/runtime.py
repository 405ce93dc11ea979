"""The policy runtime: the paper's control loop as pure logic, independent of simulator and torch.

``PolicyRuntime`` is an agent of the episode runner (``pact.control.loop``), which calls::

    runtime.reset(obs)                          # the first observation: hold the measured q
    q_target = runtime.act(step, obs)           # 30 Hz: on_observation(...) then joint_target(step)
    K, D = runtime.gains(tick)                  # 500 Hz: between the low and high profiles

``act`` is ``on_observation(step, image, external_torque, joint_position)`` (may run one
inference on that step's ``Observation``) followed by
``joint_target(step)`` (always finite, within the joint limits); the tick schedule and the q_d
interpolation belong to ``pact.control.loop``.

What happens inside, with the paper's defaults (``RuntimeConfig``: the controller's own config):

- Inference every 4 observation steps: ``sample_fn(observation)`` gives M chunks (M, k+1, d_a)
  in normalised action space. All M go to the gain controller's ``observe`` (the action-deviation
  signal); sample 0 is the control candidate, de-normalised and stored (30 steps) in the ensembler.
  With ``execute_prior_mean`` it gives M + 1: row 0 (the prior-mean chunk) is the candidate and
  rows 1..M drive the signal.
- At every step a usable tau_ext advances the torque change (tau_ext minus its 1 s baseline,
  pact.control.torque_change); the step's ``Observation`` carries it with the measured q.
- Every 12 steps (400 ms) a 12-step segment of ensembled targets is dispatched; the targets
  served until the next dispatch come from that segment.
- Optionally a result is applied only after its latency (``delay_by_latency``), as a real robot
  would feel it: the configured ``inference_latency_s`` (reproducible) or, if None, the measured
  one; while a result is in flight the next inference waits (one worker).
- On a robot ``sample_fn`` does not block: it returns a pending answer (anything with ``poll()``
  -> chunks or None, raising on failure, and ``overdue()``; ``pact.robot.policy_process``). The
  same in-flight queue holds it; at every step it is polled and, once arrived, applied at that
  step (its actions before that step are never served). Its watchdog: a pending answer still
  missing when ``overdue()`` turns true is an ``inference_late`` fault (the low profile) at once;
  the answer is still applied when it comes, and the next inference waits for it (one worker).
  So the harness (latency modelled in steps) and the robot (latency as it happens) run one queue.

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
from typing import Any

import numpy as np

from pact.control.ensemble import TemporalEnsembler
from pact.control.input_checks import TORQUE_FAULTS, InputChecks
from pact.control.observation import Observation
from pact.control.profiles import NUM_JOINTS
from pact.control.runtime_config import RuntimeConfig
from pact.control.runtime_records import InFlight, StepRecord
from pact.control.stiffness import AdaptiveStiffness, FixedGains
from pact.control.torque_change import TorqueChangeFilter

SampleFn = Callable[[Observation], np.ndarray]  # -> (M[+1], k+1, d_a) normalised chunks
DenormalizeFn = Callable[[np.ndarray], np.ndarray]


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
        self.gain_controller = gains
        self.config = config or RuntimeConfig()
        self.controller = self.config.controller  # the one source of rates, M, periods, safety
        self.joint_lower = np.asarray(joint_lower, dtype=np.float64)
        self.joint_upper = np.asarray(joint_upper, dtype=np.float64)
        for name, limit in (("joint_lower", self.joint_lower), ("joint_upper", self.joint_upper)):
            if limit.shape != (NUM_JOINTS,) or not np.all(np.isfinite(limit)):
                raise ValueError(f"{name}: expected {NUM_JOINTS} finite values, got {limit}")
        if np.any(self.joint_lower > self.joint_upper):
            raise ValueError(f"joint_lower {self.joint_lower} exceeds joint_upper "
                             f"{self.joint_upper}")
        self.input_checks = InputChecks(self.controller.safety)
        self.clock = clock
        self.ensembler = TemporalEnsembler(
            self.controller.ensemble.decay, self.controller.ensemble.window,
        self.controller.ensemble.max_predictions, )
        self.events: Counter[str] = Counter()
        self.log: list[StepRecord] = []
        self.latencies_s: list[float] = []
        # tau_ext minus its slow baseline, for a policy with model.torque_change_token; the
        # runtime keeps it at every 30 Hz step (inference reads it only every fourth).
        self.torque_change_filter = TorqueChangeFilter()
        self.last_observation: Observation | None = None  # the latest step's, for the record
        self._ready = False

    # ------------------------------------------------------------------ trial lifecycle
    def reset(self, obs: Mapping[str, Any] | np.ndarray) -> None:
        """Start a trial holding the robot's measured q: ``obs["joint_position"]`` (7,) of the
        first observation, or that array itself."""
        joint_position = obs["joint_position"] if isinstance(obs, Mapping) else obs
        q = np.asarray(joint_position, dtype=np.float64)
        if q.shape != (NUM_JOINTS,) or not np.all(np.isfinite(q)):
            raise ValueError(f"reset: joint_position must be {NUM_JOINTS} finite values, got {q}")
        self._held_target = np.clip(q, self.joint_lower, self.joint_upper)
        self.gain_controller.reset()
        self.ensembler.reset()
        self.events.clear()
        self.log.clear()
        self.latencies_s.clear()
        self._in_flight: list[InFlight] = []
        self._segment: dict[int, np.ndarray | None] = {}
        self._inference_due_step: int | None = None  # None: due at the first step
        self._dispatch_due_step: int | None = None
        self._redispatch = False  # a fault dropped the segment: dispatch at the next valid step
        self._last_step: int | None = None
        self.input_checks.reset()
        self.torque_change_filter.reset()
        self._torque_change: np.ndarray | None = None
        self.last_observation = None
        self._sigma_norm = math.nan  # the latest applied result's sigma_norm, for the record
        self._ready = True

    # ------------------------------------------------------------------ the 30 Hz step
    def on_observation(
        self,
        step: int,
        image: np.ndarray | None,
        external_torque: np.ndarray | None,
        extra_delay_steps: int = 0,
        joint_position: np.ndarray | None = None,
    ) -> StepRecord:
        """Take the observation of ``step``; run inference and dispatch when due.

        ``joint_position`` (7,) rad goes into the step's ``Observation`` for a policy that
        reads it (model.joint_position_token); the runtime's own logic does not use it.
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
        if not set(record.faults) & set(TORQUE_FAULTS):
            # a usable tau_ext advances the baseline; a faulty one leaves it where it was
            self._torque_change = self.torque_change_filter.update(external_torque)
        observation = Observation(image, external_torque, joint_position, self._torque_change)
        self.last_observation = observation

        if self._inference_due_step is None or step >= self._inference_due_step:
            if not inputs_valid:
                self.events["inference_skipped"] += 1
            elif self._in_flight:
                self.events["inference_deferred"] += 1
            else:
                self._infer(step, observation, extra_delay_steps, record)
                self._inference_due_step = step + self.controller.inference_every
                self._apply_arrived_results(step, record)  # a result without delay lands now

        holding = bool(record.faults) and self.controller.safety.hold_on_fault
        if record.faults:
            self.events["fault_step"] += 1
            self.gain_controller.fault()
        if holding:
            self._segment = {}  # serve the last valid target until inputs are valid again
            self._redispatch = True
        elif (
            self._redispatch
            or self._dispatch_due_step is None
            or step >= self._dispatch_due_step
        ):
            self._dispatch(step, record)
        record.alpha_target = self.gain_controller.alpha_target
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

    def act(self, step: int, obs: Mapping[str, Any]) -> np.ndarray:
        """The episode runner's 30 Hz call: ``on_observation`` then ``joint_target``."""
        self.on_observation(step, obs.get("image"), obs.get("external_torque"),
                            joint_position=obs.get("joint_position"))
        return self.joint_target(step)

    def gains(self, tick: int) -> tuple[np.ndarray, np.ndarray]:
        """One 500 Hz control tick -> (K (7,), D (7,)): the slew-limited blend advances."""
        return self.gain_controller.tick()

    def signal(self) -> tuple[float, float]:
        """(sigma_norm of the latest applied result, alpha now), for the record."""
        return self._sigma_norm, float(self.gain_controller.alpha)

    def summary(self) -> dict[str, Any]:
        """Event counts and per-inference latencies (ms) of the trial so far."""
        return {"events": dict(self.events),
                "latencies_ms": [1000.0 * x for x in self.latencies_s]}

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
        faults = self.input_checks.faults(image, external_torque)
        for name in faults:
            self._fault(name, record)
        return not faults

    def _infer(
        self,
        step: int,
        observation: Observation,
        extra_delay_steps: int,
        record: StepRecord,
    ) -> None:
        record.inference = True
        start = self.clock()
        try:
            chunks = self.sample_fn(observation)
        except Exception as error:  # the loop goes on; KeyboardInterrupt still stops it
            record.error = f"{type(error).__name__}: {error}"
            self._fault("inference_error", record)
            return
        torque = np.asarray(observation.external_torque, dtype=np.float64)
        if hasattr(chunks, "poll"):  # a robot's pending answer: resolved by _poll_pending
            self._in_flight.append(InFlight(step, None, None, None, False, torque,
                                             pending=chunks, record=record))
            return
        latency = self.clock() - start
        resolved = self._resolve(step, chunks, latency, torque, record)
        if resolved is None:
            return
        delay = int(extra_delay_steps)
        if self.config.latency.delay_by_latency:
            delay += self.config.latency.delay_steps(latency, self.controller.rates.obs_hz)
        late_after = self.controller.safety.late_after_steps
        resolved.apply_step = step + delay
        resolved.late = late_after is not None and delay > late_after
        self._in_flight.append(resolved)

    def _resolve(self, obs_step: int, chunks: Any, latency: float, torque: np.ndarray,
                 record: StepRecord) -> InFlight | None:
        """An answer -> an in-flight result (apply_step unset), or None after a fault."""
        record.latency_s = latency
        self.latencies_s.append(latency)
        chunks = np.asarray(chunks, dtype=np.float64)
        self._check_chunk_shape(chunks)
        if not np.all(np.isfinite(chunks)):
            self._fault("nonfinite_policy_output", record)
            return None
        joint_chunk = np.asarray(self.denormalize_fn(chunks[0]), dtype=np.float64)
        if self.config.execute_prior_mean:
            chunks = chunks[1:]  # row 0 drives the robot; the M samples drive the signal
        if joint_chunk.ndim != 2 or joint_chunk.shape[1] != NUM_JOINTS:
            raise ValueError(
                f"denormalize_fn must return (k+1, {NUM_JOINTS}) joint targets, got "
                f"{joint_chunk.shape}"
            )
        if not np.all(np.isfinite(joint_chunk)):
            self._fault("nonfinite_joint_target", record)
            return None
        self.events["inference"] += 1
        return InFlight(obs_step, None, chunks, joint_chunk, False, torque)

    def _poll_pending(self, step: int, record: StepRecord) -> None:
        """A robot's pending answers: arrived -> applied at this step; failed -> a fault;
        missing past its deadline -> the watchdog's inference_late fault (once)."""
        for index, entry in enumerate(self._in_flight):
            if entry.pending is None:
                continue
            try:
                chunks = entry.pending.poll()
            except Exception as error:
                record.error = f"{type(error).__name__}: {error}"
                self._fault("inference_error", record)
                self._in_flight[index] = None
                continue
            if chunks is None:
                if not entry.late and entry.pending.overdue():
                    entry.late = True  # reported now; the answer is still applied later
                    self._fault("inference_late", record)
                continue
            resolved = self._resolve(entry.obs_step, chunks, entry.pending.latency_s,
                                     entry.external_torque, entry.record)
            if resolved is not None:
                resolved.apply_step = step
            self._in_flight[index] = resolved
        self._in_flight = [entry for entry in self._in_flight if entry is not None]

    def _check_chunk_shape(self, chunks: np.ndarray) -> None:
        # A wrong shape is a wiring bug, not a sensor fault: fail loudly.
        if chunks.ndim != 3 or chunks.shape[0] < 1:
            raise ValueError(f"sample_fn must return chunks (M, k+1, d_a), got {chunks.shape}")
        extra = int(self.config.execute_prior_mean)  # the prior-mean row
        if extra and chunks.shape[0] < 2:
            raise ValueError(f"execute_prior_mean: sample_fn must return the prior-mean chunk and "
                             f"M >= 1 samples, got {chunks.shape}")
        expected = self.controller.num_samples
        if expected is not None and chunks.shape[0] != expected + extra:
            raise ValueError(
                f"sample_fn returned {chunks.shape[0]} chunks, controller.num_samples={expected}"
                + (" plus the prior-mean row" if extra else "")
            )

    def _apply_arrived_results(self, step: int, record: StepRecord) -> None:
        self._poll_pending(step, record)
        while (self._in_flight and self._in_flight[0].apply_step is not None
               and self._in_flight[0].apply_step <= step):
            result = self._in_flight.pop(0)
            # An answer older than the inference period (its observation more than
            # inference_every steps back) may lower stiffness but never raise it: a stale,
            # confident plan must not stiffen the arm in the middle of a conflict that began
            # after its observation (issue 43; docs/architecture.md, "Safety rules").
            stale = step - result.obs_step > self.controller.inference_every
            before = self.gain_controller.alpha_target
            record.sigma_norm = self.gain_controller.observe(result.chunks,
                                                             result.external_torque)
            if stale and self.gain_controller.alpha_target > before:
                self.gain_controller.alpha_target = before
                self.events["stale_answer_capped"] += 1
            self._sigma_norm = record.sigma_norm
            record.applied_from_step = result.obs_step
            self.ensembler.add(result.obs_step, result.joint_chunk)
            self.events["result_applied"] += 1
            if result.late:  # the harness's modelled lateness (a robot's: _poll_pending)
                self._fault("inference_late", record)

    def _dispatch(self, step: int, record: StepRecord) -> None:
        self.ensembler.prune(step)
        self._segment = {
            s: self.ensembler.target(s) for s in range(step, step + self.controller.dispatch_every)
        }
        self._dispatch_due_step = step + self.controller.dispatch_every
        # Nothing to send yet (no result has arrived): try again at the next step.
        self._redispatch = all(target is None for target in self._segment.values())
        if not self._redispatch:
            self.events["dispatch"] += 1
            record.dispatched = True
