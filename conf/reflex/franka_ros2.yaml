# @package _global_
# Harness v3's reflex set, by name (conf/sim/v3.yaml sets it already): franka_ros2's default
# collision behaviour, upper thresholds, joint and Cartesian from the same request.
sim:
  robot:
    reflex_thresholds: [35.0, 35.0, 32.0, 30.0, 29.0, 27.0, 24.0]
    cartesian_reflex_thresholds: [40.0, 40.0, 40.0, 35.0, 35.0, 35.0]
