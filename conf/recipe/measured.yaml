# @package _global_
# The training choices measured to close the closed-loop gap at small size (each measured alone
# on paired trials: docs/architecture.md, "Deviations from the paper"; the tables:
# docs/results/closing_the_gap.md). The default of preset=small.
recipe_name: measured
model:
  curriculum: {schedule: none}
  joint_position_token: true
  torque_change_token: true
controller:
  gamma: 0.3
pipeline:
  dagger_rounds: 1
  dagger_steps: 500
  first_steps: 750
