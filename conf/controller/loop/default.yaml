# The runtime loop shared by every controller (pact.control.runtime.RuntimeConfig), paper defaults.
num_samples: 10            # M latent samples per inference; sample 0 is the control candidate
inference_every: 4         # observation steps between inference events (30 Hz / 4 = 7.5 Hz)
dispatch_every: 12         # a 12-step segment of ensembled targets every 400 ms
rates:
  obs_hz: 30               # observation / action step
  control_hz: 500          # joint impedance controller tick
ensemble:
  window: 30               # steps of each control candidate kept (1 s)
  decay: 0.25              # w_i = exp(-decay i), i = 0 the oldest
  max_predictions: 8       # 30 / 4 rounded up: the most that can cover one step
safety:
  hold_on_fault: true      # on a fault, hold the last valid target (and drop to the low gains)
  late_after_steps: null   # a result applied more than this many steps late is a fault (null: off)
  black_image_max: 8       # a uint8 frame whose brightest pixel is <= this is a black frame
  frozen_image_steps: 0    # identical consecutive frames that count as frozen (0: off; the
                           # simulator renders a still scene identically, a real camera does not)
  external_torque_limit: [87, 87, 87, 87, 12, 12, 12]   # |tau_ext| beyond FR3's torque limits
                                                        # is a sensor fault (N m)
