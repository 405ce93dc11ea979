"""PolicyRuntime: cadence, sample choice, ensembling/dispatch, faults, recovery and limits.

A fake policy encodes the observation step in the torque (torque[0] = step), so each chunk is
known by hand: sample 0, row t, joint j of the inference at step s is s + 0.01 t (normalised);
samples 1..M-1 are offset by ``spread`` on joint 0. ``denormalize`` is q = 2 q_norm + 1.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_test_utils import runtime_config
from hypothesis import given, settings
from hypothesis import strategies as st

from pact.control.deviation import weighted_sigma
from pact.control.ensemble import ensemble_weights
from pact.control.loop import TickSchedule
from pact.control.profiles import HIGH_D, HIGH_K, LOW_D, LOW_K, MEDIUM_D, MEDIUM_K
from pact.control.runtime import PolicyRuntime
from pact.control.runtime_records import FAULT_EVENTS
from pact.control.stiffness import AdaptiveStiffness, FixedGains

LOWER, UPPER = np.full(7, -100.0), np.full(7, 100.0)
IMAGE = np.full((8, 8, 3), 120, dtype=np.uint8)

SCHEDULE = TickSchedule(500.0, 30.0)  # the paper's rates: what the episode runner uses


class FakeClock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


class FakePolicy:
    def __init__(self, clock: FakeClock, num_samples: int = 10, spread: float = 0.5,
                 latency_s: float = 0.01) -> None:
        self.clock, self.num_samples, self.spread, self.latency_s = (
            clock, num_samples, spread, latency_s)
        self.nan_at: set[int] = set()
        self.raise_at: set[int] = set()
        self.calls: list[int] = []
        self.last_chunks: np.ndarray | None = None

    def sample0(self, step: int) -> np.ndarray:  # (100, 7) normalised control candidate
        return step + 0.01 * np.arange(100.0)[:, None] * np.ones((1, 7))

    def __call__(self, observation) -> np.ndarray:
        step = int(observation.external_torque[0])
        self.calls.append(step)
        self.clock.now += self.latency_s
        if step in self.raise_at:
            raise RuntimeError(f"policy exploded at {step}")
        chunks = np.repeat(self.sample0(step)[None], self.num_samples, axis=0)
        chunks[1:, :, 0] += self.spread * np.arange(1, self.num_samples)[:, None]
        if step in self.nan_at:
            chunks[3, 50, 2] = np.nan
        self.last_chunks = chunks
        return chunks


def denormalize(chunk: np.ndarray) -> np.ndarray:
    return 2.0 * chunk + 1.0


def torque_at(step: int) -> np.ndarray:
    torque = np.zeros(7)
    torque[0] = step
    return torque


def make_runtime(gains=None, latency_s=0.01, lower=LOWER, upper=UPPER, **config):
    clock = FakeClock()
    policy = FakePolicy(clock, latency_s=latency_s)
    gains = gains or AdaptiveStiffness(LOW_K, LOW_D, HIGH_K, HIGH_D, 0.061, 0.216)
    config.setdefault("external_torque_limit", None)  # torque[0] carries the step number
    runtime = PolicyRuntime(policy, denormalize, gains, lower, upper, runtime_config(**config),
                            clock=clock)
    runtime.reset(np.zeros(7))
    return runtime, policy


def run_step(runtime, step, image=IMAGE, torque=None, ticks=None):
    record = runtime.on_observation(step, image, torque_at(step) if torque is None else torque)
    target = runtime.joint_target(step)
    count = SCHEDULE.ticks_in_step(step) if ticks is None else ticks
    gains = [runtime.gains(0) for _ in range(count)]
    return record, target, gains


def test_ticks_per_step_follow_the_architecture_rule():
    ticks = [SCHEDULE.ticks_in_step(n) for n in range(30)]
    assert set(ticks) == {16, 17}
    assert sum(ticks) == 500  # 30 steps = 1 s = 500 ticks


def test_inference_and_dispatch_cadence():
    runtime, policy = make_runtime()
    records = [run_step(runtime, step)[0] for step in range(40)]
    assert [r.step for r in records if r.inference] == list(range(0, 40, 4))
    assert policy.calls == list(range(0, 40, 4))
    assert [r.step for r in records if r.dispatched] == [0, 12, 24, 36]
    assert runtime.events["inference"] == 10 and runtime.events["dispatch"] == 4
    assert len(runtime.latencies_s) == 10
    assert runtime.latency_percentiles()["median_s"] == pytest.approx(0.01)


def test_sample_zero_is_the_candidate_and_segments_are_ensembled():
    runtime, policy = make_runtime()
    targets = [run_step(runtime, step)[1] for step in range(13)]
    # steps 0..11 come from the segment dispatched at step 0: only inference 0 existed then
    for t in range(12):
        np.testing.assert_allclose(targets[t], denormalize(policy.sample0(0))[t])
    # step 12: inferences 0, 4, 8, 12 cover it, oldest first
    rows = [denormalize(policy.sample0(s))[12 - s] for s in (0, 4, 8, 12)]
    np.testing.assert_allclose(targets[12], ensemble_weights(4, 0.25) @ np.stack(rows))


def test_all_samples_feed_the_deviation_signal():
    runtime, policy = make_runtime()
    run_step(runtime, 0)
    assert runtime.gain_controller.sigma_ema == pytest.approx(weighted_sigma(policy.last_chunks))
    assert runtime.log[0].sigma_norm == pytest.approx(1.0)  # spread 0.5 per sample: very unsure


def test_prior_mean_row_drives_the_robot_and_only_the_samples_drive_the_signal():
    runtime, policy = make_runtime(execute_prior_mean=True, num_samples=9)  # 1 mean + 9 samples

    def with_mean_row(step):  # row 0: the mean chunk, away from 9 identical samples
        chunks = np.repeat(policy.sample0(step)[None], 10, axis=0)
        chunks[0] += 3.0
        return chunks

    runtime.sample_fn = lambda obs: with_mean_row(int(obs.external_torque[0]))
    _, target, _ = run_step(runtime, 0)
    np.testing.assert_allclose(target, denormalize(policy.sample0(0) + 3.0)[0])  # row 0 executed
    assert runtime.gain_controller.sigma_ema == pytest.approx(0.0, abs=1e-3)  # no spread in 1..9
    runtime.sample_fn = lambda obs: with_mean_row(4)[1:]  # M rows, no mean row
    with pytest.raises(ValueError, match="plus the prior-mean row"):
        run_step(runtime, 4)


def test_nan_policy_output_holds_target_drops_gains_and_recovers():
    runtime, policy = make_runtime()
    policy.spread = 0.0  # samples agree: alpha_target 1 when healthy
    policy.nan_at = {4}
    results = [run_step(runtime, step) for step in range(4)]
    assert runtime.gain_controller.alpha_target == 1.0
    record, target, gains = run_step(runtime, 4)
    assert record.faults == ["nonfinite_policy_output"]
    assert runtime.events["nonfinite_policy_output"] == 1
    np.testing.assert_array_equal(target, results[3][1])  # the last valid target, held
    assert record.target_held and np.all(np.isfinite(target))
    assert runtime.gain_controller.alpha_target == 0.0
    assert gains[-1][0][0] < HIGH_K[0]  # already softening
    # step 5: inputs valid -> a fresh segment from the valid predictions (inference 0 only)
    record5, target5, _ = run_step(runtime, 5)
    assert record5.dispatched and not record5.faults
    np.testing.assert_allclose(target5, denormalize(policy.sample0(0))[5])
    alpha_low = runtime.gain_controller.alpha
    run_step(runtime, 6)
    run_step(runtime, 7)
    assert runtime.gain_controller.alpha < alpha_low  # still heading down: no valid inference yet
    record8, _, _ = run_step(runtime, 8)
    assert record8.inference and runtime.gain_controller.alpha_target == 1.0  # recovery target
    alphas = [runtime.gain_controller.alpha]
    for step in range(9, 40):
        run_step(runtime, step, ticks=0)
        for _ in range(SCHEDULE.ticks_in_step(step)):
            runtime.gains(0)
            alphas.append(runtime.gain_controller.alpha)
    assert np.all(np.diff(alphas) >= 0) and np.all(np.diff(alphas) <= 0.005 + 1e-12)
    assert alphas[-1] == 1.0


def test_exception_in_sample_fn_is_counted_and_the_loop_goes_on():
    runtime, policy = make_runtime()
    policy.raise_at = {8}
    records = [run_step(runtime, step)[0] for step in range(17)]
    assert runtime.events["inference_error"] == 1
    assert records[8].faults == ["inference_error"]
    assert "policy exploded at 8" in records[8].error
    assert records[12].inference and records[16].inference  # the schedule continues
    assert len(runtime.latencies_s) == 4  # 0, 4, 12, 16


def test_targets_are_clipped_to_joint_limits_and_counted():
    upper = np.full(7, 1.1)  # step t of the first segment is 1 + 0.02 t: t >= 6 is above it
    runtime, _ = make_runtime(upper=upper)
    targets = [run_step(runtime, step)[1] for step in range(12)]
    for t in range(12):
        np.testing.assert_allclose(targets[t], min(1 + 0.02 * t, 1.1))
    assert runtime.events["target_clipped"] == 6
    lower = np.full(7, 1.1)  # rows 0..4 (1.00 .. 1.08) are below it
    runtime, _ = make_runtime(lower=lower)
    targets = [run_step(runtime, step)[1] for step in range(8)]
    np.testing.assert_allclose(targets[0], lower)
    assert runtime.events["target_clipped"] == 5
    assert all(np.all(t >= lower) for t in targets)
    assert all(r.target_clipped == (r.step < 5) for r in runtime.log)


@pytest.mark.parametrize(
    ("image", "torque", "fault"),
    [
        (IMAGE, np.full(7, np.nan), "nonfinite_torque"),
        (IMAGE, None, "missing_torque"),
        (None, np.zeros(7), "missing_image"),
        (np.full((8, 8, 3), np.nan, dtype=np.float32), np.zeros(7), "nonfinite_image"),
        (np.zeros((8, 8, 3), dtype=np.uint8), np.zeros(7), "black_image"),
        (IMAGE, np.full(7, 500.0), "torque_out_of_range"),
    ],
)
def test_bad_inputs_skip_inference_and_retry_at_the_next_valid_step(image, torque, fault):
    runtime, policy = make_runtime(external_torque_limit=(87.0,) * 4 + (12.0,) * 3)
    record = runtime.on_observation(0, image, torque)
    target = runtime.joint_target(0)
    assert record.faults == [fault] and runtime.events[fault] == 1
    assert not record.inference and policy.calls == []
    assert runtime.events["inference_skipped"] == 1
    np.testing.assert_array_equal(target, np.zeros(7))  # the reset pose, held
    assert runtime.gain_controller.alpha_target == 0.0
    record1, target1, _ = run_step(runtime, 1)
    assert record1.inference and policy.calls == [1]
    np.testing.assert_allclose(target1, denormalize(policy.sample0(1))[0])
    later = [run_step(runtime, s)[0] for s in range(2, 10)]
    assert [r.step for r in later if r.inference] == [5, 9]


def test_frozen_camera_detected_when_enabled():
    runtime, _ = make_runtime(frozen_image_steps=2)
    faults = [run_step(runtime, step)[0].faults for step in range(4)]  # the same frame each step
    assert faults == [[], [], ["frozen_image"], ["frozen_image"]]
    image = IMAGE.copy()
    image[0, 0, 0] = 7
    assert run_step(runtime, 4, image=image)[0].faults == []


def test_hold_on_fault_off_keeps_executing_the_valid_segment():
    runtime, policy = make_runtime(hold_on_fault=False)
    for step in range(5):
        run_step(runtime, step)
    record, target, _ = run_step(runtime, 5, torque=np.full(7, np.nan))
    assert record.faults == ["nonfinite_torque"] and not record.target_held
    np.testing.assert_allclose(target, denormalize(policy.sample0(0))[5])
    assert runtime.gain_controller.alpha_target == 0.0


def test_delay_by_latency_applies_results_late_and_defers_the_next_inference():
    runtime, policy = make_runtime(latency_s=0.1, delay_by_latency=True)  # floor(0.1*30) = 3
    records = [run_step(runtime, step) for step in range(8)]
    for step in range(3):
        np.testing.assert_array_equal(records[step][1], np.zeros(7))  # nothing arrived yet
        assert records[step][0].target_held
    assert records[3][0].applied_from_step == 0 and records[3][0].dispatched
    # the result is about step 0, so step 3 gets row 3 of it
    np.testing.assert_allclose(records[3][1], denormalize(policy.sample0(0))[3])
    assert runtime.latencies_s == [pytest.approx(0.1), pytest.approx(0.1)]
    slow, slow_policy = make_runtime(latency_s=0.2, delay_by_latency=True)  # 6 steps in flight
    slow_records = [run_step(slow, step)[0] for step in range(8)]
    assert slow_policy.calls == [0, 6]
    assert slow.events["inference_deferred"] == 2  # steps 4 and 5
    assert slow_records[6].applied_from_step == 0


def test_late_results_are_a_fault_when_a_deadline_is_set():
    runtime, _ = make_runtime(latency_s=0.1, delay_by_latency=True, late_after_steps=2)
    records = [run_step(runtime, step)[0] for step in range(4)]
    assert records[3].faults == ["inference_late"]
    assert runtime.gain_controller.alpha_target == 0.0
    on_time, _ = make_runtime(latency_s=0.1, delay_by_latency=True, late_after_steps=3)
    assert all(not run_step(on_time, step)[0].faults for step in range(4))


def test_extra_delay_injection():
    runtime, _ = make_runtime()
    runtime.on_observation(0, IMAGE, torque_at(0), extra_delay_steps=2)
    runtime.joint_target(0)
    assert runtime.log[0].applied_from_step is None
    run_step(runtime, 1)
    assert run_step(runtime, 2)[0].applied_from_step == 0


def test_fixed_gains_runtime_for_ablation_and_factr():
    gains = FixedGains(MEDIUM_K, MEDIUM_D, LOW_K, LOW_D, 0.061, 0.216)
    runtime, _ = make_runtime(gains=gains)
    for step in range(12):
        _, _, ticks = run_step(runtime, step)
        for K, D in ticks:
            np.testing.assert_array_equal(K, MEDIUM_K)
            np.testing.assert_array_equal(D, MEDIUM_D)
    clock = FakeClock()
    deterministic = FakePolicy(clock, num_samples=1)
    factr = PolicyRuntime(deterministic, denormalize, FixedGains(MEDIUM_K, MEDIUM_D), LOWER,
                          UPPER, runtime_config(num_samples=1, external_torque_limit=None),
                          clock=clock)
    factr.reset(np.zeros(7))
    record, target, _ = run_step(factr, 0)
    assert math.isnan(record.sigma_norm)
    np.testing.assert_allclose(target, denormalize(deterministic.sample0(0))[0])


def test_contract_errors_are_loud():
    runtime, policy = make_runtime(num_samples=10)
    runtime.on_observation(0, IMAGE, torque_at(0))
    with pytest.raises(ValueError, match="must follow on_observation"):
        runtime.joint_target(1)
    with pytest.raises(ValueError, match="steps must increase"):
        runtime.on_observation(0, IMAGE, torque_at(0))
    with pytest.raises(ValueError, match="shape"):
        runtime.on_observation(1, IMAGE, np.zeros(6))
    policy.num_samples = 5
    with pytest.raises(ValueError, match="num_samples=10"):
        runtime.on_observation(4, IMAGE, torque_at(4))
    fresh = PolicyRuntime(policy, denormalize, FixedGains(MEDIUM_K, MEDIUM_D), LOWER, UPPER)
    with pytest.raises(RuntimeError, match="reset"):
        fresh.on_observation(0, IMAGE, torque_at(0))
    with pytest.raises(ValueError, match="joint_lower"):
        PolicyRuntime(policy, denormalize, FixedGains(MEDIUM_K, MEDIUM_D), UPPER, LOWER)
    with pytest.raises(ValueError, match="dispatch_every"):
        runtime_config(dispatch_every=40)


# ----------------------------------------------------------------- property test (hypothesis)
STEP_KINDS = ("ok", "nan_torque", "no_image", "nan_output", "raise", "huge_torque", "black")


@settings(max_examples=40, deadline=None)
@given(
    kinds=st.lists(st.sampled_from(STEP_KINDS), min_size=10, max_size=60),
    scale=st.floats(0.5, 50.0),
    hold=st.booleans(),
    delay=st.booleans(),
)
def test_commands_stay_finite_within_limits_and_gains_within_profiles(kinds, scale, hold, delay):
    clock = FakeClock()
    policy = FakePolicy(clock, latency_s=0.05)
    policy.nan_at = {s for s, k in enumerate(kinds) if k == "nan_output"}
    policy.raise_at = {s for s, k in enumerate(kinds) if k == "raise"}
    gains = AdaptiveStiffness(LOW_K, LOW_D, HIGH_K, HIGH_D, 0.061, 0.216)
    lower, upper = np.full(7, -3.0), np.full(7, 3.0)
    config = runtime_config(hold_on_fault=hold, delay_by_latency=delay,
                           external_torque_limit=(1000.0,) * 7)
    runtime = PolicyRuntime(policy, lambda c: scale * c, gains, lower, upper, config, clock=clock)
    runtime.reset(np.zeros(7))
    alpha = gains.alpha
    fault_steps = 0
    for step, kind in enumerate(kinds):
        torque = torque_at(step)
        image = IMAGE
        if kind == "nan_torque":
            torque[3] = np.nan
        elif kind == "huge_torque":
            torque[3] = 1e6
        elif kind == "no_image":
            image = None
        elif kind == "black":
            image = np.zeros_like(IMAGE)
        record = runtime.on_observation(step, image, torque)
        fault_steps += bool(record.faults)
        if record.faults:
            assert gains.alpha_target == 0.0
        target = runtime.joint_target(step)
        assert np.all(np.isfinite(target))
        assert np.all(lower <= target) and np.all(target <= upper)
        for _ in range(SCHEDULE.ticks_in_step(step)):
            K, D = runtime.gains(0)
            assert abs(gains.alpha - alpha) <= 0.005 + 1e-12
            alpha = gains.alpha
            assert np.all(LOW_K <= K) and np.all(K <= HIGH_K)
            assert np.all(LOW_D <= D) and np.all(D <= HIGH_D)
    assert runtime.events["fault_step"] == fault_steps
    assert sum(runtime.events[name] for name in FAULT_EVENTS) >= fault_steps
    assert len(runtime.log) == len(kinds)
