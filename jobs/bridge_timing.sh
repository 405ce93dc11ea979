#!/usr/bin/env bash
# The bridge's 500 Hz reference against franky-sim, quiet or beside two trainings (issue 30).
# usage: jobs/bridge_timing.sh <policy dir> <preset> <out dir> [quiet|train] [fifo]
#   train: two `pact.train` runs of the preset on outputs/data (the quickstart's) start 40 s
#          before the trial and are killed after it;
#   fifo:  franky-sim at SCHED_FIFO 20, as a robot's own controller would run (root only).
# Writes <out dir>/runs/deploy/{episode,result,timing}_<stamp>.* and prints the timing summary.
# Run from the checkout whose bridge is measured (docs/results/deploy_franky_sim.md).
set -u
POLICY=$1; PRESET=$2; OUT=$3; LOAD=${4:-quiet}; PRIORITY=${5:-}
PY=${PY:-.venv/bin/python}
rm -rf "$OUT"; mkdir -p "$OUT"
LOADPIDS=""
if [ "$LOAD" = train ]; then
  for i in 1 2; do
    $PY -m pact.train +exp=proposed preset="$PRESET" logger=none paths.runs_dir="$OUT/load$i" \
      trainer.max_steps=100000 > "$OUT/load$i.log" 2>&1 &
    LOADPIDS="$LOADPIDS $!"
  done
  sleep 40  # past the trainings' start-up, into their steps
fi
WRAP=""; [ "$PRIORITY" = fifo ] && WRAP="chrt -f 20"
$WRAP $PY -u -m pact.robot.sim_server > "$OUT/server.log" 2>&1 &
SERVER=$!
for _ in $(seq 60); do grep -q ready "$OUT/server.log" && break; sleep 1; done
$PY -m pact.deploy robot.host=127.0.0.1 robot.realtime=ignore robot.camera.kind=synthetic \
  policy="$POLICY" preset="$PRESET" logger=none paths.output_dir="$OUT" hydra.run.dir="$OUT/hydra" \
  robot.duration_s=14 "robot.torque_thresholds=[50,50,50,50,50,50,50]" > "$OUT/deploy.log" 2>&1
echo "pact.deploy exit $?"
kill $SERVER $LOADPIDS 2>/dev/null; wait 2>/dev/null
$PY - "$OUT" <<'PY'
import glob, json, sys
out = sys.argv[1]
timing = json.load(open(sorted(glob.glob(f"{out}/runs/deploy/timing_*.json"))[0]))
events = json.load(open(sorted(glob.glob(f"{out}/runs/deploy/result_*.json"))[0]))["events"]
keys = ("tick_late_ms", "reference_gap_wall_ms", "robot_clock_per_wall", "inference_latency_ms")
print(json.dumps({**{k: timing.get(k) for k in keys}, "events": events}))
PY
