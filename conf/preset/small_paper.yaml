# @package _global_
# The small preset with the paper's settings: FACTR's blur curriculum (start scale 7, held 2/3 of
# training, then a linear decay), no joint-position or torque-change token, the EMA factor
# gamma = 0.1, demonstrations only (no DAgger round). The same
# demonstrations (data.name stays small) and sizes; its runs and report sit under
# runs/small_paper/. Issue 15 measured each setting against the small preset's fix (README,
# "Diagnosing the closed-loop gap").
defaults:
  - small
  - _self_

preset_name: small_paper
model:
  curriculum: {schedule: linear}
  joint_position_token: false
  torque_change_token: false
controller:
  gamma: 0.1
pipeline:
  dagger_rounds: 0
  first_steps: null  # no round follows: its one training is the evaluated policy (1500 steps)
