"""``python -m pact.deploy robot.host=<ip> policy=<dir>``: one trial of a policy on an FR3.

The same episode runner (``pact.control.loop.run_episode``) and the same ``PolicyRuntime`` as in
the harness, with a real robot behind the ``Robot`` protocol (``pact.robot.franky_robot``), a
camera (``robot.camera``) and the policy in its own process (``pact.robot.policy_process``). The
gains come from ``controller=`` (adaptive by default, with the policy's calibration.json) exactly
as in ``pact.eval``.

``--dry-run`` (or ``robot.dry_run=true``): everything runs against the robot's state, nothing
moves. The first Ctrl-C or SIGTERM ends the trial: the gains slew to the low profile while the
last target is held (``robot.release_s``), then the motion ends; a second one stops the motion
at once. The policy worker never sees the terminal's Ctrl-C (its own process group).

Every trial that started, however it ends (its duration, a stop, a reflex, a lost camera or
policy, an exception), is released to the low profile and writes to ``robot.record_dir``:
``episode_<stamp>.zip`` (the harness's episode format: ``pact.data.episode_file.load_episode``
reads it), ``result_<stamp>.json`` (the TrialResult with its ``failure_reason``, one of
``pact.robot.franky_robot.FAILURE_CAUSES`` or null, and the runtime's events) and
``timing_<stamp>.json`` (rates and tick lateness against the robot's 1 kHz clock, and the gains
franky held at every tick). An exception is raised again after its records are written. A
refusal before the motion (a wrong model, an unacknowledged error, a bias, the start pose)
writes nothing and moves nothing.
"""

from __future__ import annotations

import math
import signal
import sys
import time
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from pact.common.errors import PactError


def _intervals(times_ms: list[float], nominal_ms: float) -> dict[str, float]:
    gaps = np.diff(np.asarray(times_ms, dtype=float))
    if gaps.size == 0:
        return {"count": 0}
    error = gaps - nominal_ms
    return {"count": int(gaps.size), "nominal_ms": nominal_ms,
            "median_ms": float(np.median(gaps)), "p95_abs_jitter_ms":
            float(np.percentile(np.abs(error), 95)), "max_abs_jitter_ms":
            float(np.max(np.abs(error)))}


def _spread(values) -> dict[str, float]:
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {}
    return {"median": float(np.median(values)), "p99": float(np.percentile(values, 99)),
            "max": float(np.max(values))}


def timing_report(step_ms: list[float], runtime_log: list, tick_late_ms: list[float],
                  latencies_s: list[float], obs_hz: float, inference_every: int,
                  dispatch_every: int, tick_wall_s: list[float] | None = None,
                  tick_robot_ms: list[float] | None = None) -> dict:
    """Rates against the robot's clock: steps, inferences, dispatches; tick lateness (robot ms,
    franky's clock resolution is 1 ms); the wall-clock gaps between reference updates and the
    robot clock's rate against the wall (franky-sim slows below real time on a loaded CPU, so
    lateness in robot ms reads low there by that factor)."""
    steps = step_ms[:len(runtime_log)]
    inference = [steps[r.step] for r in runtime_log if r.inference and r.step < len(steps)]
    dispatch = [steps[r.step] for r in runtime_log if r.dispatched and r.step < len(steps)]
    period = 1000.0 / obs_hz
    late = np.asarray(tick_late_ms, dtype=float)
    return {
        "steps": _intervals(steps, period),
        "inference": _intervals(inference, inference_every * period),
        "dispatch": _intervals(dispatch, dispatch_every * period),
        "tick_late_ms": _spread(late),
        "reference_gap_wall_ms": _spread(1000.0 * np.diff(tick_wall_s or [])),
        "robot_clock_per_wall": (float((tick_robot_ms[-1] - tick_robot_ms[0]) / 1000.0
                                       / (tick_wall_s[-1] - tick_wall_s[0]))
                                 if tick_wall_s and len(tick_wall_s) > 1 else None),
        "inference_latency_ms": {"median": float(np.median(latencies_s) * 1000),
                                 "max": float(np.max(latencies_s) * 1000)}
        if latencies_s else {},
    }


class StopSignals:
    """SIGINT / SIGTERM / SIGHUP: the first ends the trial (release, then stop; before the motion,
    an abort with nothing moved), a second stops at once."""

    def __init__(self) -> None:
        self.count = 0
        self.name = ""

    def __call__(self, signum, _frame) -> None:
        self.count += 1
        self.name = signal.Signals(signum).name
        what = ("stopping (release to the low profile)" if self.count == 1
                else "stopping the motion at once")
        print(f"pact.deploy: {self.name}: {what}", file=sys.stderr, flush=True)


