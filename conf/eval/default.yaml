# The paper's protocol: trials in a right, forward, left, backward cycle, 15 per direction,
# a fresh partner draw per trial, the same seeds across conditions (each condition meets the
# same partners).
name: default
trials_per_direction: 15
directions: [right, forward, left, backward]
seed_offset: 100000        # eval partners never reuse a demonstration seed
render: true
save_traces: true
delay_by_latency: false    # apply each inference result after its measured latency
num_workers: 1
faults: {}                 # sensor-fault injection (off by default); see conf/eval/faults_*.yaml
