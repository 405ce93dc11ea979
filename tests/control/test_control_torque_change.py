"""The high-passed torque (pact.control.torque_change) and the runtime that keeps it per step."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_test_utils import runtime_config

from pact.control.profiles import LOW_D, LOW_K
from pact.control.runtime import PolicyRuntime
from pact.control.stiffness import FixedGains
from pact.control.torque_change import (
    STEP_S,
    TIME_CONSTANT_S,
    TorqueChangeFilter,
    smoothing_factor,
    torque_change,
)


def test_the_loop_filter_gives_what_training_computes_over_the_episode():
    torques = np.random.default_rng(0).normal(3.0, 2.0, size=(120, 7))
    filt = TorqueChangeFilter()
    online = np.stack([filt.update(tau) for tau in torques])
    np.testing.assert_array_equal(online, torque_change(torques))
    filt.reset()  # a new trial starts a new baseline
    np.testing.assert_array_equal(filt.update(torques[5]), np.zeros(7))


def test_a_held_squeeze_vanishes_and_a_step_decays_with_the_time_constant():
    squeeze = np.full((90, 7), 9.0)  # any constant level: no change, whatever the partner
    np.testing.assert_array_equal(torque_change(squeeze), np.zeros((90, 7)))
    step = np.concatenate([np.zeros((30, 1)), np.full((60, 1), 2.5)])
    change = torque_change(step)[:, 0]
    assert change[29] == 0.0 and change[30] == pytest.approx(2.5)
    n = round(TIME_CONSTANT_S / STEP_S)  # one time constant later: about exp(-1) of the step
    assert change[30 + n] == pytest.approx(2.5 * math.exp(-1.0), rel=0.03)


@pytest.mark.parametrize("ramp_s, kept", [(0.3, 0.86), (1.5, 0.52)])
def test_a_ramping_lead_keeps_the_fraction_the_docstring_states(ramp_s, kept):
    steps = round(ramp_s / STEP_S)
    lead = np.concatenate([np.zeros(30), np.linspace(0.0, 1.0, steps + 1)[1:]])[:, None]
    assert torque_change(lead)[-1, 0] == pytest.approx(kept, abs=0.03)


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="time_constant_s"):
        smoothing_factor(0.0)
    with pytest.raises(ValueError, match="non-finite"):
        TorqueChangeFilter().update(np.array([np.nan] * 7))
    with pytest.raises(ValueError, match=r"\(T, d\)"):
        torque_change(np.zeros(7))


def _runtime() -> PolicyRuntime:
    def sample_fn(observation):
        return np.zeros((10, 100, 7))

    return PolicyRuntime(sample_fn, lambda chunk: chunk, FixedGains(LOW_K, LOW_D),
                         np.full(7, -3.0), np.full(7, 3.0), runtime_config())


def test_the_runtime_advances_the_change_every_step_and_skips_a_faulty_torque():
    runtime = _runtime()
    image = np.full((8, 8, 3), 120, dtype=np.uint8)
    torques = np.random.default_rng(1).normal(0.0, 1.0, size=(12, 7))
    faulty = torques.copy()
    faulty[5] = np.nan  # a sensor fault at step 5: the baseline must not take it
    runtime.reset({"joint_position": np.zeros(7)})
    seen = []
    for step, tau in enumerate(faulty):
        runtime.act(step, {"image": image, "external_torque": tau,
                           "joint_position": np.zeros(7)})
        seen.append(runtime.last_observation.torque_change.copy())
    expected = torque_change(np.delete(torques, 5, axis=0))
    np.testing.assert_allclose(np.delete(np.stack(seen), 5, axis=0), expected)
    np.testing.assert_array_equal(seen[5], seen[4])  # held over the faulty step
    assert runtime.events["nonfinite_torque"] == 1
    runtime.reset({"joint_position": np.zeros(7)})
    assert runtime.last_observation is None
