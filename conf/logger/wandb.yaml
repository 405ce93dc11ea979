# Weights & Biases, offline by default: runs never wait on the network. Training logs beside its
# run (<run dir>/wandb/offline-run-*: runs/<preset>/train_<kind>/, runs_dagger<r>/..., ensemble
# members' member_<i>/); the report and sweep reports under logger.dir
# (${paths.output_dir}/logs/report/wandb/..., logs/sweep_<name>/wandb/...). Sync every one later:
#   find outputs -type d -name 'offline-run-*' -prune -exec .venv/bin/wandb sync {} +
# Keys and defaults: pact.config.stages.LoggerConfig.
kind: wandb
