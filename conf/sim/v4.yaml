# Sim v4 (harness v4, issue 41): sim v3's world and sensing with the paper's own stop, the paper's
# unintended-motion failure, a longer hold and its front camera. Only what differs from v3 is
# here; each rule is explained in sim/task.py, each value's source beside its field in
# sim/config.py and sim/sensor_config.py. Fixed before any learned policy was evaluated on v4;
# not tuned to make any condition look good.
defaults:
  - v3
  - _self_

name: v4
robot:
  # The paper: "The robot's built-in torque safety limits stopped a trial when excessive joint
  # torque was detected". One documented joint set: libfranka's examples (examples_common.cpp
  # setDefaultBehavior) and franka_ros's franka_control default collision_config, 20, 20, 18, 18,
  # 16, 14, 12 N m (sim/sensor_config.py: LIBFRANKA_EXAMPLE_COLLISION_THRESHOLDS); franky, the
  # bridge's library, sets 20 N m on every joint when it connects. At the lifted pose a pad force
  # trips it at about 58 N along the robot-partner axis and 30 N sideways (sim/config.py). The
  # robot bridge takes the same list (conf/harness/v4.yaml: robot.torque_thresholds).
  reflex_thresholds: [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0]
  # The Cartesian reflex off: the paper's stops were joint torque, and v3's franka_ros2 40 N
  # Cartesian set tripped first in every one of its 31 claim trips. `+reflex=cartesian_franka_ros2`
  # puts it back as a sensitivity setting.
  cartesian_reflex_thresholds: null
  # the robot bridge's command guard on every tick (pact/control/command_guard.py, issue 43)
  command_guard: true
camera:
  # The paper (Fig. 3a): "A human collaborator and the robot arm face each other across a desk
  # ... An RGB camera is positioned at the front (bottom of the view) to capture the workspace."
  # So beside the desk, off the robot-partner axis, looking across it at robot, box and partner,
  # from above the desk (so left / right moves the box up / down the image, not only in scale).
  eye: [0.40, -1.15, 1.25]
  target: [0.40, 0.0, 0.55]
  # degrees, vertical: the D435's RGB sensor is 69 x 42 degrees (H x V) at 16:9; its 640 x 480
  # stream (the paper's) crops the sides to 4:3 and keeps the 42 degrees vertical
  fov_deg: 42.0
task:
  # After the box first reached the target, more than 3 cm back along the line or sideways off
  # it is `unintended_motion` (sim/task.py; the paper's "backward motion after rightward
  # transport"); read also at 5 and 10 cm from the same trials.
  unintended_motion: after_reach
  # s after the partner's plan: the paper's 14 s recordings began the lead at 6.5-8.5 s and the
  # lead lasted 2-4 s, so its recordings kept 1.5 to 5.5 s after the transport. v4 takes the
  # longest, 5.5 s, so a slow return or a late conflict is inside the trial (v3: 3 s).
  hold_window_s: 5.5
# 30 s backstop as v3: the slowest expert trial now ends by about 19.5 s (onset <= 8.5 s, a 4 s
# plan that waits for the box, 5.5 s of hold) and a trial that meets 30 s never reached.
episode_steps: 900
