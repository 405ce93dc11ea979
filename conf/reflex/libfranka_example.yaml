# @package _global_
# The reflex sensitivity set (issue 29): libfranka's example collision behaviour
# (examples_common.cpp setDefaultBehavior), joint and Cartesian from the same call; values for a
# robot in free motion, tighter than harness v3's franka_ros2 set. `+reflex=libfranka_example`.
sim:
  robot:
    reflex_thresholds: [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0]
    cartesian_reflex_thresholds: [20.0, 20.0, 20.0, 25.0, 25.0, 25.0]
