# @package _global_
# Plumbing only: the whole pipeline in under 5 minutes on 2 CPU cores. Numbers mean nothing.
preset_name: smoke
data:
  name: smoke
  trials_per_condition: 2
eval:
  trials_per_direction: 1
calibrate:
  num_episodes: 4
