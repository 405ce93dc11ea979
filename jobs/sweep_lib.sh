# Sourced by the sweep jobs (claim.sh, signals.sh): set-up, and one evaluation sweep with its
# report. The policies are the quickstart's final ones: those of its DAgger round
# (pipeline.dagger_rounds=1 in the small preset; pact.pipeline.round_overrides), not round 0's
# under runs/.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
bash jobs/setup.sh
export WANDB_MODE="${WANDB_MODE:-offline}" MPLBACKEND=Agg
PY=.venv/bin/python
last_round=('paths.runs_dir=${paths.output_dir}/runs_dagger1' 'data.aggregate=[small_dagger1]')

# run_sweep DIR REFERENCE POPULATIONS CONDITIONS [overrides...]: every condition on every
# population in one Hydra multirun, each job in DIR/<population>/<condition>/ (not Hydra's job
# number, so a run over a subset resumes into, and adds to, the same sweep; populations are the
# outer loop), then the sweep report with paired tests against REFERENCE. DIR is resolved by
# Hydra (it may name ${paths.output_dir}).
run_sweep() {
  local dir=$1 reference=$2 populations=$3 conditions=$4
  shift 4
  $PY -m pact.eval -m "human=$populations" "+exp=$conditions" "$@" \
    "hydra.sweep.dir=$dir" 'hydra.sweep.subdir=${human.name}/${exp_name}'
  $PY -m pact.report "sweep=$dir" "report.reference=$reference" "$@"
}
