#!/usr/bin/env bash
# Set-up, ruff, then the whole test suite (CPU only). Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash jobs/setup.sh
# The lint rules are pyproject.toml's [tool.ruff]; a finding fails the job before any test runs.
.venv/bin/ruff check .
# PACT_REQUIRE_ROBOT=1: the robot bridge's end-to-end tests fail (not skip) without franky.
export WANDB_MODE=offline MPLBACKEND=Agg PACT_REQUIRE_ROBOT=1
# Two workers on the 2-core machines this project runs on; the tests that start franky-sim (one
# fixed port) share one worker (--dist loadgroup, pytest.mark.xdist_group("franky_sim")).
.venv/bin/python -m pytest -q -n 2 --dist loadgroup "$@"
