# Proposed: ViT/torque encoder, CVAE with an observation-conditioned prior, transformer decoder.
# Sizes are the paper's (FACTR's base architecture); presets shrink them for CPU runs.
name: cvae
kind: cvae                 # cvae | deterministic
image_size: 224
vit:                       # ViT-B/16; pretrained_path: a local timm / MAE / data4robotics file
  patch_size: 16
  width: 768
  depth: 12
  heads: 12
  mlp_ratio: 4.0
  pretrained_path: null
d_model: 512
n_heads: 8
n_encoder_layers: 4
n_decoder_layers: 6
dim_feedforward: 3200
dropout: 0.1
chunk_size: 100            # k + 1
action_dim: 7
torque_dim: 7
latent_dim: 16             # d_z
posterior_layers: 3        # q_phi: Transformer encoder
posterior_heads: 8
prior_layers: 3            # p_psi: MLP with GELU
beta: 1.0
# L1 summed over the chunk's steps, averaged over action dims and batch (the paper's note on its
# implementation); "mean" (also over steps) makes a nat of KL cost 100x more reconstruction and
# the posterior collapses onto the prior (docs: see pact/model/losses.py).
rec_reduction: sum_steps   # sum_steps | mean
curriculum:                # FACTR: latent blur, start scale 7, held 2/3 then decayed to 0
  operator: blur           # blur | downsample
  space: latent            # latent | pixel
  start_scale: 7.0
  schedule: linear         # linear | cos | exp | step | const | none
  hold_fraction: 0.667
