# @package _global_
# Proposed with closed-loop thresholds (issue 15's calibrate.mode=closed_loop): the policy's own
# trials at fixed medium gains on seeds disjoint from the demonstrations and the evaluation.
# Issue 17 compares every signal against this condition, because the force heuristic and the
# ensemble are calibrated by the same procedure on the same seeds; +exp=proposed stays the
# paper's offline calibration.
defaults:
  - override /model: cvae
  - override /controller: adaptive
calibrate:
  mode: closed_loop
exp_name: proposed_closed_loop
