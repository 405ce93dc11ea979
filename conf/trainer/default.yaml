# Optimisation (paper / FACTR): AdamW lr 3e-4, weight decay 0.05, cosine schedule with 250
# warm-up steps (clipped to max_steps // 10 for short runs), batch 128, 20k steps at paper size.
max_steps: 20000
batch_size: 128
lr: 3.0e-4
weight_decay: 0.05
warmup_steps: 250
scheduler: cosine          # cosine | constant
kl_warmup_steps: 1000      # CVAE KL weight ramps 0 -> beta (clipped to max_steps // 5); 0 = off
precision: 32-true         # 32-true on CPU; bf16-mixed on a recent GPU
accelerator: auto          # GPU where present, else CPU
devices: auto
strategy: auto             # Lightning picks DDP across several GPUs / nodes
num_nodes: 1
val_check_interval: 1000   # optimiser steps between validations
limit_val_batches: null    # validation batches per check (null: the whole validation split)
log_every_n_steps: 10
gradient_clip_val: null
num_workers: 2
checkpoint_every_n_steps: 2000
plot_samples: true         # sampled-chunk figure at each validation (wandb and run_dir/plots)
progress_bar: true
deterministic: false
