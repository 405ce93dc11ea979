# @package _global_
# The embedded default: shows the real effect on 2 CPU cores in at most 45 minutes.
preset_name: small
data:
  name: small
  trials_per_condition: 6
eval:
  trials_per_direction: 5
calibrate:
  num_episodes: 8
