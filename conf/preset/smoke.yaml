# @package _global_
# Plumbing only: the whole pipeline in under 5 minutes on 2 CPU cores. Numbers mean nothing.
preset_name: smoke
data:
  name: smoke
  trials_per_condition: 2       # 1 train + 1 val per (stiffness, direction): 16 episodes
  num_workers: 2
  cache_in_ram: true
sim:
  camera: {width: 64, height: 48, renderer: tiny}
model:
  image_size: 32
  vit: {patch_size: 8, width: 32, depth: 1, heads: 2, mlp_ratio: 2.0}
  d_model: 32
  n_heads: 2
  n_encoder_layers: 1
  n_decoder_layers: 1
  dim_feedforward: 64
  dropout: 0.0
trainer:
  max_steps: 20
  batch_size: 8
  warmup_steps: 2
  kl_warmup_steps: 0
  val_check_interval: 20
  limit_val_batches: 2
  checkpoint_every_n_steps: 10
  num_workers: 0
  progress_bar: false
eval:
  trials_per_direction: 1
  num_workers: 2
calibrate:
  num_episodes: 4
  # A 20-step model's signal barely varies, so the paper's 40 % margin would put sigma_max
  # below sigma_min; plumbing keeps the raw mean of minima / maxima.
  min_margin: 0.0
  max_margin: 0.0
report:
  latent_stride: 20
  video_stride: 4
