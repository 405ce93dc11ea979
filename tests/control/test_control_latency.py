"""A configured inference latency (issue 14, item 2): closed-loop eval applies each result
floor(latency x 30 Hz) steps late, the same in every run (``eval.inference_latency_s``), and
harness v2 switches it on together with the sensing it brings (``conf/harness/v2.yaml``).
"""

from __future__ import annotations

import numpy as np
import pytest
from control_test_utils import runtime_config

from pact.config.stages import EvalConfig
from pact.control.profiles import HIGH_D, HIGH_K, LOW_D, LOW_K
from pact.control.runtime import PolicyRuntime, RuntimeConfig
from pact.control.stiffness import AdaptiveStiffness


class _Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _runtime(measured_s: float, **config) -> PolicyRuntime:
    """A runtime whose policy takes `measured_s` of (fake) wall clock per call."""
    clock = _Clock()

    def sample_fn(observation):
        clock.now += measured_s
        step = float(observation.external_torque[0])
        chunk = step + 0.01 * np.arange(100.0)[:, None] * np.ones((1, 7))
        return np.repeat(chunk[None], 10, axis=0)

    gains = AdaptiveStiffness(LOW_K, LOW_D, HIGH_K, HIGH_D, 0.061, 0.216)
    runtime = PolicyRuntime(sample_fn, lambda chunk: chunk, gains, np.full(7, -100.0),
                            np.full(7, 100.0), runtime_config(external_torque_limit=None, **config),
                            clock=clock)
    runtime.reset(np.zeros(7))
    return runtime


def _first_applied_step(runtime: PolicyRuntime, steps: int = 8) -> int:
    image = np.full((8, 8, 3), 120, dtype=np.uint8)
    for step in range(steps):
        torque = np.zeros(7)
        torque[0] = step
        record = runtime.on_observation(step, image, torque)
        runtime.joint_target(step)
        if record.applied_from_step is not None:
            return step
    raise AssertionError("no result was applied")


@pytest.mark.parametrize("measured_s", [0.0, 0.02, 0.2])
def test_a_configured_latency_delays_every_result_alike_whatever_the_clock_says(measured_s):
    fixed = _runtime(measured_s, delay_by_latency=True, inference_latency_s=0.047)
    assert _first_applied_step(fixed) == 1  # floor(0.047 x 30) = 1
    assert fixed.latencies_s == [pytest.approx(measured_s)]  # still measured, for the report
    measured = _runtime(measured_s, delay_by_latency=True)  # null: the wall clock decides
    assert _first_applied_step(measured) == int(np.floor(measured_s * 30.0))
    off = _runtime(measured_s, inference_latency_s=0.047)  # delay_by_latency false: at once
    assert _first_applied_step(off) == 0


def test_the_latency_setting_reaches_the_runtime_and_is_checked():
    controller = _composed(["preset=smoke"]).controller
    from omegaconf import OmegaConf

    mapping = OmegaConf.to_container(controller, resolve=True)
    config = RuntimeConfig.from_mapping(mapping, delay_by_latency=True, inference_latency_s=0.047)
    assert (config.latency.delay_by_latency, config.latency.inference_latency_s) == (True, 0.047)
    assert RuntimeConfig.from_mapping(mapping).latency.inference_latency_s is None
    with pytest.raises(ValueError, match="inference_latency_s"):
        runtime_config(inference_latency_s=-0.01)
    with pytest.raises(ValueError, match="eval.inference_latency_s"):
        EvalConfig(inference_latency_s=float("nan"))


def test_policy_agent_passes_the_eval_latency_to_its_runtime():
    from pact.experiment.trials import policy_agent

    class _Policy:
        def sample(self, image, torque, num_samples, generator):
            raise AssertionError("not called here")

        def denormalize(self, chunk):
            return chunk

    from omegaconf import OmegaConf

    controller = OmegaConf.to_container(_composed(["preset=smoke"]).controller, resolve=True)
    settings = {"controller": controller, "calibration": None, "faults": {},
                "delay_by_latency": True, "inference_latency_s": 0.047}
    agent = policy_agent(_Policy(), 3, settings, np.full(7, -3.0), np.full(7, 3.0))
    config = agent.runtime.config
    assert (config.latency.delay_by_latency, config.latency.inference_latency_s) == (True, 0.047)


# ------------------------------------------------------------------ harness v2 switches it on


def _composed(overrides: list[str]):
    from hydra import compose, initialize_config_dir

    import pact.config.registry  # noqa: F401  (registers the typed schema)
    from pact.config.cli import CONF_DIR

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=overrides)


