# @package _global_
# Ablation: the same CVAE policy (no retraining), stiffness fixed at the medium profile.
defaults:
  - override /model: cvae
  - override /controller: fixed_medium
exp_name: ablation
