# @package _global_
# The CVAE policy at Table I's high profile throughout (issue 17): the other end of the blend.
defaults:
  - override /model: cvae
  - override /controller: fixed_high
exp_name: fixed_high
