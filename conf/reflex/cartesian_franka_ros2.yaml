# @package _global_
# Harness v4's Cartesian sensitivity (issue 41): franka_ros2's upper Cartesian thresholds for
# controllers in contact (sim/sensor_config.py: FRANKA_ROS2_CARTESIAN_THRESHOLDS, v3's set) beside
# v4's joint set, in the harness and on the robot bridge. `+reflex=cartesian_franka_ros2`.
sim:
  robot:
    cartesian_reflex_thresholds: [40.0, 40.0, 40.0, 35.0, 35.0, 35.0]
robot:
  force_thresholds: [40.0, 40.0, 40.0, 35.0, 35.0, 35.0]
