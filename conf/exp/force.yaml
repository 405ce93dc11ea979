# @package _global_
# Force-threshold heuristic (issue 17): the CVAE policy's sample 0 drives the robot (as in
# Proposed); alpha follows ||tau_ext|| through a hysteresis band instead of the spread of the M
# samples. Calibrate it as Proposed is calibrated: calibrate.mode=closed_loop on the same seeds.
defaults:
  - override /model: cvae
  - override /controller: force_threshold
exp_name: force
controller:
  num_samples: 1  # the heuristic needs no spread: one sample to execute, the cheapest signal
calibrate:
  mode: closed_loop  # the same procedure and seeds as proposed_closed_loop
