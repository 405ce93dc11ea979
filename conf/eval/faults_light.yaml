# @package _global_
# Eval overlay: rare sensor and inference faults, what a working lab setup sees now and then.
#
# How it composes: an option of the eval group, so `eval=faults_light` replaces eval/default (its
# keys come in through the defaults list below; presets still set trials_per_direction etc., they
# come later), and a multirun sweeps fault settings like any group:
#   python -m pact.eval -m +exp=proposed eval=default,faults_light,faults_heavy human=v1,gentle,firm
# The package is _global_ because two detectors of the policy runtime are off by default and a
# fault sweep needs them on: `controller.safety.late_after_steps` (a late result is a fault) and
# `controller.safety.frozen_image_steps` (identical frames are a frozen camera; off by default
# because the simulator renders a still scene identically). Both are overlaid here, so eval=default
# and a faulted run differ only in what this file sets.
# Faults act on the learned-policy loop (pact.control.runtime); `policy=expert|hold|wrong` runs the
# scripted controller without it and refuses eval.faults. Keys: pact/experiment/faults.py. Probabilities
# are per 30 Hz step (a 420-step trial: 0.01 -> about 4 events).
defaults:
  - /eval/default@eval
  - _self_

eval:
  name: faults_light
  faults:
    torque_nan: 0.005        # a NaN in one joint's tau_ext estimate
    torque_inf: 0.002
    torque_burst: 0.005      # start of a burst_steps-long N(0, burst_std) noise burst
    burst_steps: 10
    burst_std: 15.0          # N m: beyond the wrist joints' 12 N m range, mostly caught
    black_frame: 0.005
    frozen_frame: 0.003      # the camera repeats a frame for frozen_steps steps
    frozen_steps: 15
    dropped_frame: 0.01
    inference_error: 0.01    # the policy call raises
    inference_nan: 0.005     # the policy returns NaN chunks
    inference_late: 0.02     # the result arrives late_steps steps late
    late_steps: 3

controller:
  safety:
    late_after_steps: 2      # a result more than 2 steps (67 ms) late is a fault
    frozen_image_steps: 5    # 5 identical consecutive frames = a frozen camera
