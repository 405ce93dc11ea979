"""``FrankyRobot``: a real FR3 (or franky-sim) as a robot of ``pact.control.loop``.

The loop calls, per 30 Hz step, ``apply_tick(q_d, K, D)`` 16 or 17 times and then ``end_step``;
here every tick publishes the joint reference and the blended gains to franky's
``JointImpedanceTrackingMotion`` (tau = K (q_d - q) - D dq + Coriolis, torque mode, 1 kHz in
libfranka's thread) and then waits until the robot's clock has advanced one 2 ms tick. So the
robot's own 1 kHz clock paces the loop, as the physics step does in the harness; when the loop
falls behind (an inference ran long) the next ticks run without waiting until it has caught up,
while the robot keeps tracking the last reference.

What it guards (each with a message naming the value at fault):
- the start: the arm must be within ``robot.start_tolerance_rad`` of the policy's start pose, and
  tau_ext's bias at rest (averaged, then subtracted from every reading) within ``max_bias_nm``;
- every tick: q_d finite and inside the joint limits, K and D finite and >= 0 (a violation is a
  bug upstream: the motion is stopped and the error raised);
- the reflex: ``set_collision_behavior`` with the configured thresholds; a reflex or any control
  exception ends the motion, and the episode ends with ``failure_reason="robot_stopped"``;
- the clock: if the robot's time does not advance within ``clock_timeout_s`` the episode ends.

``dry_run``: no motion is ever started; the state, camera, policy and gains all run and are
recorded, and ``apply_tick`` only paces.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from pact.common.errors import PactError
from pact.robot import connect
from pact.robot.config import RobotBridgeConfig


class RobotClockStalled(RuntimeError):
    """The robot's state stopped arriving."""


