# Fixed gains at Table I's low profile. sigma_min/max only scale the logged sigma_norm; on a
# fault the gains slew to the fail-safe (low) profile and come back by the same slew limiter.
defaults:
  - profile@gains: low
  - profile@fail_safe: low
  - loop@_here_: default
  - _self_

name: fixed_low
kind: fixed
sigma_min: 0.061
sigma_max: 0.216
gamma: 0.1
dalpha_max: 0.005
w_start: 0.1
w_end: 0.9
eps: 1.0e-8
