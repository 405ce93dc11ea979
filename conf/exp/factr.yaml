# @package _global_
# FACTR baseline: a separately trained deterministic policy, stiffness fixed at medium.
defaults:
  - override /model: deterministic
  - override /controller: fixed_medium
exp_name: factr
