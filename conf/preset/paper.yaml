# @package _global_
# The paper's protocol: 120 demonstrations (4 directions x low/high x 15), 224x224 images,
# d_model 512, 4 encoder / 6 decoder layers, FFN 3200, batch 128, 20k steps,
# 15 evaluation trials per direction. Training is a GPU job.
preset_name: paper
data:
  name: paper
  trials_per_condition: 15
eval:
  trials_per_direction: 15
calibrate:
  num_episodes: 10
