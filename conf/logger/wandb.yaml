# Weights & Biases, offline by default: runs land under ${dir} and never wait on the network.
# Sync a dashboard later with `wandb sync <dir>/wandb/offline-run-*`. Keys and defaults:
# pact.config.stages.LoggerConfig.
kind: wandb
