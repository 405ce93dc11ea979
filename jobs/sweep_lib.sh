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
# LAUNCHER=slurm (or local): each job one SLURM task (submitit's local executor), through
# conf/hydra/launcher/<LAUNCHER>.yaml; the report runs once the array has ended (issue 46).
run_sweep() {
  local dir=$1 reference=$2 populations=$3 conditions=$4
  shift 4
  local launcher=()
  if [ -n "${LAUNCHER:-}" ]; then launcher=("hydra/launcher=$LAUNCHER"); fi
  $PY -m pact.eval -m "human=$populations" "+exp=$conditions" "${launcher[@]}" "$@" \
    "hydra.sweep.dir=$dir" 'hydra.sweep.subdir=${human.name}/${exp_name}'
  local report_args=() arg
  for arg in "$@"; do  # the launcher's own keys are the eval multirun's, not the report's
    case "$arg" in hydra.launcher.*|hydra/launcher=*) ;; *) report_args+=("$arg") ;; esac
  done
  $PY -m pact.report "sweep=$dir" "report.reference=$reference" "${report_args[@]}"
}
