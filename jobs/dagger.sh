#!/usr/bin/env bash
# Issue 15: DAgger rounds on the small preset, after the quickstart (its trained CVAE policy and
# expert store). Round r: the previous round's policy (round 1: the quickstart's) drives 48
# rollouts at the plan's fixed low / high profiles and the scripted expert labels every step
# (store small_dagger<r>, pact.dagger); a new policy trains on the expert store plus every
# round's store, for the preset's same 1500 steps; then calibrate (the paper's offline mode)
# and evaluate Proposed, the phase oracle and Ablation on the usual 60 seeds.
#
#   jobs/dagger.sh                                   # one round, 15 trials per direction
#   ROUNDS=2 jobs/dagger.sh                          # two rounds
#   jobs/dagger.sh model.torque_change_token=true    # extra arguments: Hydra overrides for all
#
# Round r's runs live in <output_dir>/runs_dagger<r>/ (the quickstart's stay in runs/). Each
# stage skips what is already up to date (config hashes), so an interrupted run resumes.
set -euo pipefail
cd "$(dirname "$0")/.."
bash jobs/setup.sh
export WANDB_MODE="${WANDB_MODE:-offline}" MPLBACKEND=Agg
PY=.venv/bin/python
ROUNDS="${ROUNDS:-1}"
common=(preset=small eval.trials_per_direction=15 "$@")

stores=""
for round in $(seq 1 "$ROUNDS"); do
  if [ "$round" = 1 ]; then previous='${paths.output_dir}/runs'
  else previous='${paths.output_dir}/runs_dagger'$((round - 1)); fi
  runs='paths.runs_dir=${paths.output_dir}/runs_dagger'$round
  stores="${stores:+$stores,}small_dagger$round"
  $PY -m pact.collect "${common[@]}" "data.name=small_dagger$round" data.dagger.policy=auto \
    "data.dagger.round=$round" "paths.runs_dir=$previous"
  $PY -m pact.train +exp=proposed "${common[@]}" "data.aggregate=[$stores]" "$runs"
  $PY -m pact.calibrate +exp=proposed "${common[@]}" "$runs"
  for exp in proposed oracle ablation; do
    $PY -m pact.eval +exp=$exp "${common[@]}" "$runs"
  done
done
