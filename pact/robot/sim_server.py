"""franky-sim as a stand-in FR3: ``python -m pact.robot.sim_server [--host 127.0.0.1] [--q0 ...]``.

franky-sim (1.0) serves a MuJoCo FR3 over the libfranka network protocol, so ``pact.deploy`` runs
against it exactly as against a robot (rehearsals, the end-to-end tests). Two compatibility fixes
for franky-sim 1.0 with franky-control 2.0's libfranka 0.21.2, applied here and nowhere else:

1. In torque control the server reports motion generator mode ``kIdle``; libfranka's
   ``startMotion`` waits for ``kNone`` (the torque-only mode it requested), so a torque motion
   such as ``JointImpedanceTrackingMotion`` never starts (the client blocks in
   ``receiveRobotState`` for ever). Reported here as ``kNone``.
2. In torque control its state packer asks ``InnerRobotState.dq_d``, which does not exist
   (AttributeError, the server dies). A zero desired velocity is given.

The arm starts at ``--q0`` (default: the harness's home pose, where the policy starts). Prints
``ready <host>`` once it accepts connections; runs until killed. franky-sim enforces no reflex
or limit (its README), so the bridge's own checks are what the tests exercise.
"""

from __future__ import annotations

import argparse
import logging

HOME_Q = (0.0, -0.625, 0.0, -2.35, 0.0, 3.296, 0.0)  # sim.sensor_config.RobotConfig.home_q


def _patch_franky_sim() -> None:
    import franky_sim.base_simulator as base
    import franky_sim.franka_robot_protocol as protocol
    import franky_sim.franka_robot_server as server

    base.InnerRobotState.dq_d = (0.0,) * 7  # fix 2
    original = server.FrankaRobotServer.robot_state.fget

    def robot_state(self):
        state = original(self)
        if state.controller_mode == protocol.StateControllerMode.kExternalController:  # fix 1
            state = state.replace(motion_generator_mode=protocol.StateMotionGeneratorMode.kNone)
        return state

    server.FrankaRobotServer.robot_state = property(robot_state)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1", help="loopback address to bind")
    parser.add_argument("--q0", default=",".join(str(v) for v in HOME_Q),
                        help="initial joint positions, 7 comma-separated rad")
    args = parser.parse_args(argv)
    q0 = [float(v) for v in args.q0.split(",")]
    if len(q0) != 7:
        parser.error(f"--q0={args.q0!r}: expected 7 comma-separated numbers")
    logging.basicConfig(level=logging.WARNING)
    _patch_franky_sim()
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
