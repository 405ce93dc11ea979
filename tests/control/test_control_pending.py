"""A robot's policy answers asynchronously (issue 30): ``sample_fn`` returns a pending answer
that the runtime polls at every step, applies at the step it arrives (its chunk's earlier
actions never served), watches with a deadline (an ``inference_late`` fault, the low profile, at
once) and never waits on. The harness's modelled latency runs through the same queue."""

from __future__ import annotations

import numpy as np
from control_test_utils import runtime_config

from pact.control.profiles import HIGH_D, HIGH_K, LOW_D, LOW_K
from pact.control.runtime import PolicyRuntime
from pact.control.stiffness import AdaptiveStiffness


class _Pending:
    """An answer that arrives when the test says so (or fails)."""

    def __init__(self, chunks: np.ndarray) -> None:
        self.chunks, self.arrived, self.late, self.error = chunks, False, False, None
        self.latency_s = 0.05

    def poll(self):
        if self.error:
            raise RuntimeError(self.error)
        return self.chunks if self.arrived else None

    def overdue(self) -> bool:
        return self.late and not self.arrived


def _runtime():
    sent: list[_Pending] = []

    def sample_fn(observation):
        step = float(observation.external_torque[0])  # the step the request was sent at
        chunk = step + 0.01 * np.arange(100.0)[:, None] * np.ones((1, 7))
        sent.append(_Pending(chunk[None] + 0.001 * np.arange(10.0)[:, None, None]))
        return sent[-1]

    gains = AdaptiveStiffness(LOW_K, LOW_D, HIGH_K, HIGH_D, 0.061, 0.216)
    runtime = PolicyRuntime(sample_fn, lambda chunk: chunk, gains, np.full(7, -100.0),
                            np.full(7, 100.0), runtime_config())
    runtime.reset(np.zeros(7))
    return runtime, sent


def _step(runtime: PolicyRuntime, step: int):
    torque = np.zeros(7)
    torque[0] = step
    record = runtime.on_observation(step, np.full((8, 8, 3), 100 + step, np.uint8), torque)
    return record, runtime.joint_target(step)


def test_an_answer_is_applied_at_the_step_it_arrives_and_its_past_is_never_served():
    runtime, sent = _runtime()
    for step in range(3):  # in flight: nothing to serve yet, the measured q is held
        record, target = _step(runtime, step)
        assert record.applied_from_step is None and np.all(target == 0.0)
    assert len(sent) == 1  # one worker: no second request while the first is in flight
    sent[0].arrived = True
    record, target = _step(runtime, 3)
    assert record.applied_from_step == 0 and runtime.events["result_applied"] == 1
    assert runtime.log[0].latency_s == 0.05  # filled into the launching step's record
    # Step 3's target is the chunk's action 3 (inferred at step 0): actions 0..2 are past.
    assert np.isclose(target[0], 0.03)
    assert runtime.events["inference_late"] == 0


def test_the_watchdog_sends_low_at_the_deadline_and_the_late_answer_still_counts():
    runtime, sent = _runtime()
    _step(runtime, 0)
    sent[0].arrived = True
    for step in range(1, 4):  # a normal answer first: alpha heads for high
        _step(runtime, step)
    assert runtime.gain_controller.alpha_target > 0.0
    sent_step = 4
    _step(runtime, sent_step)  # the next inference is due at step 4
    assert len(sent) == 2
    sent[1].late = True  # its deadline passes
    record, _ = _step(runtime, 5)
    assert record.faults == ["inference_late"] and runtime.gain_controller.alpha_target == 0.0
    record, _ = _step(runtime, 6)
    assert record.faults == []  # reported once per answer
    sent[1].arrived = True
    record, _ = _step(runtime, 7)
    assert record.applied_from_step == sent_step and runtime.events["inference_late"] == 1


def test_a_failed_answer_is_an_inference_error_and_the_next_request_goes_out():
    runtime, sent = _runtime()
    _step(runtime, 0)
    sent[0].error = "policy process gone (exit code -9): EOFError"
    record, _ = _step(runtime, 1)
    assert "inference_error" in record.faults and "gone" in record.error
    assert runtime.gain_controller.alpha_target == 0.0
    for step in range(2, 5):
        _step(runtime, step)
    assert len(sent) == 2  # the next inference was due at step 4 and nothing was in flight
