# Weights & Biases, offline by default: runs land under ${dir} and never wait on the network.
# Sync a dashboard later with `wandb sync <dir>/wandb/offline-run-*`.
kind: wandb
project: pact
mode: offline
dir: ${paths.output_dir}/logs
tags: []
