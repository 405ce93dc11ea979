# Proposed: stiffness blended between the low and high profiles by the spread of M sampled chunks.
# sigma_min / sigma_max are the paper's values; eval replaces them by the policy's calibration.json.
defaults:
  - profile@low: low
  - profile@high: high
  - loop@_here_: default
  - _self_

name: adaptive
kind: adaptive
sigma_min: 0.061
sigma_max: 0.216
gamma: 0.1                 # EMA smoothing factor in (0, 1]
dalpha_max: 0.005          # slew limit of alpha per 500 Hz tick
alpha0: 1.0                # start stiff
w_start: 0.1               # offset weight at kappa = 0
w_end: 0.9                 # offset weight at kappa = k
eps: 1.0e-8                # inside the square root of the sample variance
