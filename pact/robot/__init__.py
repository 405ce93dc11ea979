"""pact on a real Franka Research 3: the harness's episode runner and ``PolicyRuntime``, unchanged,
driving a robot over libfranka through franky-control (``pip install -e '.[robot]'``).

- ``franky_robot.FrankyRobot``: a robot of ``pact.control.loop`` (``reset``, ``apply_tick``,
  ``end_step``, ``outcome``) over franky's ``JointImpedanceTrackingMotion``: the 500 Hz joint
  reference and the blended K / D go to the robot every tick, paced by the robot's own clock.
- ``camera``: OpenCV capture (index or file), RealSense (pyrealsense2), a synthetic test pattern.
- ``policy_process``: the policy runs in its own process; the bridge sends requests over a pipe
  and polls for answers, so the 500 Hz reference never waits on it, and a dead, hung or late
  policy is an inference fault (the low profile), never a stuck robot.
- ``connect``: opening the robot, the model check against ``O_T_EE`` and the error gate.
- ``sim_server``: franky-sim (a MuJoCo FR3 speaking the libfranka protocol) for rehearsals and
  the end-to-end tests.
- ``pact.deploy``: the command.
"""
