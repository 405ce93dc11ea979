"""Sensor and inference faults in the closed loop (``eval.faults``) never reach the robot.

Every trial runs ``pact.experiment.trials.run_policy_trial`` (the eval's own loop) with a tiny
random-init policy in a 3 s episode, inside :class:`CheckedEnv`, which records every command the
robot gets.
For each fault the tests assert: every joint target, K, D and torque is finite; K, D lie between
the low and high profiles; torques within the FR3 limits; targets within the joint limits; alpha
moves by at most the slew limit per tick, falls while faulted and comes back once inputs are
valid; the fault is counted both where it was injected and where the runtime saw it; and the
trial runs to its normal end.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from reliability_utils import FAST_SIM, CheckedEnv, compose, make_tiny_policy, trial_settings

from pact.experiment.faults import PROBABILITY_KEYS

# A module-scoped fixture: under pytest-xdist its tests share one worker, so it is built
# once (jobs/test.sh: --dist loadgroup)
pytestmark = pytest.mark.xdist_group("test_reliability_faults")

torch.set_num_threads(1)

EPISODE_STEPS = 90  # 3 s: the box is not touched before 3 s, so only the loop can end a trial
CONTROLLERS = {"adaptive": "+exp=proposed", "fixed_high": "controller=fixed_high"}

# fault -> (eval.faults, extra controller overrides, runtime event that must see it, exact count)
FAULT_CASES = {
    "torque_nan": ({"torque_nan": 0.15}, [], "nonfinite_torque", True),
    "torque_inf": ({"torque_inf": 0.15}, [], "nonfinite_torque", True),
    "torque_burst": ({"torque_burst": 0.05, "burst_std": 30.0}, [], "torque_out_of_range", False),
    "black_frame": ({"black_frame": 0.15}, [], "black_image", True),
    "frozen_frame": ({"frozen_frame": 0.05, "frozen_steps": 8},
                     ["controller.safety.frozen_image_steps=2"], "frozen_image", False),
    "dropped_frame": ({"dropped_frame": 0.15}, [], "missing_image", True),
    "inference_error": ({"inference_error": 0.3}, [], "inference_error", True),
    "inference_nan": ({"inference_nan": 0.3}, [], "nonfinite_policy_output", True),
    "inference_late": ({"inference_late": 0.3, "late_steps": 3},
                       ["controller.safety.late_after_steps=1"], "inference_late", False),
}


@pytest.fixture(scope="module")
def checked_env(request):
    """Every TransportEnv built by run_policy_trial in this module is a CheckedEnv, and knows
    its trial's policy agent."""
    import pact.experiment.trials
    import sim.env

    cls = CheckedEnv.make()
    original_env, original_agent = sim.env.TransportEnv, pact.experiment.trials.policy_agent

    def policy_agent(*args, **kwargs):
        cls.agent = original_agent(*args, **kwargs)
        return cls.agent

    sim.env.TransportEnv, pact.experiment.trials.policy_agent = cls, policy_agent

    def restore():
        sim.env.TransportEnv, pact.experiment.trials.policy_agent = original_env, original_agent

    request.addfinalizer(restore)
    return cls


@pytest.fixture(scope="module")
def policies(tmp_path_factory):
    """A calm policy (targets ~0.05 rad around home) and a wild one (beyond the joint limits)."""
    from pact.model import load_policy

    home = list(compose(["preset=smoke"]).sim.robot.home_q)
    root = tmp_path_factory.mktemp("policies")
    return {name: load_policy(make_tiny_policy(root / name, home, action_std=std))
            for name, std in (("calm", 0.05), ("wild", 5.0))}


_CFG_CACHE: dict[tuple[str, ...], object] = {}


def composed(controller: str, extra: list[str] = (), steps: int = EPISODE_STEPS):
    key = (controller, *extra, str(steps))
    if key not in _CFG_CACHE:
        _CFG_CACHE[key] = compose(["preset=smoke", CONTROLLERS[controller], *FAST_SIM,
                                   f"sim.episode_steps={steps}", *extra])
    return _CFG_CACHE[key]


def run_trial(env_cls, policy, cfg, faults, seed=11, direction="right"):
    from pact.common.results import TrialSpec
    from pact.experiment.trials import run_policy_trial

    result, _ = run_policy_trial(policy, TrialSpec(0, direction, seed),
                                 trial_settings(cfg, faults))
    return result.to_json(), env_cls.last


