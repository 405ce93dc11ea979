# @package _global_
# Proposed: the CVAE policy with adaptive stiffness from the spread of M sampled chunks.
defaults:
  - override /model: cvae
  - override /controller: adaptive
exp_name: proposed
