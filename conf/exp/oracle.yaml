# @package _global_
# Phase oracle (privileged, an upper bound): the same CVAE policy's targets, with alpha from the
# harness's true phase (0 while the partner's direction is being determined, 1 otherwise) through
# the same slew limiter and Table I's low / high blend (pact.experiment.agents.PhaseOracleGains). Issue 15's
# competence check and issue 17's upper bound. Not a condition of the paper.
defaults:
  - override /model: cvae
  - override /controller: fixed_medium  # replaced by the oracle's blend; needs no calibration
eval:
  phase_oracle: true
exp_name: oracle