def test_harness_v2_switches_the_fr3_like_sensing_on_and_v1_keeps_it_off():
    v2 = _composed(["preset=smoke", "harness=v2"])
    assert (v2.eval.delay_by_latency, v2.eval.inference_latency_s) == (True, 0.047)
    robot, camera, task = v2.sim.robot, v2.sim.camera, v2.sim.task
    assert list(robot.cartesian_reflex_thresholds) == [40.0, 40.0, 40.0, 35.0, 35.0, 35.0]
    assert v2.sim.expert.force_sensor == "wrist_ft" and v2.sim.expert.max_travel.backward == 0.225
    assert max(robot.tau_ext_model_error_std) == 1.0 and max(robot.tau_ext_noise_std) == 0.2
    assert max(robot.tau_ext_bias_std) == 0.3 and robot.tau_ext_bias_time_constant_s == 300.0
    assert camera.noise_std == 2.0 and task.attribute_drops is True
    v1 = _composed(["preset=smoke", "harness=v1"])
    assert (v1.eval.delay_by_latency, v1.eval.inference_latency_s) == (False, None)
    assert v1.controller.safety.frozen_image_steps == 0
    assert v1.sim.robot.cartesian_reflex_thresholds is None and v1.sim.camera.noise_std == 0.0
    assert not any(v1.sim.robot.tau_ext_bias_std) and v1.sim.task.attribute_drops is False
    assert not any(v1.sim.robot.tau_ext_model_error_std)
    assert v1.sim.expert.force_sensor == "tau_ext" and v1.sim.expert.max_travel.backward == 0.30


def test_harness_v2_turns_the_frozen_frame_detector_on():
    # conf/config.yaml lists `harness` after `controller` and `eval`, so their schema defaults
    # cannot reset what the harness sets.
    assert _composed(["preset=smoke", "harness=v2"]).controller.safety.frozen_image_steps == 5
    for controller in ("fixed_low", "adaptive"):
        overrides = ["preset=smoke", "harness=v2", f"controller={controller}"]
        assert _composed(overrides).controller.safety.frozen_image_steps == 5


def test_policy_agent_feeds_the_policy_what_its_runtime_observed_at_the_step():
    """The eval's sample_fn passes the step's measured q and torque change (model tokens)."""
    from omegaconf import OmegaConf

    from pact.control.torque_change import torque_change
    from pact.experiment.trials import policy_agent

    seen: list[dict] = []

    class _Policy:
        def sample(self, image, torque, num_samples, generator, joint_position=None,
                   torque_change=None, prior_mean_first=False):
            seen.append({"q": joint_position, "change": torque_change})
            return np.zeros((num_samples, 100, 7))

        def denormalize(self, chunk):
            return chunk

    controller = OmegaConf.to_container(_composed(["preset=smoke"]).controller, resolve=True)
    settings = {"controller": controller, "calibration": None, "faults": {},
                "delay_by_latency": False}
    agent = policy_agent(_Policy(), 3, settings, np.full(7, -3.0), np.full(7, 3.0))
    torques = np.random.default_rng(2).normal(0.0, 1.0, size=(9, 7))
    agent.reset({"joint_position": np.zeros(7)})
    for step, tau in enumerate(torques):
        image = np.full((8, 8, 3), 100 + step, dtype=np.uint8)  # a live camera: not frozen
        agent.act(step, {"image": image, "external_torque": tau,
                         "joint_position": np.full(7, 0.1 * step)})
    every = int(controller["inference_every"])
    assert len(seen) == len(range(0, 9, every))
    for call, step in zip(seen, range(0, 9, every), strict=True):
        np.testing.assert_allclose(call["q"], np.full(7, 0.1 * step))
        np.testing.assert_allclose(call["change"], torque_change(torques)[step])


@pytest.mark.parametrize("latency_s, stale", [(0.047, False), (0.17, True)])
def test_an_answer_older_than_its_inference_period_never_raises_stiffness(latency_s, stale):
    """Issue 43: a result applied more than inference_every (4) steps after its observation
    may lower alpha, never raise it. The samples here agree exactly (sigma 0: "be stiff")."""
    runtime = _runtime(0.0, delay_by_latency=True, inference_latency_s=latency_s)
    runtime.gain_controller.alpha_target = 0.2  # compliant before the answer lands
    applied = _first_applied_step(runtime)
    assert applied == int(np.floor(latency_s * 30.0))  # 1 step (fresh) or 5 (stale)
    if stale:
        assert runtime.gain_controller.alpha_target == 0.2  # kept compliant
        assert runtime.events["stale_answer_capped"] == 1
    else:
        assert runtime.gain_controller.alpha_target > 0.2  # a fresh confident answer stiffens
        assert runtime.events["stale_answer_capped"] == 0
