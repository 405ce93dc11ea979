#!/usr/bin/env bash
# Set-up plus the main job: the whole pipeline on the embedded default preset.
# Extra arguments are Hydra overrides, e.g. jobs/quickstart.sh preset=smoke
set -euo pipefail
cd "$(dirname "$0")/.."
bash jobs/setup.sh
export WANDB_MODE="${WANDB_MODE:-offline}" MPLBACKEND=Agg
.venv/bin/python -m pact.pipeline preset=small "$@"
