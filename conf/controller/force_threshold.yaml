# Force-threshold heuristic (issue 17), the classic pHRI variable impedance: the same blend of
# Table I's low / high profiles and the same slew limit as Proposed, but alpha comes from the
# EMA-smoothed ||tau_ext|| (N m) through a hysteresis band: compliant once it reaches sigma_max,
# stiff again once sigma_norm falls to controller.hysteresis_low (pact.control.signals). The
# thresholds are this signal's own calibration (python -m pact.calibrate +exp=force, the same
# procedure and seeds as Proposed's), never the defaults.
defaults:
  - base_adaptive
  - profile@low: low
  - profile@high: high
  - _self_

name: force_threshold
kind: adaptive
signal: external_torque
alpha_map: hysteresis
