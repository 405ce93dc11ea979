# Sim v3 (harness v3, issue 29): sim v2's world and sensing with the paper's scoring and one
# coherent reflex set. Only what differs from v2 is here; each rule is explained in sim/task.py,
# each value's source beside its field in sim/config.py and sim/sensor_config.py. Fixed before any
# learned policy was evaluated on v3; not tuned to make any condition look good.
defaults:
  - v2
  - _self_

name: v3
# 30 s: only a backstop. The trial ends 3 s (task.hold_window_s) after the partner's plan ended;
# the slowest expert trial ends by about 17 s (onset <= 8.5 s, a 4 s plan that waits for the box,
# the hold), and a trial that meets 30 s is a timeout: the target was never reached.
episode_steps: 900
robot:
  # One documented set, joint and Cartesian from the same request: franka_ros2's default
  # collision behaviour for controllers in contact, its upper (reflex) thresholds
  # (sim/sensor_config.py: FRANKA_ROS2_JOINT_THRESHOLDS, FRANKA_ROS2_CARTESIAN_THRESHOLDS).
  # v2 mixed libfranka's example joint set with these Cartesian ones. `+reflex=libfranka_example`
  # gives the sensitivity row (the example's joint and Cartesian set, for free motion).
  reflex_thresholds: [35.0, 35.0, 32.0, 30.0, 29.0, 27.0, 24.0]
  cartesian_reflex_thresholds: [40.0, 40.0, 40.0, 35.0, 35.0, 35.0]
task:
  scoring: at_end                # success read where the box is when the trial ends
  unintended_motion: excursion   # no early stop; a clear excursion or the end judges it
  trial_end: plan_end_and_hold   # the plan's end + hold_window_s (3 s); episode_steps the backstop
