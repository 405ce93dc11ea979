"""The robot side's own fail-safe (issue 43), a part of ``FrankyRobot``.

franky 2.0 evaluates a motion's reactions in its C++ control thread, without Python; a reaction's
condition can read only FORCE_X/Y/Z, REL_TIME and ABS_TIME, and it swaps in a motion of the same
control type. franky's tracking motion itself has no reference timeout. So every motion the bridge
starts carries ``REL_TIME > robot.watchdog_s`` -> a constant-target joint impedance hold at the
low profile, and the bridge re-arms it by starting a fresh tracking motion at the same gains and
reference once every 30 Hz step (franky-sim: about 0.06 ms a start). If the Python side stops
refreshing, the hold takes over by itself; when the bridge wakes from a gap near the bound it
ends the trial (``watchdog``) and never re-arms in that trial.
"""

from __future__ import annotations

import time


class RobotSideWatchdog:
    """Mixed into ``FrankyRobot``: uses its franky handles, config, gains and clock."""

    def _arm(self, now_ms: float) -> None:
        """Start a fresh tracking motion at the current gains and reference, carrying the
        watchdog's reaction (``robot.watchdog_s``): a hold at the low profile that franky's
        control thread swaps in by itself once this motion has run that long."""
        k, d = self._gains
        motion = self.franky.JointImpedanceTrackingMotion(
            stiffness=k, damping=d, lower_joint_limits=self.joint_lower,
            upper_joint_limits=self.joint_upper,
            gains_time_constant=self.cfg.gains_time_constant_s)
        motion.set_reference(self.franky.JointReference(self._commanded))
        if self.cfg.watchdog_s > 0:
            low_k, low_d = self.low_gains
            hold = self.franky.JointImpedanceMotion(
                self._commanded, stiffness=low_k, damping=low_d,
                lower_joint_limits=self.joint_lower, upper_joint_limits=self.joint_upper)
            if self.cfg.rehearsal_watchdog_probe:
                def probe(state, *_):
                    if self._watchdog_ran_ms is None:
                        self._watchdog_ran_ms = float(state.time.to_msec())
                hold.register_callback(probe)
            motion.add_reaction(self.franky.TorqueReaction(
                self.franky.Measure.REL_TIME > float(self.cfg.watchdog_s), hold))
        self.robot.move(motion, asynchronous=True)  # takes over from the last one seamlessly
        self.motion, self._armed_ms = motion, now_ms

    def _watchdog(self, now_ms: float) -> bool:
        """Re-arm once a step; True (the trial ends) if the Python side was away so long that
        the robot side has dropped, or may have dropped, to its hold: nothing but a new trial
        clears that."""
        if self.motion is None or self.cfg.watchdog_s <= 0 or self.cause == "watchdog":
            return False  # latched: once it may have fired, nothing re-arms it in this trial
        gap_ms = now_ms - self._armed_ms
        # 2 ticks of margin: at the bound the C++ side may already have fired; never re-arm then
        if gap_ms > 1000.0 * self.cfg.watchdog_s - 2 * self.tick_ms:
            self.checks["watchdog"] = {"gap_ms": gap_ms, "bound_ms": 1000.0 * self.cfg.watchdog_s}
            self._end("watchdog", f"the bridge did not refresh the robot for {gap_ms:.0f} ms "
                                  f"(robot.watchdog_s={self.cfg.watchdog_s}): the robot side "
                                  "held at the low profile")
            return True
        if gap_ms >= 1000.0 / self.obs_hz - 0.5 * self.tick_ms:  # once a 30 Hz step
            self._arm(now_ms)
        return False

    def _rehearsal_stall(self, now_ms: float) -> bool:
        """True when it stalled now (robot.rehearsal_stall_*: once a trial)."""
        at = self.cfg.rehearsal_stall_at_s
        if at > 0 and not self._stalled and now_ms - self.t0_ms >= 1000.0 * at:
            self._stalled = True
            time.sleep(self.cfg.rehearsal_stall_s)  # the Python side stops refreshing
            return True
        return False
