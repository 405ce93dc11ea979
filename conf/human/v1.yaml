# Human partner model v1 (sim/human.py). Each trial draws every value uniformly from its
# [low, high] range with the trial's seed. Fixed before any learned policy was evaluated; a
# later change is a new file (v2.yaml, ...) with its reason in the commit, and results name the
# model they ran under.
name: v1

distributions:
  # --- timing ------------------------------------------------------------------------------
  squeeze_start_delay_s: [0.0, 0.3]   # the partner closes its palm once it sees the pad arrive
  lift_delay_s: [-0.1, 0.2]           # lifting "together": human onset jitter ~0.1-0.2 s
  lift_duration_s: [1.3, 1.8]         # a 15 cm lift of a light box at a relaxed pace
  pause_s: [1.0, 3.0]                 # lifted and still before leading (paper: a pause, then
                                      # the direction; puts the onset at steps ~195-255)
  transport_duration_s: [2.5, 4.0]    # a 20-30 cm hand move at a relaxed pace (minimum jerk;
                                      # peak speed 0.11-0.22 m/s)
  # How far ahead of the box the partner's hand means to be while leading: 2-3.5 cm, i.e. a lead
  # force of K_arm x lead = 6-21 N (people lead a shared load with a few to ~20 N).
  lead_distance: [0.02, 0.035]        # m
  # --- the arm -----------------------------------------------------------------------------
  # Hand endpoint stiffness of a relaxed-to-moderately-braced human arm in front of the body:
  # a few hundred N/m (Mussa-Ivaldi et al. 1985; Burdet et al. 2001: 200-800 N/m).
  arm_stiffness: [300.0, 600.0]       # N/m
  # Endpoint viscosity 5-30 N s/m (Tsuji et al. 1995); with the 1 kg hand this is zeta 0.2-0.7.
  arm_damping: [10.0, 25.0]           # N s/m
  # --- the grip ----------------------------------------------------------------------------
  # Pressing a 0.1 kg sponge box between palm and pad: about 10 N. The weight needs only
  # ~0.5 N per face at mu 1; people squeeze far more than that with an unfamiliar partner.
  squeeze: [8.0, 14.0]                # N, base squeeze N_0
  # Grip-load coupling raises the squeeze with the lateral load; a palm pressing a sponge box
  # sideways goes up to 30-45 N before the sponge buckles and the press gets uncomfortable.
  squeeze_max: [30.0, 45.0]           # N
  # Safety margin of grip over the load ratio at which the grip gives way (slip or yaw, see
  # sim/human.py): 1.2-1.6 (Johansson & Westling 1984: grip exceeds the slip force by 10-40 %
  # with the fingers; a little more with the palm and a partner who moves).
  grip_safety_margin: [1.2, 1.6]
  # --- the push ----------------------------------------------------------------------------
  # What one arm pushes or drags with, standing, before the partner concludes the box is stuck:
  # tens of N up to about a hundred (one-handed push forces of 60-120 N are exerted readily
  # against a resisting object; maximal one-handed pushes are 150-250 N). Sideways the grip
  # gives way long before this; toward the robot (forward) nothing but the robot resists.
  push_cap: [60.0, 120.0]             # N, the arm's force (spring + escalation) is capped here
  # When the box does not follow, people push harder: a deliberate ramp of 10-30 N/s (far below
  # the rate of maximal force development, hundreds of N/s).
  escalation_rate: [10.0, 30.0]       # N/s
  # Patience: how long the box may lag before the partner insists. Haptic reaction times are
  # 0.15-0.3 s and a partner is given a moment more to respond: 0.5-1.0 s.
  escalation_delay_s: [0.5, 1.0]
  # Physiological tremor: 8-12 Hz, a fraction of a newton at these forces.
  tremor_std: [0.1, 0.5]              # N per axis

transport_distance:                   # m the partner means to carry the box (its plan)
  forward: [0.18, 0.22]               # success at 0.15 m; the robot's workspace ends at ~0.22 m
  default: [0.24, 0.30]               # backward, left, right: success at 0.20 m

tremor_band_hz: [8.0, 12.0]

hand:
  size: [0.025, 0.12, 0.13]           # m: palm plate, thickness x width (palm with the fingers
                                      # spread sideways) x height (clears the desk at the start)
  mass: 1.0                           # kg: effective endpoint mass of the human arm (1-2 kg)
  lateral_friction: 1.2               # skin on sponge (skin friction is high on soft porous
                                      # material, 1.0-1.5); with the box's 1.0 the pair's mu
  hover_gap: 0.01                     # m off the face before the squeeze starts
  squeeze_ramp_s: 0.5                 # s to close in and build the squeeze
  grip_time_constant_s: 0.05          # s: grip follows load with ~50 ms lag (anticipatory)
  # A braced wrist holding the palm flat on the box: 10-30 N m/rad (relaxed 5-10; Gielen & Houk
  # 1984, Milner & Cloutier 1998); it keeps the palm's edge pressure, which holds the box's yaw.
  wrist_stiffness: 20.0               # N m/rad
  wrist_damping: 0.3                  # N m s/rad (zeta ~0.6 for the palm's yaw inertia)
  # N of squeeze the grip needs per N of lateral load before it gives way, as a person learns it
  # within the first lift. Measured in this world (tests/sim/test_sim_grip.py): the slab holds
  # ~1.05 N/N at a 10 N squeeze, 0.83 at 20 N, 0.6 at 40 N; 1.2 fits the 10-25 N range of
  # cooperative carrying. The safety margin above multiplies it.
  slip_load_ratio: 1.2
  escalation_tolerance: 0.05          # m the box may lag the plan before the partner pushes harder
                                      # (above the lead distance: a box that trails the plan by
                                      # about the lead is following)
  # Least palm pressure a person keeps on a held object while easing off to lead backward:
  # 3 N holds the 0.1 kg box (0.5 N per face) with a wide margin.
  grip_floor: 3.0                     # N
