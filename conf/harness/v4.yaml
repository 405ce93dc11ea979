# @package _global_
# Harness v4 (issue 41), the default: the paper's failure physics, gated by scripted followers
# before any policy (docs/results/harness_v4.md). Sim v4 (conf/sim/v4.yaml: the joint-torque stop
# of libfranka's documented set with the Cartesian reflex off, unintended motion after reaching a
# failure, a 5.5 s hold, the front camera) and partner v3 (conf/human/v3.yaml). Drops and
# releases are reported apart as grip loss (sim/task.py: failure_class). The loop's latency comes
# from the loop it models. Fixed before any learned policy was evaluated on v4. `harness=v3`,
# `v2`, `v1` give the earlier harnesses back.
defaults:
  - v3
  - override /sim: v4

harness_name: v4

eval:
  # A result first shapes the step after it lands, so the delay is rounded up to whole steps
  # (v2, v3 rounded down), from the inference latency plus the camera frame's age:
  latency_rounding: ceil
  # s: the p90 of M = 10 at the small preset with the default runtime (auto: OpenVINO float32)
  # in closed-loop trials, 28.7 ms (docs/results/fast_defaults.md; median 22.6 ms). Another
  # preset or CPU: measure it (python -m pact.bench) and set it; `+latency=inference_period`
  # takes the paper's whole 133 ms inference period instead.
  inference_latency_s: 0.029
  # s: a frame's age when the loop reads it. A 30 fps camera delivers a frame at most one frame
  # period (33 ms) before the observation tick; exposure, USB transfer and decoding add to it and
  # are not modelled (an estimate: Intel publishes no D435 glass-to-host latency).
  camera_frame_age_s: 0.033
  # ceil((0.029 + 0.033) s x 30 Hz) = 2 steps (v3: floor(0.047 x 30) = 1)

robot:
  # The robot bridge reflexes from the same config as the harness's (pact/robot/config.py)
  torque_thresholds: ${sim.robot.reflex_thresholds}
  # Cartesian off on the robot too: above any force the scene can produce (the joint set above
  # stops the robot at about 58 N along the robot-partner axis; the partner's arm is capped at
  # 60-120 N, sim/human_config.py: push_cap). `+reflex=cartesian_franka_ros2` sets franka_ros2's.
  force_thresholds: [200.0, 200.0, 200.0, 200.0, 200.0, 200.0]
