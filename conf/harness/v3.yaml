# @package _global_
# Harness v3 (issue 29): the experiment as the paper ran it. Sim v3 (conf/sim/v3.yaml: success
# read at the trial's end, no early stop for a few cm of unintended motion, the trial ending a
# hold window after the partner's plan, one coherent franka_ros2 reflex set) and partner v3
# (conf/human/v3.yaml: holds the box at its target, a grip with a human latency, patience from the
# human side). v2's sensing and loop settings unchanged. Every rule and value has its source beside
# its field; fixed before any learned policy was evaluated on it. `harness=v2`, `harness=v1` give
# the earlier harnesses back.
defaults:
  - v2
  - override /sim: v3
  - override /human: v3

harness_name: v3
