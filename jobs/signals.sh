#!/usr/bin/env bash
# Issue 17: does the sampling spread beat cheaper signals? On harness v2, where issue 17 ran. One
# command, after `jobs/quickstart.sh harness=v2` (the preset's trained CVAE and FACTR policies
# on v2): train the ensemble's other members, calibrate every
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
source "$(dirname "$0")/sweep_lib.sh"
CONDITIONS="${CONDITIONS:-proposed,proposed_closed_loop,ablation,factr,fixed_low,fixed_high,force,ensemble,oracle}"
POPULATIONS="${POPULATIONS:-v2,v2_gentle,v2_firm,v2_quick,v2_hesitant}"
# Issue 17 ran on harness v2 (its populations are v2's), before v3 became the default.
common=(preset=small harness=v2 eval.trials_per_direction=15 "${last_round[@]}" "$@")

$PY -m pact.train +exp=ensemble "${common[@]}"
for exp in proposed proposed_closed_loop force ensemble; do  # each signal's own thresholds
  $PY -m pact.calibrate +exp=$exp "${common[@]}"
done
run_sweep '${paths.output_dir}/multirun/signals' proposed_closed_loop "$POPULATIONS" \
  "$CONDITIONS" "${common[@]}"
