# @package _global_
# Ensemble disagreement (issue 17): N deterministic FACTR policies trained with seeds seed..seed+N-1
# (member 0 is the FACTR policy itself). Member 0's chunk drives the robot; the spread of the N
# members' chunks takes the place of the CVAE's M samples in the same sigma -> alpha pipeline
# (Bessel, weights, EMA, calibrated min-max, slew limit). Train: python -m pact.train
# +exp=ensemble; calibrate and evaluate as Proposed.
defaults:
  - override /model: deterministic
  - override /controller: adaptive
ensemble:
  enabled: true
controller:
  num_samples: ${ensemble.members}
exp_name: ensemble
calibrate:
  mode: closed_loop  # the same procedure and seeds as proposed_closed_loop