class FrankyRobot:
    """See the module docstring. ``stop_requested()`` -> True ends the episode (a stop key)."""

    def __init__(self, cfg: RobotBridgeConfig, camera, start_q: np.ndarray,
                 joint_lower: np.ndarray, joint_upper: np.ndarray,
                 initial_gains: tuple[np.ndarray, np.ndarray], control_hz: float = 500.0,
                 obs_hz: float = 30.0, stop_requested: Callable[[], bool] = lambda: False
                 ) -> None:
        self.franky, self.cfg, self.camera = connect.franky, cfg, camera
        self.control_hz, self.obs_hz = float(control_hz), float(obs_hz)
        self.start_q = np.asarray(start_q, dtype=float)
        self.joint_lower = np.asarray(joint_lower, dtype=float)
        self.joint_upper = np.asarray(joint_upper, dtype=float)
        self.initial_gains = tuple(np.asarray(g, dtype=float) for g in initial_gains)
        self.stop_requested = stop_requested
        self.tick_ms = 1000.0 / self.control_hz
        try:
            self.robot = connect.connect(cfg.host, cfg.realtime)
        except connect.ConnectError as err:
            raise PactError(str(err)) from None
        franky = self.franky
        try:
            self.robot.recover_from_errors()
            self.robot.set_collision_behavior(list(cfg.torque_thresholds),
                                              list(cfg.force_thresholds))
        except franky.Exception as err:
            raise PactError(f"robot.host={cfg.host}: {type(err).__name__}: {err}") from None
        self.motion = None
        self.timing: dict[str, list[float]] = {"step_robot_ms": [], "tick_late_ms": []}
        self.gains_readback: list[np.ndarray] = []

    # ------------------------------------------------------------------ the robot's state
    def _state(self):
        return self.robot.state

    def _time_ms(self, state=None) -> float:
        return float((state or self._state()).time.to_msec())

    def _observe(self) -> tuple[dict, dict]:
        state = self._state()
        tau = np.asarray(state.tau_ext_hat_filtered, dtype=float) - self.bias
        obs = {"external_torque": tau.astype(np.float32),
               "joint_position": np.asarray(state.q, dtype=np.float32),
               "joint_velocity": np.asarray(state.dq, dtype=np.float32),
               "image": self.camera.read()}
        now = self._time_ms(state)
        self.timing["step_robot_ms"].append(now)
        self.peak_tau = np.maximum(self.peak_tau, np.abs(tau))
        info = {"time": (now - self.t0_ms) / 1000.0, "step": self.step, "phase": -1,
                "robot_time_ms": now}
        return obs, info

    def _measure_bias(self) -> np.ndarray:
        readings, start = [], self._time_ms()
        while self._time_ms() - start < 1000.0 * self.cfg.bias_window_s:
            readings.append(np.asarray(self._state().tau_ext_hat_filtered, dtype=float))
            time.sleep(0.001)
        return np.mean(readings, axis=0)

    # ------------------------------------------------------------------ the Robot protocol
    def reset(self, *, seed: int, options: dict[str, Any]) -> tuple[dict, dict]:
        q = np.asarray(self._state().q, dtype=float)
        offset = np.abs(q - self.start_q)
        if np.max(offset) > self.cfg.start_tolerance_rad:
            j = int(np.argmax(offset))
            raise PactError(
                f"refusing to start: joint {j + 1} is at {q[j]:+.3f} rad, {offset[j]:.3f} rad "
                f"from the policy's start pose {self.start_q[j]:+.3f} (robot.start_tolerance_rad"
                f"={self.cfg.start_tolerance_rad}); move the arm to sim.robot.home_q first")
        self.bias = self._measure_bias()
        if np.max(np.abs(self.bias)) > self.cfg.max_bias_nm:
            j = int(np.argmax(np.abs(self.bias)))
            raise PactError(f"refusing to start: tau_ext bias on joint {j + 1} is "
                            f"{self.bias[j]:+.1f} N m at rest (robot.max_bias_nm="
                            f"{self.cfg.max_bias_nm}); check the payload and that nobody "
                            "touches the arm")
        self._commanded = np.clip(q, self.joint_lower, self.joint_upper)
        self.step, self.tick, self.stopped_reason = 0, 0, None
        self.peak_tau = np.zeros(7)
        if not self.cfg.dry_run:
            k, d = self.initial_gains
            self.motion = self.franky.JointImpedanceTrackingMotion(
                stiffness=k, damping=d, lower_joint_limits=self.joint_lower,
                upper_joint_limits=self.joint_upper,
                gains_time_constant=self.cfg.gains_time_constant_s)
            self.motion.set_reference(self.franky.JointReference(self._commanded))
            self.robot.move(self.motion, asynchronous=True)
        self.t0_ms = self._time_ms()
        return self._observe()

    @property
    def commanded_position(self) -> np.ndarray:
        return self._commanded.copy()

    def apply_tick(self, q_desired: np.ndarray, K: np.ndarray, D: np.ndarray) -> bool:  # noqa: N803
        q_d, k, d = (np.asarray(v, dtype=float) for v in (q_desired, K, D))
        bad = (not np.all(np.isfinite(q_d)) or np.any(q_d < self.joint_lower)
               or np.any(q_d > self.joint_upper) or not np.all(np.isfinite(k))
               or not np.all(np.isfinite(d)) or np.any(k < 0) or np.any(d < 0))
        if bad:
            self.close()
            raise ValueError(f"tick {self.tick}: refusing command q_d={q_d}, K={k}, D={d} "
                             "(non-finite, negative or outside the joint limits)")
        if self.motion is not None:
            try:
                self.motion.set_reference(self.franky.JointReference(q_d))
                self.motion.set_gains(self.franky.JointImpedanceGains(k, d))
            except self.franky.Exception as err:
                self.stopped_reason = f"{type(err).__name__}: {err}"
                return True
        self._commanded = q_d
        self.tick += 1
        late = self._wait_for_tick(self.t0_ms + self.tick * self.tick_ms)
        self.timing["tick_late_ms"].append(late)
        if self.motion is not None and not self.robot.is_in_control:
            self.stopped_reason = self._motion_error() or "motion ended"
            return True
        return False

    def _wait_for_tick(self, due_ms: float) -> float:
        """Sleep until the robot's clock reaches due_ms; returns how late (ms) the tick is."""
        now, last_change, last = self._time_ms(), time.monotonic(), None
        while now < due_ms:
            time.sleep(0.0002)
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
        gains = self.read_gains()
        if gains is not None:
            self.gains_readback.append(gains)
        self.step += 1
        obs, info = self._observe()
        terminated = self.stopped_reason is not None
        truncated = (self.step >= round(self.cfg.duration_s * self.obs_hz)
                     or bool(self.stop_requested()))
        return obs, terminated, truncated, info

    def outcome(self) -> dict[str, Any]:
        return {
            "success": None,  # no judge on a robot: the lab scores the trial
            "failure_reason": "robot_stopped" if self.stopped_reason else None,
            "peak_abs_external_torque": self.peak_tau.tolist(),
            "duration_s": (self._time_ms() - self.t0_ms) / 1000.0,
            "steps": int(self.step),
            "details": {"robot_stopped": self.stopped_reason, "dry_run": self.cfg.dry_run,
                        "tau_ext_bias": self.bias.tolist(), "host": self.cfg.host},
        }

    # ------------------------------------------------------------------ ending
    def release(self, gain_controller, seconds: float) -> None:
        """Hold the last target and slew the gains to the low profile (a stop, a fault)."""
        ticks = max(1, int(math.ceil(seconds * self.control_hz)))
        for _ in range(ticks):
            gain_controller.fault()
            k, d = gain_controller.tick()
            if self.apply_tick(self._commanded, k, d):
                return

    def close(self) -> None:
        """End the motion cleanly (franky's TorqueStopMotion ramps to a damping-only law)."""
        motion, self.motion = self.motion, None
        if motion is None or not self.robot.is_in_control:
            return
        try:
            self.robot.move(self.franky.TorqueStopMotion(), asynchronous=True)
            if not self.robot.join_motion(2.0):  # still settling: end it now
                self.robot.stop()
                self.robot.join_motion(1.0)
        except self.franky.Exception as err:
            self.stopped_reason = self.stopped_reason or f"{type(err).__name__}: {err}"
