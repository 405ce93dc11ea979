# @package _global_
# Harness v3's camera view as an option on v4 (issue 41): front-right, a three-quarter view of
# the bench from (1.15, -0.80, 1.05), 50 degrees vertical (sim/sensor_config.py's defaults).
# `+camera=three_quarter`; v4's own view is the paper's front camera (conf/sim/v4.yaml).
sim:
  camera:
    eye: [1.15, -0.80, 1.05]
    target: [0.50, 0.05, 0.60]
    fov_deg: 50.0
