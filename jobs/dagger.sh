#!/usr/bin/env bash
# Issue 15's measurement: the quickstart's pipeline, DAgger rounds included, at 15 trials per
# direction (60 paired seeds per condition) and with the phase oracle (the competence check).
# Round r: round r-1's policy drives 48 rollouts at the plan's fixed low / high profiles, the
# scripted expert labels every step (store small_dagger<r>, pact.experiment.dagger); the next policy trains
# on the expert store plus every round's store into runs_dagger<r>/ (pact.pipeline).
#
#   jobs/dagger.sh                                   # the small preset's rounds (1)
#   ROUNDS=2 jobs/dagger.sh                          # two rounds
#   jobs/dagger.sh pipeline.dagger_steps=null        # extra arguments: Hydra overrides for all
#
# Each stage skips what is already up to date (config hashes), so an interrupted run resumes,
# and the quickstart's collection and first training are reused.
set -euo pipefail
cd "$(dirname "$0")/.."
bash jobs/setup.sh
export WANDB_MODE="${WANDB_MODE:-offline}" MPLBACKEND=Agg
rounds=()
[ -n "${ROUNDS:-}" ] && rounds=("pipeline.dagger_rounds=$ROUNDS")
.venv/bin/python -m pact.pipeline preset=small eval.trials_per_direction=15 "${rounds[@]}" \
  "pipeline.stages=[collect,train_proposed,collect_dagger,train_dagger,train_factr,calibrate,eval_proposed,eval_ablation,eval_factr,eval_oracle,report]" \
  "$@"
