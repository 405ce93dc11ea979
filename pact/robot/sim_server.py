"""franky-sim as a stand-in FR3: ``python -m pact.robot.sim_server [--host 127.0.0.1] [--q0 ...]``.

franky-sim (>= 1.0.4, as locked) serves a MuJoCo FR3 over the libfranka network protocol, so
``pact.deploy`` runs against it exactly as against a robot (rehearsals, the end-to-end tests).
It runs unpatched: the two fixes this module once applied for franky-sim 1.0.0 (the motion
generator mode reported in torque control, a missing ``dq_d``) are in franky-sim itself since
1.0.1, and ``tests/robot/test_deploy_franky.py`` runs torque motions against the plain package.

The arm starts at ``--q0`` (default: the harness's home pose, where the policy starts). Prints
``ready <host>`` once it accepts connections; runs until killed. franky-sim simulates no reflex,
no error state and no limit (its README), so the bridge's own checks are what the tests
exercise, and two test hooks stand in for what only a real FR3 does:

- ``--served-urdf PATH``: the URDF answered to libfranka's GetRobotModel instead of the
  simulated arm's own (a wrong robot model, which ``pact.robot.connect.check_model`` refuses);
- ``--start-in-error``: the robot reports a joint reflex error (robot mode kReflex) until the
  client sends an automatic error recovery (which ``robot.recover`` gates).

``--fifo-priority N`` runs the simulated robot at a real-time priority (the bench does, where
permitted), so that on a loaded PC it stays near real time as a robot's own controller would.
"""

from __future__ import annotations

import argparse
import logging
import os
import subprocess
import sys
import time
from contextlib import contextmanager
from pathlib import Path

HOME_Q = (0.0, -0.625, 0.0, -2.35, 0.0, 3.296, 0.0)  # sim.sensor_config.RobotConfig.home_q
JOINT_REFLEX = 6  # libfranka's franka::Errors order: joint_reflex is the seventh flag
# franky-sim's tau_ext_hat_filtered (its measured joint torque) reads -8.9 / +22.5 N m on joints
# 2 / 4 at rest, over half the default reflex thresholds (18 N m on joint 4), so the bridge's
# bias guard refuses it; franky-sim simulates no reflex, so for it the thresholds set only that
# guard. Rehearsals pass this override (tests/robot, the bench's bridge section).
REHEARSAL_THRESHOLDS = "robot.torque_thresholds=[50,50,50,50,50,50,50]"
BUSY_PORT = "Could not find available hostname"  # franky-sim's words for its port in use


@contextmanager
def serving(*flags: str, timeout_s: float = 60.0, cwd: str | None = None):
    """``python -m pact.robot.sim_server <flags>`` started and ready (its Popen, stdout a text
    pipe), killed on exit. franky-sim's port is fixed: a server just killed may hold it for a
    moment, so a start refused for a busy port is retried until ``timeout_s``."""
    command = [sys.executable, "-u", "-m", "pact.robot.sim_server", *flags]
    deadline = time.monotonic() + timeout_s
    while True:
        server = subprocess.Popen(command, cwd=cwd, stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True)
        lines = []
        while time.monotonic() < deadline:
            lines.append(server.stdout.readline())
            if lines[-1].startswith("ready") or not lines[-1] and server.poll() is not None:
                break
        if lines and lines[-1].startswith("ready"):
            break
        server.kill()
        server.wait()
        if BUSY_PORT not in "".join(lines) or time.monotonic() > deadline:
            raise RuntimeError(f"franky-sim did not start: {''.join(lines)[-2000:]}")
        time.sleep(0.5)
    try:
        yield server
    finally:
        server.kill()
        server.wait()


def _serve_urdf(path: Path) -> None:
    import franky_sim.franka_robot_protocol as protocol

    protocol.FR3_URDF = path.read_text()


def _start_in_error() -> None:
    import franky_sim.franka_robot_protocol as protocol
    import franky_sim.franka_robot_server as server

    flags = [False] * 41
    flags[JOINT_REFLEX] = True
    error = {"active": True, "flags": tuple(flags)}
    state_of = server.FrankaRobotServer.robot_state.fget

    def robot_state(self):
        state = state_of(self)
        if error["active"]:
            state = state.replace(robot_mode=protocol.RobotMode.kReflex,
                                  current_errors=error["flags"], errors=error["flags"])
        return state

    handle = protocol.AutomaticErrorRecoveryCommand.handle

    def recover(self, robot_server):
        error["active"] = False
        print("franky-sim: error recovered by the client", flush=True)
        return handle(self, robot_server)

    server.FrankaRobotServer.robot_state = property(robot_state)
    protocol.AutomaticErrorRecoveryCommand.handle = recover


def _realtime(priority: int) -> None:
    """A real FR3's controller is a computer of its own; franky-sim shares the bridge's CPU and,
    on a loaded 2-core PC, slows to 0.4 of real time (measured beside two trainings), which
    would hide how late the bridge itself is. At a real-time priority it keeps ~0.9."""
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as err:
        print(f"franky-sim: SCHED_FIFO {priority} not permitted ({err}); running as is",
              flush=True)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1", help="loopback address to bind")
    parser.add_argument("--q0", default=",".join(str(v) for v in HOME_Q),
                        help="initial joint positions, 7 comma-separated rad")
    parser.add_argument("--served-urdf", type=Path, default=None,
                        help="test hook: the URDF served to libfranka's model loader")
    parser.add_argument("--start-in-error", action="store_true",
                        help="test hook: report a joint reflex error until recovered")
    parser.add_argument("--fifo-priority", type=int, default=0,
                        help="run the simulated robot at this SCHED_FIFO priority (0: as is)")
    args = parser.parse_args(argv)
    q0 = [float(v) for v in args.q0.split(",")]
    if len(q0) != 7:
        parser.error(f"--q0={args.q0!r}: expected 7 comma-separated numbers")
    logging.basicConfig(level=logging.WARNING)
    if args.fifo_priority:
        _realtime(args.fifo_priority)
    if args.served_urdf is not None:
        _serve_urdf(args.served_urdf)
    if args.start_in_error:
        _start_in_error()
    from franky_sim import SimulationServer
    from franky_sim.mujoco_simulator import MujocoSimulator

    with MujocoSimulator() as sim:
        robot = sim.add_robot(initial_q=q0)
        with SimulationServer(sim, hostname_candidates=[args.host]) as server:
            print(f"ready {robot.hostname}", flush=True)
            try:
                server.run_forever()
            except (ConnectionError, KeyboardInterrupt) as err:  # the client left
                print(f"franky-sim stopped: {type(err).__name__}: {err}", flush=True)


if __name__ == "__main__":
    main()