def run(cfg: DictConfig) -> Path:
    """The stage: one trial on the robot (module docstring)."""
    from pact.common.layout import exported_policy, resolve_policy_path
    from pact.common.results import TrialResult, TrialSpec
    from pact.common.thresholds import policy_thresholds
    from pact.control.command_guard import CommandGuard, GuardLimits
    from pact.control.loop import run_episode
    from pact.control.recorder import EpisodeRecorder
    from pact.control.runtime import PolicyRuntime, RuntimeConfig
    from pact.control.stiffness import gain_controller_from_config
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
    # every tick's reference and gains, bounded as in the harness (pact.control.command_guard)
    guard = CommandGuard(GuardLimits(tuple(lower), tuple(upper),
                                     control_hz=float(cfg.sim.control_hz)))
    config = RuntimeConfig.from_mapping(controller, delay_by_latency=False)
    spec = TrialSpec(0, bridge.direction, int(cfg.seed))

    stops = StopSignals()
    # SIGHUP too: an ssh session that drops must not leave the arm running
    previous = {s: signal.signal(s, stops) for s in (signal.SIGINT, signal.SIGTERM,
                                                      signal.SIGHUP)}
    camera = open_camera(bridge.camera, int(cfg.sim.camera.width), int(cfg.sim.camera.height))
    policy = RemotePolicy(policy_path, int(controller["num_samples"]), int(cfg.seed),
                          bridge.inference_timeout_s,
                          prior_mean_first=controller["execute"] == "prior_mean",
                          extra_latency_s=bridge.policy_extra_latency_s,
                          runtime=str(controller.get("inference_runtime", "auto")))

    def end_reason() -> tuple[str, str] | None:
        if stops.count:
            return "operator_stop", f"{stops.name} from the operator"
        code = policy.process.poll()  # dead: the release holds the last target, gains low
        return None if code is None else ("policy", f"the policy process exited (code {code})")

    robot = None
    recorder = EpisodeRecorder(frames=True, frame_shape=(int(cfg.sim.camera.height),
                                                         int(cfg.sim.camera.width), 3))
    error = None
    try:
        runtime = PolicyRuntime(
            lambda obs: policy.submit(obs.image, obs.external_torque, obs.joint_position,
                                      obs.torque_change),
            policy.denormalize, gains, lower, upper, config)
        if stops.count:  # before connecting: nothing to release
            raise PactError(f"pact.deploy: {stops.name} before connecting: aborted, no motion "
                            "was started")
        robot = FrankyRobot(bridge, camera, np.asarray(cfg.sim.robot.home_q), lower, upper,
                            gains.gains_at_reset(), control_hz=float(cfg.sim.control_hz),
                            obs_hz=float(cfg.sim.obs_hz), end_reason=end_reason,
                            stop_now=lambda: stops.count >= 2)
        print(f"pact.deploy: {'dry run' if bridge.dry_run else 'trial'} on {bridge.host}, "
              f"policy {policy_path} (pid {policy.pid})", file=sys.stderr, flush=True)
        try:
            run_episode(robot, runtime, spec, recorder, guard=guard)
        except Exception as err:  # any error: released and recorded below, then raised
            if math.isnan(robot.t0_ms):
                raise  # refused before the motion: nothing moved, nothing to record
            error = err
            robot._end("exception", f"{type(err).__name__}: {err}")
        try:
            robot.release(gains, bridge.release_s)
        except Exception as err:  # any error: the record still gets written
            error = error or err
            robot._end("exception", f"release: {type(err).__name__}: {err}")
    finally:
        if robot is not None and robot.motion is not None:
            robot.close()
        policy.close()
        camera.close()
        for s, handler in previous.items():
            signal.signal(s, handler)
    result = TrialResult.from_outcome(spec, robot.outcome(), runtime.summary())  # released
    result.details["inference_runtime"] = policy.runtime  # what sampled, and why
    result.details["inference_runtime_choice"] = policy.runtime_choice
    result.details["command_guard"] = {**guard.counts, "ticks_acted": guard.ticks_acted}
    out = write_records(cfg, bridge, policy_path, robot, runtime, recorder, result, config)
    if error is not None:
        raise error
    return out


def write_records(cfg: DictConfig, bridge, policy_path: Path, robot, runtime, recorder,
                  result, config) -> Path:
    """episode_<stamp>.zip, result_<stamp>.json and timing_<stamp>.json of one trial."""
    from pact.common.utils import atomic_write_json
    from pact.data.episode_file import atomic_write_bytes, encode_episode

    out = Path(str(bridge.record_dir)).expanduser()
    out.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    meta = {"direction": bridge.direction, "stiffness_profile": str(cfg.controller.name),
            "seed": int(cfg.seed), "human_model": "real", "success": result.success,
            "failure_reason": result.failure_reason, "length": len(recorder),
            "robot_host": bridge.host, "dry_run": bridge.dry_run, "policy": str(policy_path),
            "sigma_norm": recorder.rows["sigma_norm"], "alpha": recorder.rows["alpha"]}
    if len(recorder):
        atomic_write_bytes(out / f"episode_{stamp}.zip", encode_episode(
            recorder.episode_arrays(), meta, store_image_size=cfg.data.store_image_size))
    atomic_write_json(out / f"result_{stamp}.json", result.to_json())
    timing = timing_report(robot.timing["step_robot_ms"], runtime.log,
                           robot.timing["tick_late_ms"], runtime.latencies_s,
                           config.controller.rates.obs_hz, config.controller.inference_every,
                           config.controller.dispatch_every, robot.timing["tick_wall_s"],
                           robot.timing["tick_robot_ms"])
    timing["gains_readback"] = [g.tolist() for g in robot.gains_readback]
    timing["reference_readback"] = robot.reference_readback  # what franky held, per step
    timing["gains_ticks"] = robot.timing["gains_ticks"]
    timing["command_success_rate"] = robot.timing["command_success_rate"]  # one per step
    atomic_write_json(out / f"timing_{stamp}.json", timing)
    print(f"pact.deploy: {len(recorder)} steps, ended by {result.failure_reason or 'duration'}, "
          f"events {dict(runtime.events)}; wrote {out}/result_{stamp}.json", file=sys.stderr)
    return out