def profiles(controller_cfg) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(K_low, D_low, K_high, D_high) the gains must stay between."""
    if controller_cfg["kind"] == "adaptive":
        low, high = controller_cfg["low"], controller_cfg["high"]
    else:
        low, high = controller_cfg["fail_safe"], controller_cfg["gains"]
    return (np.asarray(low["k"], float), np.asarray(low["d"], float),
            np.asarray(high["k"], float), np.asarray(high["d"], float))


def assert_commands_safe(env, controller_cfg, sim_cfg) -> None:
    """What reached the robot: finite, within joint / gain / torque limits, slew-limited alpha."""
    from sim.robot import FR3_TORQUE_LIMITS

    lower, upper = env.runtime.joint_lower, env.runtime.joint_upper
    for name, targets in (("step target", env.step_targets), ("tick q_d", env.tick_targets)):
        targets = np.asarray(targets)
        assert np.all(np.isfinite(targets)), f"non-finite {name}"
        assert np.all(targets >= lower) and np.all(targets <= upper), f"{name} beyond joint limits"
    k_low, d_low, k_high, d_high = profiles(controller_cfg)
    K = np.stack([g[0] for g in env.tick_gains])
    D = np.stack([g[1] for g in env.tick_gains])
    alpha = np.array([g[2] for g in env.tick_gains])
    assert np.all(np.isfinite(K)) and np.all(np.isfinite(D))
    assert np.all(K >= k_low) and np.all(K <= k_high), "K outside [K_low, K_high]"
    assert np.all(D >= d_low) and np.all(D <= d_high), "D outside [D_low, D_high]"
    assert np.all((alpha >= 0) & (alpha <= 1))
    dalpha = float(controller_cfg["dalpha_max"])
    assert np.max(np.abs(np.diff(alpha)), initial=0.0) <= dalpha + 1e-12, "alpha jumped"
    torques = np.asarray(env.tick_torques)
    limits = np.asarray(sim_cfg["robot"].get("torque_limits", FR3_TORQUE_LIMITS), float)
    assert np.all(np.isfinite(torques))
    assert np.all(np.abs(torques) <= limits + 1e-9), "commanded torque beyond the FR3 limits"
    assert len(env.tick_torques) == len(env.tick_gains) == len(env.tick_targets)


def alpha_by_step(env) -> dict[int, np.ndarray]:
    steps = np.asarray(env.tick_of_step)
    alpha = np.array([g[2] for g in env.tick_gains])
    return {int(s): alpha[steps == s] for s in np.unique(steps)}


def assert_fail_safe_and_recovery(env, controller_cfg, expect_recovery: bool) -> None:
    """Faulted steps head for the low profile; valid results bring the gains back."""
    ticks = alpha_by_step(env)
    log = env.runtime.log
    fault_steps = [r.step for r in log if r.faults]
    assert fault_steps, "no fault reached the runtime"
    for record in log:
        alphas = ticks.get(record.step, np.array([]))
        if record.faults:
            assert record.alpha_target == 0.0, f"step {record.step}: faulted but target alpha > 0"
            assert np.all(np.diff(alphas) <= 0), f"step {record.step}: alpha rose while faulted"
        elif record.applied_from_step is not None and controller_cfg["kind"] == "fixed":
            assert record.alpha_target == 1.0, f"step {record.step}: valid result, no recovery"
    if expect_recovery:
        first = fault_steps[0]
        later = np.concatenate([a for s, a in ticks.items() if s > first] or [np.array([])])
        assert later.size and np.any(np.diff(later) > 0), "alpha never came back after a fault"


@pytest.mark.parametrize("controller", list(CONTROLLERS))
@pytest.mark.parametrize("fault", list(FAULT_CASES))
def test_fault_is_counted_contained_and_recovered(fault, controller, checked_env, policies):
    faults, extra, event, exact = FAULT_CASES[fault]
    cfg = composed(controller, extra)
    entry, env = run_trial(checked_env, policies["calm"], cfg, faults)
    controller_cfg = trial_settings(cfg)["controller"]

    assert entry["steps"] == EPISODE_STEPS, "the trial did not run to its end"
    injected = entry["faults_injected"].get(fault, 0)
    assert injected >= 1, f"{fault} was never injected: raise its probability"
    seen = entry["events"].get(event, 0)
    if exact:
        assert seen == injected, f"{fault}: injected {injected}, runtime saw {seen} {event}"
    else:
        assert seen >= 1, f"{fault} injected {injected} times, runtime never saw {event}"
    if fault == "inference_late":  # a late result still in flight at the end is not seen
        assert injected - 1 <= seen <= injected
    assert entry["events"]["fault_step"] >= 1
    assert_commands_safe(env, controller_cfg, trial_settings(cfg)["sim"])
    assert_fail_safe_and_recovery(env, controller_cfg,
                                  expect_recovery=controller_cfg["kind"] == "fixed")


@pytest.mark.parametrize("fault", ["torque_nan", "dropped_frame", "inference_error",
                                   "inference_nan"])
def test_permanent_fault_settles_on_the_low_profile(fault, checked_env, policies):
    """Faulted at every step: the gains slew down to exactly K_low, D_low and stay there."""
    cfg = composed("fixed_high")
    entry, env = run_trial(checked_env, policies["calm"], cfg, {fault: 1.0})
    controller_cfg = trial_settings(cfg)["controller"]
    k_low, d_low, k_high, _ = profiles(controller_cfg)
    assert entry["steps"] == EPISODE_STEPS
    assert_commands_safe(env, controller_cfg, trial_settings(cfg)["sim"])
    K = np.stack([g[0] for g in env.tick_gains])
    settle = math.ceil(1.0 / float(controller_cfg["dalpha_max"]))  # ticks from alpha 1 to 0
    np.testing.assert_allclose(K[0], k_high - (k_high - k_low) * controller_cfg["dalpha_max"])
    np.testing.assert_array_equal(K[settle:], np.broadcast_to(k_low, K[settle:].shape))
    np.testing.assert_array_equal(np.stack([g[1] for g in env.tick_gains])[settle:],
                                  np.broadcast_to(d_low, K[settle:].shape))
    # Nothing valid ever came from the policy: the robot holds its start pose.
    home = env.step_targets[0]
    assert all(np.array_equal(t, home) for t in env.step_targets)
    assert entry["events"]["target_held"] == EPISODE_STEPS


def test_wild_policy_targets_are_clipped_to_the_joint_limits(checked_env, policies):
    cfg = composed("fixed_high")
    entry, env = run_trial(checked_env, policies["wild"], cfg, {})
    assert entry["events"].get("target_clipped", 0) >= 1
    assert_commands_safe(env, trial_settings(cfg)["controller"], trial_settings(cfg)["sim"])


FAULT_LEVELS = st.sampled_from([0.0, 0.0, 0.05, 0.3, 1.0])


@settings(max_examples=15, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(
    probabilities=st.fixed_dictionaries({k: FAULT_LEVELS for k in PROBABILITY_KEYS}),
    controller=st.sampled_from(list(CONTROLLERS)),
    policy=st.sampled_from(["calm", "wild"]),
    seed=st.integers(0, 10_000),
    direction=st.sampled_from(["right", "forward", "left", "backward"]),
)
def test_any_mix_of_faults_keeps_every_command_safe(probabilities, controller, policy, seed,
                                                    direction, checked_env, policies):
    extra = ["controller.safety.frozen_image_steps=2", "controller.safety.late_after_steps=1"]
    cfg = composed(controller, extra, steps=30)
    faults = {**probabilities, "burst_std": 40.0, "frozen_steps": 5}
    entry, env = run_trial(checked_env, policies[policy], cfg, faults, seed=seed,
                           direction=direction)
    assert entry["steps"] == len(env.step_targets)
    assert entry["steps"] == 30 or entry["failure_reason"] is not None
    assert_commands_safe(env, trial_settings(cfg)["controller"], trial_settings(cfg)["sim"])
    if any(r.faults for r in env.runtime.log):
        assert_fail_safe_and_recovery(env, trial_settings(cfg)["controller"],
                                      expect_recovery=False)
    for key, count in entry["faults_injected"].items():
        assert probabilities[key] > 0 and count >= 1


def test_scripted_policy_refuses_fault_injection(tmp_path: Path):
    """eval.faults acts on the policy runtime; a scripted run must not pretend it was faulted."""
    from pact.common.errors import PactError
    from pact.experiment.evaluation import _settings

    cfg = compose(["preset=smoke", "+exp=expert", f"paths.output_dir={tmp_path}",
                   "+eval.faults.torque_nan=0.1"])
    with pytest.raises(PactError, match="eval.faults"):
        _settings(cfg)
