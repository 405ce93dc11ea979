"""The pluggable signal behind alpha (issue 17): the force heuristic's signal and hysteresis band,
wired into the same gain controller and runtime as the paper's action-deviation signal."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_control_config import _compose
from test_control_runtime import IMAGE, LOWER, SCHEDULE, UPPER, denormalize

from pact.control.deviation import ActionDeviationSignal, weighted_sigma
from pact.control.profiles import HIGH_K, LOW_K
from pact.control.runtime import PolicyRuntime, RuntimeConfig
from pact.control.signals import ExternalTorqueSignal, HysteresisBand, make_signal
from pact.control.stiffness import AdaptiveStiffness, gain_controller_from_config

CHUNKS = np.zeros((10, 100, 7))  # no spread: only the force can move alpha


def test_external_torque_signal_is_the_smoothed_norm_of_tau_ext():
    signal = ExternalTorqueSignal(sigma_min=2.0, sigma_max=6.0, gamma=0.5)
    assert signal.observe(CHUNKS, np.array([3.0, 4.0, 0, 0, 0, 0, 0])) == pytest.approx(0.75)
    assert signal.sigma_ema == 5.0  # ||(3, 4)|| = 5: the first event starts the EMA
    signal.observe(CHUNKS, np.zeros(7))
    assert signal.sigma_ema == pytest.approx(2.5)  # 0.5 * 5 + 0.5 * 0
    with pytest.raises(ValueError, match="needs the inference's tau_ext"):
        signal.observe(CHUNKS, None)
    signal.reset()
    assert math.isnan(signal.sigma_ema)


def test_make_signal_names_the_bad_kind_and_keeps_the_papers_signal():
    assert isinstance(make_signal("action_deviation", 0.1, 0.2), ActionDeviationSignal)
    with pytest.raises(ValueError, match="controller.signal='pressure'"):
        make_signal("pressure", 0.1, 0.2)


def test_hysteresis_band_switches_only_at_its_edges():
    signal = ExternalTorqueSignal(sigma_min=2.0, sigma_max=6.0, gamma=1.0)  # no smoothing
    band = HysteresisBand(alpha0=1.0, low=0.5)  # stiff again at 2 + 0.5 (6 - 2) = 4 N m
    states = []
    for force in (1.0, 5.0, 6.0, 5.0, 4.5, 4.0, 5.0, 5.9):
        states.append(band(signal.observe(CHUNKS, np.array([force, 0, 0, 0, 0, 0, 0]))))
    # stiff, stays stiff inside the band, compliant at sigma_max, stays compliant in the band,
    # stiff again at the lower edge, stays stiff below sigma_max
    assert states == [1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0]
    with pytest.raises(ValueError, match="hysteresis_low=1.0"):
        HysteresisBand(low=1.0)


def _force_runtime(tmp_path, torques):
    cfg = _compose(tmp_path, "force_threshold")
    assert (cfg["signal"], cfg["alpha_map"]) == ("external_torque", "hysteresis")
    gains = gain_controller_from_config(cfg, sigma_min=2.0, sigma_max=6.0)
    assert isinstance(gains, AdaptiveStiffness) and gains.signal.name == "external_torque"
    config = RuntimeConfig.from_mapping(cfg)

    def sample_fn(observation):
        return np.zeros((config.controller.num_samples, 100, 7))

    runtime = PolicyRuntime(sample_fn, denormalize, gains, LOWER, UPPER, config)
    runtime.reset(np.zeros(7))
    alphas, stiffness = [], []
    for step, torque in enumerate(torques):
        runtime.on_observation(step, IMAGE, torque)
        runtime.joint_target(step)
        for _ in range(SCHEDULE.ticks_in_step(step)):
            k, _ = runtime.gains(0)
            alphas.append(gains.alpha)
            stiffness.append(k.copy())
    return runtime, gains, np.array(alphas), np.array(stiffness)


def test_force_heuristic_goes_compliant_under_a_large_force_through_the_same_slew_limit(tmp_path):
    push = np.array([0, 12.0, 0, 0, 0, 0, 0])  # ||tau_ext|| = 12 N m > sigma_max = 6
    torques = [np.zeros(7)] * 8 + [push] * 40 + [np.zeros(7)] * 60
    runtime, gains, alphas, stiffness = _force_runtime(tmp_path, torques)
    steps = np.abs(np.diff(alphas))
    assert steps.max() <= gains.dalpha_max + 1e-12  # the same slew limit as Proposed
    assert alphas[0] == 1.0 and alphas.min() == 0.0 and alphas[-1] == 1.0
    assert np.all(stiffness >= LOW_K - 1e-9) and np.all(stiffness <= HIGH_K + 1e-9)
    # the signal on record is the normalised force, and the spread-free chunks never moved it
    applied = [r.sigma_norm for r in runtime.log if r.applied_from_step is not None]
    assert max(applied) == 1.0 and applied[0] == 0.0


def test_force_heuristic_fails_safe_on_a_non_finite_torque(tmp_path):
    bad = np.full(7, np.nan)
    torques = [np.zeros(7)] * 8 + [bad] * 30
    runtime, gains, alphas, _ = _force_runtime(tmp_path, torques)
    assert runtime.events["nonfinite_torque"] == 30
    assert gains.alpha_target == 0.0 and alphas[-1] == 0.0  # slewed to the low profile
    assert np.abs(np.diff(alphas)).max() <= gains.dalpha_max + 1e-12
    # and the controller itself refuses a non-finite torque it is handed directly
    gains.reset()
    assert gains.observe(CHUNKS, bad) == 1.0 and gains.alpha_target == 0.0


def test_the_papers_signal_ignores_the_torque(tmp_path):
    cfg = _compose(tmp_path, "adaptive")
    gains = gain_controller_from_config(cfg, sigma_min=0.01, sigma_max=2.0)
    chunks = np.random.default_rng(0).normal(size=(10, 100, 7))
    sigma = gains.observe(chunks, np.full(7, 50.0))
    assert gains.sigma_ema == pytest.approx(weighted_sigma(chunks))
    assert gains.alpha_target == pytest.approx(1.0 - sigma)
