"""``FrankyRobot``: a real FR3 (or franky-sim) as a robot of ``pact.control.loop``.

The loop calls, per 30 Hz step, ``apply_tick(q_d, K, D)`` 16 or 17 times and then ``end_step``;
here every tick publishes the joint reference and the blended gains to franky's
``JointImpedanceTrackingMotion`` (tau = K (q_d - q) - D dq + Coriolis, torque mode, 1 kHz in
libfranka's thread) and then waits until the robot's clock has advanced one 2 ms tick. So the
robot's own 1 kHz clock paces the loop, as the physics step does in the harness. Nothing on this
path waits on the policy: its answers are polled (``pact.robot.policy_process``), so a step's
own work between two ticks is the camera's latest frame, the runtime's bookkeeping and the
record (``timing_<stamp>.json`` has each tick's lateness against the robot's clock).

What it guards (each with a message naming the value at fault):
- connecting: libfranka's robot model must agree with the robot's ``O_T_EE`` (1 mm), and a robot
  reporting an error is refused unless ``robot.recover=true`` or a yes at the prompt (never
  recovered silently) (``pact.robot.connect``);
- the start: tau_ext's bias is averaged over ``robot.bias_window_s`` at rest and refused above
  half its joint's reflex threshold; then q is read, must be within ``start_tolerance_rad`` of
  the policy's start pose and is the first command; the motion starts at the gains the gain
  controller's first tick gives, so the gains never step;
- every tick: q_d finite and inside the joint limits, K and D finite and >= 0 (a violation is a
  bug upstream: the episode stops, the last valid target is held while the gains slew low);
- the reflex: ``set_collision_behavior`` with the configured thresholds; a reflex or any control
  exception ends the motion and the episode (``failure_reason`` reflex, communication_constraint
  or robot_error, with libfranka's message);
- the camera: no frame for ``robot.camera_lost_s`` ends the trial (``camera``); the runtime has
  already dropped to the low profile at the first missing frame;
- the clock: if the robot's time does not advance within ``clock_timeout_s`` the episode ends;
- stops: ``end_reason()`` -> (cause, message) or None (the deployment's: the operator's first
  Ctrl-C, a dead policy process) ends the trial at the step's end; ``stop_now()`` (a second
  Ctrl-C) ends it at the next tick and the motion is stopped at once instead of released.

On stderr, while the trial runs: ``pact.deploy: <N> steps recorded, <t> s of robot time`` once
a second of the robot's time, and ``pact.deploy: trial ended (<cause>) after <N> steps; releasing
...`` when the release starts (the operator's view of a running trial; the tests wait on them).

``dry_run``: no motion is ever started; the state, camera, policy and gains all run and are
recorded, and ``apply_tick`` only paces.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pact.common.errors import PactError
from pact.control.profiles import LOW_D, LOW_K
from pact.robot import connect
from pact.robot.config import RobotBridgeConfig
from pact.robot.watchdog import RobotSideWatchdog

FAILURE_CAUSES = ("reflex", "communication_constraint", "robot_error", "camera", "policy",
                  "operator_stop", "exception")


class RobotClockStalled(RuntimeError):
    """The robot's state stopped arriving."""


class StoppedBeforeMotion(PactError):
    """A stop (the operator's signal, a dead policy process) came before the motion started:
    the trial is aborted and the arm was never commanded."""


def robot_error_cause(message: str) -> str:
    """libfranka's error text -> reflex | communication_constraint | robot_error."""
    if "communication_constraints_violation" in message:
        return "communication_constraint"
    if "reflex" in message:
        return "reflex"
    return "robot_error"


