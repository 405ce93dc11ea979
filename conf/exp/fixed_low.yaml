# @package _global_
# The CVAE policy at Table I's low profile throughout (issue 17): one end of the blend.
defaults:
  - override /model: cvae
  - override /controller: fixed_low
exp_name: fixed_low
