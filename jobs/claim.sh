#!/usr/bin/env bash
# Issues 29 and 41: the claim with power on the default harness (v4). One command, after the
# quickstart (`jobs/quickstart.sh`, on the same harness: its demonstrations, its trained CVAE and
# FACTR and their calibration): every condition on partner v3 (v4's default partner) and two of
# its populations, 15 trials per direction each (180 seed-paired trials per condition), in one
# Hydra multirun, aggregated with
# paired tests against Proposed (sweep.md, sweep.json with by_condition and
# measures_by_condition, the Fig. 5 plot) under
# <output_dir>/report/sweep_claim_<harness>[_<reflex>][_<tag>]/.
#
#   jobs/claim.sh                                   # the claim: 6 conditions x 3 populations
#   POPULATIONS=v3 jobs/claim.sh                    # v4's claim: 60 paired trials per condition
#   REFLEX=cartesian_franka_ros2 POPULATIONS=v3 jobs/claim.sh
#                                                   # the Cartesian reflex sensitivity (issue 41)
#   HARNESS=v3 jobs/claim.sh                        # harness v3's claim (after
#                                                   # `jobs/quickstart.sh harness=v3`)
#   HARNESS=v2 POPULATIONS=v2 CONDITIONS=proposed,ablation,factr,oracle jobs/claim.sh
#                                                   # the measures on harness v2 (after
#                                                   # `jobs/quickstart.sh harness=v2`)
#   jobs/claim.sh eval.trials_per_direction=5       # extra arguments: Hydra overrides for all
#   TAG=openvino POPULATIONS=v3 jobs/claim.sh controller.inference_runtime=openvino
#                                                   # a variant in a sweep of its own
#                                                   # (claim_<harness>[_<reflex>]_<tag>)
#
# Each job writes to <sweep dir>/<population>/<condition>/ and skips trials already done under
# the same config hash, so an interrupted claim resumes.
source "$(dirname "$0")/sweep_lib.sh"
HARNESS="${HARNESS:-v4}"
CONDITIONS="${CONDITIONS:-proposed,ablation,factr,oracle,fixed_low,fixed_high}"
POPULATIONS="${POPULATIONS:-v3,v3_impatient,v3_patient}"
REFLEX="${REFLEX:-}"
TAG="${TAG:-}"
common=(preset=small "harness=$HARNESS" eval.trials_per_direction=15 "${last_round[@]}"
        ${REFLEX:++reflex=$REFLEX} "$@")
run_sweep "\${paths.output_dir}/multirun/claim_$HARNESS${REFLEX:+_$REFLEX}${TAG:+_$TAG}" proposed \
  "$POPULATIONS" "$CONDITIONS" "${common[@]}"