class FrankyRobot(RobotSideWatchdog):
    """See the module docstring (the watchdog: ``pact.robot.watchdog``)."""

    def __init__(self, cfg: RobotBridgeConfig, camera, start_q: np.ndarray,
                 joint_lower: np.ndarray, joint_upper: np.ndarray,
                 initial_gains: tuple[np.ndarray, np.ndarray], control_hz: float = 500.0,
                 obs_hz: float = 30.0,
                 end_reason: Callable[[], tuple[str, str] | None] = lambda: None,
                 stop_now: Callable[[], bool] = lambda: False,
                 ask: Callable[[str], str] | None = None) -> None:
        self.franky, self.cfg, self.camera = connect.franky, cfg, camera
        self.control_hz, self.obs_hz = float(control_hz), float(obs_hz)
        self.start_q = np.asarray(start_q, dtype=float)
        self.joint_lower = np.asarray(joint_lower, dtype=float)
        self.joint_upper = np.asarray(joint_upper, dtype=float)
        self.initial_gains = tuple(np.asarray(g, dtype=float) for g in initial_gains)
        self.low_gains = (np.asarray(LOW_K, dtype=float), np.asarray(LOW_D, dtype=float))
        self._gains = self.initial_gains
        self._armed_ms = math.nan
        self._stalled = False
        self._read_ms = math.nan  # robot time of this tick's joint_position() read
        self._watchdog_ran_ms: float | None = None  # rehearsal_watchdog_probe's report
        self.end_reason, self.stop_now = end_reason, stop_now
        self.tick_ms = 1000.0 / self.control_hz
        self.motion = None
        self.timing: dict[str, list] = {"step_robot_ms": [], "tick_late_ms": [],
                                        "tick_wall_s": [], "tick_robot_ms": [],
                                        "gains_ticks": [], "command_success_rate": []}
        self.gains_readback: list[np.ndarray] = []
        self.reference_readback: list[list[float] | None] = []  # one per step
        self.stopped_reason: str | None = None  # libfranka's / the bridge's words
        self.cause: str | None = None  # one of FAILURE_CAUSES, None while the trial runs
        self.checks: dict[str, Any] = {}
        self.bias = np.zeros(7)
        self.peak_tau = np.zeros(7)
        self.step = self.tick = 0
        self.t0_ms = self.last_time_ms = math.nan
        try:
            self.robot = connect.connect(cfg.host, cfg.realtime)
            self.checks["model"] = connect.check_model(self.robot, cfg.host)
            self.checks["recovered_error"] = connect.check_errors(self.robot, cfg.host,
                                                                  cfg.recover, ask)
        except connect.ConnectError as err:
            raise PactError(str(err)) from None
        try:
            self.robot.set_collision_behavior(list(cfg.torque_thresholds),
                                              list(cfg.force_thresholds))
            self.robot.set_load(float(cfg.load_mass_kg), list(cfg.load_com_m),
                                list(cfg.load_inertia))
            self.robot.set_ee(list(cfg.ne_t_ee))
            self.checks["load"] = {"mass_kg": float(cfg.load_mass_kg),
                                   "com_m": list(cfg.load_com_m)}
        except self.franky.Exception as err:
            raise PactError(f"robot.host={cfg.host}: {type(err).__name__}: {err}") from None

    # ------------------------------------------------------------------ the robot's state
    def _state(self):
        return self.robot.state

    def _time_ms(self, state=None) -> float:
        self.last_time_ms = float((state or self._state()).time.to_msec())
        return self.last_time_ms

    def _observe(self) -> tuple[dict, dict]:
        state = self._state()
        tau = np.asarray(state.tau_ext_hat_filtered, dtype=float) - self.bias
        image = self.camera.read()
        now = self._time_ms(state)
        if image is not None:
            self._last_frame_ms = now
        obs = {"external_torque": tau.astype(np.float32),
               "joint_position": np.asarray(state.q, dtype=np.float32),
               "joint_velocity": np.asarray(state.dq, dtype=np.float32), "image": image}
        self.timing["step_robot_ms"].append(now)
        # libfranka's share of commands that reached the robot in the last 100 ms: a network
        # dropping packets shows here before the communication reflex trips
        self.timing["command_success_rate"].append(float(state.control_command_success_rate))
        self.peak_tau = np.maximum(self.peak_tau, np.abs(tau))
        info = {"time": (now - self.t0_ms) / 1000.0, "step": self.step, "phase": -1,
                "robot_time_ms": now}
        return obs, info

    def abort_if_stopped(self, stage: str) -> None:
        """Raise `StoppedBeforeMotion` if a stop has come (call only before the motion)."""
        reason = self.end_reason()
        if reason is not None:
            self.cause, self.stopped_reason = reason[0], f"{reason[1]} {stage}"
            raise StoppedBeforeMotion(f"pact.deploy: {reason[1]} {stage}: aborted, no motion "
                                      "was started")

    def _measure_bias(self) -> tuple[np.ndarray, float]:
        """(mean tau_ext (7,), the largest joint travel in rad) over the bias window."""
        print(f"pact.deploy: zeroing tau_ext over {self.cfg.bias_window_s:g} s at rest",
              file=sys.stderr, flush=True)
        readings, positions, start = [], [], self._time_ms()
        while self._time_ms() - start < 1000.0 * self.cfg.bias_window_s:
            self.abort_if_stopped("during the bias window")
            state = self._state()
            readings.append(np.asarray(state.tau_ext_hat_filtered, dtype=float))
            positions.append(np.asarray(state.q, dtype=float))
            time.sleep(0.001)
        return np.mean(readings, axis=0), float(np.max(np.ptp(positions, axis=0)))

    # ------------------------------------------------------------------ the Robot protocol
    def reset(self, *, seed: int, options: dict[str, Any]) -> tuple[dict, dict]:
        self.abort_if_stopped("before the bias window")
        self.bias, travel = self._measure_bias()
        limit = 0.5 * np.asarray(self.cfg.torque_thresholds, dtype=float)
        over = np.abs(self.bias) > limit
        if np.any(over):
            j = int(np.argmax(np.abs(self.bias) - limit))
            raise PactError(
                f"refusing to start: tau_ext bias on joint {j + 1} is {self.bias[j]:+.1f} N m "
                f"at rest, above half its reflex threshold (robot.torque_thresholds[{j}]="
                f"{self.cfg.torque_thresholds[j]}); check the payload (set_load) and that nobody "
                "touches the arm")
        q = np.asarray(self._state().q, dtype=float)  # after the bias window: the pose now
        offset = np.abs(q - self.start_q)
        if np.max(offset) > self.cfg.start_tolerance_rad:
            j = int(np.argmax(offset))
            raise PactError(
                f"refusing to start: joint {j + 1} is at {q[j]:+.3f} rad, {offset[j]:.3f} rad "
                f"from the policy's start pose {self.start_q[j]:+.3f} (robot.start_tolerance_rad"
                f"={self.cfg.start_tolerance_rad}); move the arm to sim.robot.home_q first")
        self.checks.update(bias_nm=self.bias.tolist(), bias_window_travel_rad=travel)
        self._commanded = np.clip(q, self.joint_lower, self.joint_upper)
        self.step, self.tick, self.stopped_reason, self.cause = 0, 0, None, None
        self.peak_tau = np.zeros(7)
        self.abort_if_stopped("before the motion started")  # the last moment nothing has moved
        self.t0_ms = self._time_ms()
        if not self.cfg.dry_run:
            self._gains = self.initial_gains
            self._arm(self.t0_ms)
            self.timing["gains_ticks"].append(self.read_gains().tolist())  # before any tick
        self._last_frame_ms = self.t0_ms
        return self._observe()

    @property
    def commanded_position(self) -> np.ndarray:
        return self._commanded.copy()

    def joint_position(self) -> np.ndarray:
        """The measured q (7,) rad now: the command guard bounds each tick's reference from it
        (the loop asks just before ``apply_tick``, whose watchdog reuses this read's time)."""
        state = self._state()
        self._read_ms = float(state.time.to_msec())
        return np.asarray(state.q, dtype=float)

    def apply_tick(self, q_desired: np.ndarray, K: np.ndarray, D: np.ndarray) -> bool:  # noqa: N803
        q_d, k, d = (np.asarray(v, dtype=float) for v in (q_desired, K, D))
        bad = (not np.all(np.isfinite(q_d)) or np.any(q_d < self.joint_lower)
               or np.any(q_d > self.joint_upper) or not np.all(np.isfinite(k))
               or not np.all(np.isfinite(d)) or np.any(k < 0) or np.any(d < 0))
        if bad:  # the caller releases from the last valid target (self._commanded)
            raise ValueError(f"tick {self.tick}: refusing command q_d={q_d}, K={k}, D={d} "
                             "(non-finite, negative or outside the joint limits)")
        if self.stop_now():
            self._end("operator_stop", "a stop signal")
            if "second stop signal" not in self.stopped_reason:
                self.stopped_reason += "; a second stop signal: stopped at once"
            return True
        if self.motion is not None:
            stalled = self._rehearsal_stall(self.last_time_ms)
            # the robot's time of joint_position()'s read this tick, else a fresh read (after a
            # rehearsal stall or without the guard)
            now = self._time_ms() if stalled or math.isnan(self._read_ms) else self._read_ms
            self._read_ms = math.nan
            if self._watchdog(now):
                return True
            try:
                self.motion.set_reference(self.franky.JointReference(q_d))
                self.motion.set_gains(self.franky.JointImpedanceGains(k, d))
                self._gains = (k, d)
            except self.franky.Exception as err:
                message = f"{type(err).__name__}: {err}"
                self._end(robot_error_cause(message), message)
                return True
        self._commanded = q_d
        self.tick += 1
        self.timing["tick_wall_s"].append(time.monotonic())
        late = self._wait_for_tick(self.t0_ms + self.tick * self.tick_ms)
        self.timing["tick_late_ms"].append(late)
        self.timing["tick_robot_ms"].append(self.last_time_ms)
        if self.motion is not None:
            if not self.robot.is_in_control:
                message = self._motion_error() or "motion ended"
                self._end(robot_error_cause(message), message)
                return True
            self.timing["gains_ticks"].append(self.read_gains().tolist())
        return False

    def _end(self, cause: str, message: str) -> None:
        if self.cause is None:
            self.cause, self.stopped_reason = cause, message

    def _wait_for_tick(self, due_ms: float) -> float:
        """Sleep until the robot's clock reaches due_ms; returns how late (ms) the tick is."""
        now, last_change, last = self._time_ms(), time.monotonic(), None
        while now < due_ms:
            # Most of the wait in one sleep, then 0.2 ms polls: reading the state is a copy of
            # libfranka's whole RobotState, and polling it flat out takes the CPU the policy
            # process needs on a 2-core PC.
            ahead_ms = due_ms - now
            time.sleep(max(0.0002, (ahead_ms - 0.4) / 1000.0))
            now = self._time_ms()
            if now != last:
                last, last_change = now, time.monotonic()
            elif time.monotonic() - last_change > self.cfg.clock_timeout_s:
                raise RobotClockStalled(f"robot time stuck at {now:.0f} ms for "
                                        f"{self.cfg.clock_timeout_s} s")
        return now - due_ms

    def _motion_error(self) -> str | None:
        try:
            self.robot.join_motion(0.0)
        except self.franky.Exception as err:
            return f"{type(err).__name__}: {err}"
        return None

    def read_gains(self) -> np.ndarray | None:
        """The target stiffness (7,) the motion holds now (franky's copy), None in a dry run."""
        return None if self.motion is None else np.asarray(self.motion.get_gains().stiffness)

    def end_step(self, joint_target: np.ndarray) -> tuple[dict, bool, bool, dict]:
        if self.motion is not None:  # what franky held at the step's last tick (read there)
            self.gains_readback.append(np.asarray(self.timing["gains_ticks"][-1]))
            reference = self.motion.get_reference()  # the reference franky holds, read back
            self.reference_readback.append(
                None if reference is None else np.asarray(reference.q, dtype=float).tolist())
        self.step += 1
        obs, info = self._observe()
        if self.step % max(1, round(self.obs_hz)) == 0:  # once a second of the robot's time
            print(f"pact.deploy: {self.step} steps recorded, {info['time']:.1f} s of robot time",
                  file=sys.stderr, flush=True)
        if self.cause is None:
            lost_ms = info["robot_time_ms"] - self._last_frame_ms
            if lost_ms > 1000.0 * self.cfg.camera_lost_s:
                self._end("camera", f"no camera frame for {lost_ms:.0f} ms "
                                    f"(robot.camera_lost_s={self.cfg.camera_lost_s})")
            elif (reason := self.end_reason()) is not None:
                self._end(*reason)
        terminated = self.cause is not None
        truncated = self.step >= round(self.cfg.duration_s * self.obs_hz)
        return obs, terminated, truncated, info

    def outcome(self) -> dict[str, Any]:
        return {
            "success": None,  # no judge on a robot: the lab scores the trial
            "failure_reason": self.cause,
            "peak_abs_external_torque": self.peak_tau.tolist(),
            "duration_s": (self.last_time_ms - self.t0_ms) / 1000.0,  # the robot may be gone
            "steps": int(self.step),
            "details": {"stopped": self.stopped_reason, "dry_run": self.cfg.dry_run,
                        "host": self.cfg.host, **self.checks,
                        **({"watchdog_hold_ran_ms": self._watchdog_ran_ms - self.t0_ms}
                           if self._watchdog_ran_ms is not None else {})},
        }

    # ------------------------------------------------------------------ ending
    def release(self, gain_controller, seconds: float) -> None:
        """Hold the last valid target and slew the gains to the low profile, then hold the box
        there until the person lets go (``robot.end_hold_s``, ``letgo_*``), then end the
        motion; a second stop signal or a motion already ended cuts it short."""
        ticks = max(1, int(math.ceil(seconds * self.control_hz)))
        hold_ticks = int(math.ceil(self.cfg.end_hold_s * self.control_hz))
        letgo_ticks = max(1, int(math.ceil(self.cfg.letgo_s * self.control_hz)))
        if self.motion is not None:
            print(f"pact.deploy: trial ended ({self.cause or 'duration'}) after {self.step} "
                  f"steps; releasing to the low profile over {seconds} s", file=sys.stderr,
                  flush=True)
        quiet = 0
        try:
            for i in range(ticks + hold_ticks):
                if self.motion is None or not self.robot.is_in_control:
                    break
                gain_controller.fault()
                k, d = gain_controller.tick()
                if self.apply_tick(self._commanded, k, d):
                    break
                if i >= ticks:  # at the low profile: has the person let go?
                    tau = np.asarray(self._state().tau_ext_hat_filtered, dtype=float) - self.bias
                    quiet = quiet + 1 if np.max(np.abs(tau)) < self.cfg.letgo_torque_nm else 0
                    if quiet >= letgo_ticks:
                        break
            self.checks["end_hold"] = {"let_go": quiet >= letgo_ticks,
                                       "ticks_after_release": max(0, i + 1 - ticks)
                                       if self.motion is not None else 0}
        finally:
            self.close()

    def close(self) -> None:
        """End the motion: franky's TorqueStopMotion (a damping-only ramp) after a release,
        ``robot.stop()`` at once after a second stop signal."""
        motion, self.motion = self.motion, None
        if motion is None or not self.robot.is_in_control:
            return
        try:
            if self.stop_now():
                self.robot.stop()
                self.robot.join_motion(1.0)
                return
            self.robot.move(self.franky.TorqueStopMotion(), asynchronous=True)
            if not self.robot.join_motion(2.0):  # still settling: end it now
                self.robot.stop()
                self.robot.join_motion(1.0)
        except self.franky.Exception as err:
            self._end("robot_error", f"{type(err).__name__}: {err}")
