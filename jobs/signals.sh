#!/usr/bin/env bash
# Issue 17: does the sampling spread beat cheaper signals? One command, after the quickstart (the
# preset's trained CVAE and FACTR policies): train the ensemble's other members, calibrate every
# adaptive signal by the same closed-loop procedure on the same seeds, evaluate every condition
# on every partner population in one Hydra multirun, and aggregate it (sweep.md, sweep.json, a
# plot of success against partner population) under <output_dir>/report/sweep_signals/.
#
#   jobs/signals.sh                                  # small preset, 15 trials per direction
#   jobs/signals.sh eval.trials_per_direction=5      # extra arguments: Hydra overrides for all
#                                                    # (single values: the layout below names a
#                                                    # job by population and condition only)
#   POPULATIONS=v2 jobs/signals.sh                   # a subset (also CONDITIONS=...)
#
# Each stage skips what is already up to date (config hashes), so an interrupted run resumes.
# Each job writes to <sweep dir>/<population>/<condition>/ (not Hydra's job number), so a run
# over a subset (POPULATIONS=..., CONDITIONS=...) resumes into, and adds to, the same sweep; the
# populations are the outer loop, so an interrupted sweep leaves whole populations behind it.
set -euo pipefail
cd "$(dirname "$0")/.."
bash jobs/setup.sh
export WANDB_MODE="${WANDB_MODE:-offline}" MPLBACKEND=Agg
PY=.venv/bin/python
CONDITIONS="${CONDITIONS:-proposed,proposed_closed_loop,ablation,factr,fixed_low,fixed_high,force,ensemble,oracle}"
POPULATIONS="${POPULATIONS:-v2,v2_gentle,v2_firm,v2_quick,v2_hesitant}"
SWEEP_DIR='${paths.output_dir}/multirun/signals'  # resolved by Hydra in both commands
# The quickstart's final policies: those of its DAgger round (pipeline.dagger_rounds=1 in the
# small preset; pact.pipeline.round_overrides), not round 0's under runs/.
last_round=('paths.runs_dir=${paths.output_dir}/runs_dagger1' 'data.aggregate=[small_dagger1]')
common=(preset=small eval.trials_per_direction=15 "${last_round[@]}" "$@")

$PY -m pact.train +exp=ensemble "${common[@]}"
for exp in proposed proposed_closed_loop force ensemble; do  # each signal's own thresholds
  $PY -m pact.calibrate +exp=$exp "${common[@]}"
done
$PY -m pact.eval -m "human=$POPULATIONS" "+exp=$CONDITIONS" "${common[@]}" \
  "hydra.sweep.dir=$SWEEP_DIR" 'hydra.sweep.subdir=${human.name}/${exp_name}'
$PY -m pact.report "sweep=$SWEEP_DIR" report.reference=proposed_closed_loop "${common[@]}"
