# @package _global_
# The paper's protocol: 120 demonstrations (4 directions x low/high x 15), 640x480 camera resized
# to 224x224, ViT-B/16, d_model 512, 4 encoder / 6 decoder layers, FFN 3200, batch 128, 20k steps,
# 15 evaluation trials per direction. Training is a GPU job.
preset_name: paper
data:
  name: paper
  trials_per_condition: 15
sim:
  camera: {width: 640, height: 480}
model:
  image_size: 224
  vit: {patch_size: 16, width: 768, depth: 12, heads: 12, mlp_ratio: 4.0}
  d_model: 512
  n_heads: 8
  n_encoder_layers: 4
  n_decoder_layers: 6
  dim_feedforward: 3200
trainer:
  max_steps: 20000
  batch_size: 128
eval:
  trials_per_direction: 15
calibrate:
  num_episodes: 10
