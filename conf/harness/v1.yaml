# @package _global_
# Harness v1: the simulated partner and the clean sensing every result before partner v2 was
# measured on (docs/results/harness_v1_small.md). Selecting it reproduces those runs:
#   python -m pact.pipeline preset=small recipe=paper harness=v1
defaults:
  - override /sim: default
  - override /human: v1

harness_name: v1
