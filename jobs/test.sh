#!/usr/bin/env bash
# Set-up plus the whole test suite (CPU only). Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash jobs/setup.sh
export WANDB_MODE=offline MPLBACKEND=Agg
.venv/bin/python -m pytest -q "$@"
