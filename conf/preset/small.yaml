# @package _global_
# The embedded default: shows the real effect on 2 CPU cores in at most 45 minutes.
# Same task, rates, chunk length (k+1 = 100), M = 10 and controller as the paper; smaller images,
# a smaller network, fewer demonstrations and fewer evaluation trials. Sizes only: the training
# choices are the recipe's (this preset's numbers were measured with recipe=measured, which it
# selects; recipe=paper gives the paper's choices at this size).
defaults:
  - override /recipe: measured

preset_name: small
preset_recipe: measured
data:
  name: small
  trials_per_condition: 6       # 48 demonstrations, every condition in train and val
  num_workers: 2
  cache_in_ram: true
sim:
  camera: {width: 128, height: 96, renderer: tiny}
model:
  image_size: 64
  vit: {patch_size: 8, width: 128, depth: 3, heads: 4, mlp_ratio: 2.0}
  d_model: 128
  n_heads: 4
  n_encoder_layers: 2
  n_decoder_layers: 3
  dim_feedforward: 512
  dropout: 0.1
trainer:
  max_steps: 1500
  batch_size: 32
  warmup_steps: 100
  kl_warmup_steps: 300
  val_check_interval: 500
  limit_val_batches: 8
  checkpoint_every_n_steps: 250
  num_workers: 0
eval:
  trials_per_direction: 5
  num_workers: 2
calibrate:
  num_episodes: 8
report:
  latent_stride: 4
