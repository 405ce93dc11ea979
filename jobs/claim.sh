#!/usr/bin/env bash
# Issue 29: the claim with power on harness v3. One command, after the v3 quickstart
# (`jobs/quickstart.sh harness=v3`: its demonstrations, its trained CVAE and FACTR and their
# calibration): every condition on v3's default partner and two of its populations, 15 trials per
# direction each (180 seed-paired trials per condition), in one Hydra multirun, aggregated with
# paired tests against Proposed (sweep.md, sweep.json with by_condition and
# measures_by_condition, the Fig. 5 plot) under <output_dir>/report/sweep_claim_v3/.
#
#   jobs/claim.sh                                   # the claim: 6 conditions x 3 populations
#   REFLEX=libfranka_example POPULATIONS=v3 jobs/claim.sh
#                                                   # the reflex sensitivity row (issue 29):
#                                                   # libfranka's example reflex set instead
#   jobs/claim.sh eval.trials_per_direction=5       # extra arguments: Hydra overrides for all
#
# Each job writes to <sweep dir>/<population>/<condition>/ and skips trials already done under
# the same config hash, so an interrupted claim resumes.
set -euo pipefail
cd "$(dirname "$0")/.."
bash jobs/setup.sh
export WANDB_MODE="${WANDB_MODE:-offline}" MPLBACKEND=Agg
PY=.venv/bin/python
CONDITIONS="${CONDITIONS:-proposed,ablation,factr,oracle,fixed_low,fixed_high}"
POPULATIONS="${POPULATIONS:-v3,v3_impatient,v3_patient}"
REFLEX="${REFLEX:-}"
name=claim_v3${REFLEX:+_$REFLEX}
SWEEP_DIR="\${paths.output_dir}/multirun/$name"  # resolved by Hydra in both commands
# The quickstart's final policies: those of its DAgger round (pipeline.dagger_rounds=1 in the
# small preset; pact.pipeline.round_overrides), not round 0's under runs/.
last_round=('paths.runs_dir=${paths.output_dir}/runs_dagger1' 'data.aggregate=[small_dagger1]')
common=(preset=small harness=v3 eval.trials_per_direction=15 "${last_round[@]}"
        ${REFLEX:++reflex=$REFLEX} "$@")

$PY -m pact.eval -m "human=$POPULATIONS" "+exp=$CONDITIONS" "${common[@]}" \
  "hydra.sweep.dir=$SWEEP_DIR" 'hydra.sweep.subdir=${human.name}/${exp_name}'
$PY -m pact.report "sweep=$SWEEP_DIR" report.reference=proposed "${common[@]}"
