"""``python -m pact.deploy robot.host=<ip> policy=<dir>``: one trial of a policy on an FR3.

The same episode runner (``pact.control.loop.run_episode``) and the same ``PolicyRuntime`` as in
the harness, with a real robot behind the ``Robot`` protocol (``pact.robot.franky_robot``), a
camera (``robot.camera``) and the policy in its own process (``pact.robot.policy_process``). The
gains come from ``controller=`` (adaptive by default, with the policy's calibration.json) exactly
as in ``pact.eval``.

``--dry-run`` (or ``robot.dry_run=true``): everything runs against the robot's state, nothing
moves. Ctrl-C or SIGTERM: the trial stops, the gains slew to the low profile while the last
target is held (``robot.release_s``), then the motion ends. Writes to ``robot.record_dir``:
``episode_<stamp>.zip`` (the harness's episode format: ``pact.data.episode_file.load_episode``
reads it), ``result_<stamp>.json`` (the TrialResult and the runtime's events) and
``timing_<stamp>.json`` (rates and jitter against the robot's 1 kHz clock).
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf


def _intervals(times_ms: list[float], nominal_ms: float) -> dict[str, float]:
    gaps = np.diff(np.asarray(times_ms, dtype=float))
    if gaps.size == 0:
        return {"count": 0}
    error = gaps - nominal_ms
    return {"count": int(gaps.size), "nominal_ms": nominal_ms,
            "median_ms": float(np.median(gaps)), "p95_abs_jitter_ms":
            float(np.percentile(np.abs(error), 95)), "max_abs_jitter_ms":
            float(np.max(np.abs(error)))}


def timing_report(step_ms: list[float], runtime_log: list, tick_late_ms: list[float],
                  latencies_s: list[float], obs_hz: float, inference_every: int,
                  dispatch_every: int) -> dict:
    """Rates against the robot's clock: steps, inferences, dispatches; tick lateness."""
    steps = step_ms[:len(runtime_log)]
    inference = [steps[r.step] for r in runtime_log if r.inference and r.step < len(steps)]
    dispatch = [steps[r.step] for r in runtime_log if r.dispatched and r.step < len(steps)]
    period = 1000.0 / obs_hz
    late = np.asarray(tick_late_ms, dtype=float)
    return {
        "steps": _intervals(steps, period),
        "inference": _intervals(inference, inference_every * period),
        "dispatch": _intervals(dispatch, dispatch_every * period),
        "tick_late_ms": {"median": float(np.median(late)), "p99": float(np.percentile(late, 99)),
                         "max": float(np.max(late))} if late.size else {},
        "inference_latency_ms": {"median": float(np.median(latencies_s) * 1000),
                                 "max": float(np.max(latencies_s) * 1000)}
        if latencies_s else {},
    }


def run(cfg: DictConfig) -> Path:
    """The stage: one trial on the robot (module docstring)."""
    from pact.common.layout import exported_policy, resolve_policy_path
    from pact.common.results import TrialSpec
    from pact.common.thresholds import policy_thresholds
    from pact.common.utils import atomic_write_json
    from pact.control.loop import run_episode
    from pact.control.recorder import EpisodeRecorder
    from pact.control.runtime import PolicyRuntime, RuntimeConfig
    from pact.control.stiffness import gain_controller_from_config
    from pact.data.episode_file import atomic_write_bytes, encode_episode
    from pact.robot.camera import open_camera
    from pact.robot.config import fr3_joint_limits
    from pact.robot.franky_robot import FrankyRobot
    from pact.robot.policy_process import RemotePolicy

    bridge = OmegaConf.to_object(cfg.robot)
    policy_path = resolve_policy_path(cfg)
    exported_policy(policy_path)
    controller = OmegaConf.to_container(cfg.controller, resolve=True)
    controller["safety"]["frozen_image_steps"] = bridge.frozen_image_steps  # a real camera
    thresholds = policy_thresholds(policy_path, cfg) or {}
    gains = gain_controller_from_config(controller, thresholds.get("sigma_min"),
                                        thresholds.get("sigma_max"))
    lower, upper = (np.asarray(v) for v in fr3_joint_limits())
    config = RuntimeConfig.from_mapping(controller, delay_by_latency=False)

    stop = {"requested": False}

    def request_stop(signum, _frame) -> None:
        stop["requested"] = True
        print(f"pact.deploy: {signal.Signals(signum).name}: stopping (release to the low "
              "profile)", file=sys.stderr)

    previous = {s: signal.signal(s, request_stop) for s in (signal.SIGINT, signal.SIGTERM)}
    camera = open_camera(bridge.camera, int(cfg.sim.camera.width), int(cfg.sim.camera.height))
    policy = RemotePolicy(policy_path, int(controller["num_samples"]), int(cfg.seed),
                          bridge.inference_timeout_s,
                          prior_mean_first=controller["execute"] == "prior_mean")
    low = controller.get("low") or controller.get("fail_safe") or controller["gains"]
    robot = None
    try:
        runtime = PolicyRuntime(
            lambda obs: policy.sample(obs.image, obs.external_torque, obs.joint_position,
            obs.torque_change), policy.denormalize, gains, lower, upper, config)
        robot = FrankyRobot(bridge, camera, np.asarray(cfg.sim.robot.home_q), lower, upper,
                            (np.asarray(low["k"]), np.asarray(low["d"])),
                            control_hz=float(cfg.sim.control_hz), obs_hz=float(cfg.sim.obs_hz),
                            stop_requested=lambda: stop["requested"])
        recorder = EpisodeRecorder(frames=True)
        print(f"pact.deploy: {'dry run' if bridge.dry_run else 'trial'} on {bridge.host}, "
              f"policy {policy_path} (pid {policy.pid})", file=sys.stderr, flush=True)
        result = run_episode(robot, runtime, TrialSpec(0, bridge.direction, int(cfg.seed)),
                             recorder)
        robot.release(gains, bridge.release_s)
    finally:
        if robot is not None:
            robot.close()
        policy.close()
        camera.close()
        for s, handler in previous.items():
            signal.signal(s, handler)
    out = Path(str(bridge.record_dir)).expanduser()
    out.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    record = recorder.episode_arrays()
    meta = {"direction": bridge.direction, "stiffness_profile": str(cfg.controller.name),
            "seed": int(cfg.seed), "human_model": "real", "success": result.success,
            "failure_reason": result.failure_reason, "length": len(recorder),
            "robot_host": bridge.host, "dry_run": bridge.dry_run, "policy": str(policy_path),
            "sigma_norm": recorder.rows["sigma_norm"], "alpha": recorder.rows["alpha"]}
    atomic_write_bytes(out / f"episode_{stamp}.zip", encode_episode(
        record, meta, store_image_size=cfg.data.store_image_size))
    atomic_write_json(out / f"result_{stamp}.json", result.to_json())
    timing = timing_report(robot.timing["step_robot_ms"], runtime.log,
                           robot.timing["tick_late_ms"], runtime.latencies_s,
                           config.controller.rates.obs_hz, config.controller.inference_every,
                           config.controller.dispatch_every)
    timing["gains_readback"] = [g.tolist() for g in robot.gains_readback]
    atomic_write_json(out / f"timing_{stamp}.json", timing)
    print(f"pact.deploy: {len(recorder)} steps, events {dict(runtime.events)}; wrote "
          f"{out}/episode_{stamp}.zip", file=sys.stderr)
    return out
