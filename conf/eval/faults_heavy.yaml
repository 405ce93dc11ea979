# @package _global_
# Eval overlay: frequent faults, about 5x faults_light: a flaky sensor cable, an overloaded
# inference machine. Use as eval=faults_heavy; how it composes and why the package is _global_:
# see conf/eval/faults_light.yaml. Probabilities per 30 Hz step (keys: pact/experiment/faults.py); the
# detectors' settings under controller.safety are the same as faults_light's.
defaults:
  - /eval/default@eval
  - _self_

eval:
  name: faults_heavy
  faults:
    torque_nan: 0.03         # a NaN in one joint's tau_ext estimate
    torque_inf: 0.01
    torque_burst: 0.02       # start of a burst_steps-long N(0, burst_std) noise burst
    burst_steps: 10
    burst_std: 15.0          # N m: beyond the wrist joints' 12 N m range, mostly caught
    black_frame: 0.02
    frozen_frame: 0.01       # the camera repeats a frame for frozen_steps steps
    frozen_steps: 15
    dropped_frame: 0.05
    inference_error: 0.05    # the policy call raises
    inference_nan: 0.03      # the policy returns NaN chunks
    inference_late: 0.1      # the result arrives late_steps steps late
    late_steps: 3

controller:
  safety:
    late_after_steps: 2      # a result more than 2 steps (67 ms) late is a fault
    frozen_image_steps: 5    # 5 identical consecutive frames = a frozen camera
