# Sim v2: the v1 world (sim/config.py: SimConfig) with FR3-like sensing (issue 14, item 2). Only
# what differs from the dataclass defaults is here; each value's source is beside its field in
# sim/sensor_config.py (robot, camera) and sim/config.py (task); the models are in sim/sensing.py.
name: v2
robot:
  # tau_ext_hat_filtered is not exact on a real FR3: white sensor noise per 2 ms tick (N m; an
  # estimate, 0.05 / 0.025 N m after the 10 Hz low-pass) ...
  tau_ext_noise_std: [0.2, 0.2, 0.2, 0.2, 0.1, 0.1, 0.1]
  # ... a model error of the pose (N m, std over the workspace; offsets of 1-2 N m on the big
  # joints: Gaz et al. RA-L 2019, franka_ros issue 404), zeroed at the reset pose ...
  tau_ext_model_error_std: [1.0, 1.0, 1.0, 1.0, 0.5, 0.5, 0.5]
  tau_ext_model_error_length_rad: 1.0
  # ... and a slow thermal drift in time (N m, stationary std; estimate), zeroed at reset
  tau_ext_bias_std: [0.3, 0.3, 0.3, 0.3, 0.15, 0.15, 0.15]
  tau_ext_bias_time_constant_s: 300.0
  # Cartesian reflex beside the joint one (reflex_thresholds, unchanged): franka_ros2's upper
  # thresholds for controllers in contact (N x3, N m x3; sim/sensor_config.py:
  # FRANKA_ROS2_CARTESIAN_THRESHOLDS). libfranka's free-motion example values (20 N) tripped on a
  # correct follower in 9-13 of 32 trials: with these tau_ext errors the pad-force estimate is
  # off by 4-7 N (std) at the lifted pose, on top of the squeeze and lead (median 19 N, p90 28 N).
  cartesian_reflex_thresholds: [40.0, 40.0, 40.0, 35.0, 35.0, 35.0]
camera:
  noise_std: 2.0  # DN per pixel and channel, fresh every frame (a consumer RGB camera; estimate)
expert:
  # The demonstrator reads the partner through a wrist F/T sensor (the exact contact wrench), as
  # labs fit one for collecting demonstrations; the policy still sees only the FR3's tau_ext. On
  # this sim the tau_ext-reading expert chose the right direction yet scored 44/64 at low and
  # 52/64 at high gains on fresh seeds (timeouts and releases: the pose-dependent estimate error
  # of a few N stalls or rushes its admittance); reading the F/T sensor it scored 64/64 and 64/64.
  force_sensor: wrist_ft
  max_travel:
    # The robot's backward reach, the same well-conditioned limit that caps partner v2's backward
    # plan (0.21-0.225 m, conf/human/v2.yaml): past it the arm stretches and the pad-force
    # estimate's error along x grows (std 8.4 N at 0.20 m, 11.2 N at 0.23 m vs 4.5 N at the lift,
    # from (J^T)^+ and these tau_ext errors), so an admittance follower reading it overran the
    # partner's stop into its hand (6 of 8 backward trials, 4 at low and 4 at high gains, tripped the Cartesian reflex at 0.30).
    backward: 0.225
task:
  attribute_drops: true  # a fall after the partner's palm lost the box first: partner_released
