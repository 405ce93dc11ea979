#!/usr/bin/env bash
# Set-up, ruff, then the whole test suite (CPU only). Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash jobs/setup.sh
# The lint rules are pyproject.toml's [tool.ruff]; a finding fails the job before any test runs.
.venv/bin/ruff check .
# PACT_REQUIRE_ROBOT=1: the robot bridge's end-to-end tests fail (not skip) without franky.
export WANDB_MODE=offline MPLBACKEND=Agg PACT_REQUIRE_ROBOT=1
# A one-node SLURM for the launcher's test (tests/pipeline/test_slurm.py) where Debian's slurm-wlm
# is installed (jobs/slurm_local.sh); without it that test skips, saying so. Stopped at the end
# if this job started it.
if command -v slurmctld >/dev/null 2>&1 || [ -x /usr/sbin/slurmctld ]; then
  if ! bash jobs/slurm_local.sh status >/dev/null 2>&1 && bash jobs/slurm_local.sh start; then
    trap 'bash jobs/slurm_local.sh stop >/dev/null' EXIT
  fi
  eval "$(bash jobs/slurm_local.sh env)"
fi
# Two workers on the 2-core machines this project runs on; the tests that start franky-sim (one
# fixed port) share one worker (--dist loadgroup, pytest.mark.xdist_group("franky_sim")).
.venv/bin/python -m pytest -q -n 2 --dist loadgroup "$@"
