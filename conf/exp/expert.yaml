# @package _global_
# The scripted demonstrator in the harness (no learned policy). Pick the gains with
# controller=fixed_low|fixed_medium|fixed_high, or policy=hold|wrong for the physical sanity checks.
defaults:
  - override /controller: fixed_high
exp_name: expert
policy: expert
