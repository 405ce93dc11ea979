# @package _global_
# The embedded default: shows the real effect on 2 CPU cores in at most 45 minutes.
# Same task, rates, chunk length (k+1 = 100), M = 10 and controller as the paper; smaller images,
# a smaller network, fewer demonstrations and fewer evaluation trials; and issue 15's measured
# fixes (below). preset=small_paper is this preset with the paper's settings.
preset_name: small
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
  # Issue 15 (docs/architecture.md, "Deviations from the paper"; 60 paired trials on harness v2):
  # no blur curriculum (Ablation 14 -> 34 of 60, 20 gained, 0 lost), and the measured q as a
  # third encoder token (Proposed 33 -> 49, 21 gained, 5 lost).
  curriculum: {schedule: none}
  joint_position_token: true
  # The high-passed tau_ext as a fourth token (cause 2): over two training seeds Proposed
  # 51 -> 55 and 55 (6 / 2 discordant each, p = 0.29), phase oracle 50 -> 52 and 54.
  torque_change_token: true
trainer:
  max_steps: 1500
  batch_size: 32
  warmup_steps: 100
  kl_warmup_steps: 300
  val_check_interval: 500
  limit_val_batches: 8
  checkpoint_every_n_steps: 250
  num_workers: 0
controller:
  # Issue 15: with the paper's 0.1 the EMA carries the pause's spread (raw sigma_W ~1.1, 1.5x
  # sigma_max) through the whole transport, where the samples agree again (raw 0.09): transport
  # sigma_norm 0.93 even on the validation demonstrations. 0.3 is the smallest of 0.1 / 0.2 /
  # 0.3 / 0.5 whose validation transport median is <= 0.4 (0.29), chosen on the validation split
  # only; measured afterwards on the 60 paired eval trials: Proposed 49 -> 51, transport 0.94 ->
  # 0.26 (README).
  gamma: 0.3
pipeline:
  # One DAgger round (cause 5; pact.dagger): the first policy drives 48 rollouts the expert
  # labels, then fine-tunes on both stores for 500 steps (runs_dagger1/). Measured with the token:
  # phase oracle 52 -> 55 of 60, Proposed 55 -> 53; a 1500-step retrain instead: 56 and 54.
  # With the 750-step driver below (ddf1745): oracle 56, Proposed 57.
  dagger_rounds: 1
  dagger_steps: 500
  # The first policy only drives those rollouts, and the round fine-tunes it: 750 steps, not
  # trainer.max_steps' 1500, keep the quickstart within its 45 minutes (with 1500 it took
  # 56.6 min at edc659e; with 1000 the stages measured at a37a121 projected 45 min; README).
  # FACTR keeps 1500 from scratch on both stores, more updates than the CVAE's 750 + 500.
  first_steps: 750
eval:
  trials_per_direction: 5
  num_workers: 2
calibrate:
  num_episodes: 8
report:
  latent_stride: 4
