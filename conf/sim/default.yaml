# The PyBullet world of the collaborative-transport task (sim/). Read by sim/ as a plain dict
# (OmegaConf.to_container of this node). SI units. Every number has its reason next to it;
# they were fixed before any learned policy was evaluated (issue 3).
name: default

control_hz: 500          # the paper's FR3 control rate (2 ms ticks)
obs_hz: 30               # observation / action rate (paper)
episode_steps: 420       # 30 Hz steps per trial (paper: 420 steps = 14 s)
solver_iterations: 50    # Bullet's default; enough for a 3-body friction stack at 2 ms

# The FR3 points its pad horizontally (+x) only with joint 6 near its upper limit (4.52 rad) when
# the pad is low in front of its base; with the pad 0.5-0.7 m above the base the pose keeps
# 0.6-1.0 rad of j6 margin. So the desk top is 0.45 m above the robot base (the robot stands on a
# low stand at the workbench's near edge). At the lifted pose (pad 0.675 m up, 0.55 m out) the
# static loads tau = J^T F are: along the robot-partner axis j2 0.34 N m/N (the libfranka
# example reflex trips at ~58 N); sideways j1 0.55, j3 0.59 N m/N (trips at ~30 N); vertical j2
# 0.55, j4 0.51 N m/N.
desk_height: 0.45
desk:
  size: [1.00, 1.40, 0.05]   # x, y, thickness (m); starts at x_near, centred on y = 0
  # With the pad facing +x, the FR3's wrist (link 6) hangs up to 0.19 m below and >= 0.03 m
  # behind the pad centre. So the box sits at the bench's near edge, overhanging it by 1.5 cm,
  # and the wrist passes beside the edge until the lift raises it above the bench top.
  x_near: 0.565
  lateral_friction: 0.4      # sponge on a laminate bench top

box:
  # A light slab of layered sponge (paper: "multiple layers of black, spongy material"), held
  # only by friction between pad and palm. Its depth L along the squeeze axis matters most: the
  # two lateral forces on its faces form a couple F L that the contact patches must hold by
  # shifting their pressure; beyond about N (a_pad + a_hand) / L the box yaws out of the grip
  # (measured here: with a 0.20 m deep box a 10 N squeeze held only 5 N sideways, the issue's
  # probe saw the same). A 0.10 m slab with the 0.10 m pad and a 0.12 m palm holds about its
  # squeeze in lateral load at 10 N (10.5 N), 17 N at a 20 N squeeze, 23 N at 40 N
  # (tests/sim/test_sim_grip.py measures it).
  size: [0.10, 0.20, 0.15]   # x (squeeze axis), y, z (m)
  mass: 0.10                 # kg: 3 litres of ~30 kg/m^3 foam
  position_xy: [0.60, 0.0]   # centre on the desk; the pad meets its -x face at x = 0.55
  position_jitter: 0.01      # m, uniform in x and y per trial: nobody puts the box back exactly
  # Friction: Bullet multiplies the two bodies' coefficients; the box carries 1.0 so each pair's
  # coefficient is the other body's value (pad 1.0, palm 1.2, desk 0.4).
  lateral_friction: 1.0
  spinning_friction: 0.0     # Bullet multiplies these too, and pad / palm / desk carry none
  rolling_friction: 0.0
  # Sponge compliance as Bullet soft contact (per contact point; a face contact has ~4 points).
  # A palm-sized patch of soft foam (E ~ 30-60 kPa, 0.01 m^2, 0.10 m thick) is 3-6 kN/m;
  # 4 points x 1000 N/m = 4 kN/m lets a 10 N squeeze sink ~2.5 mm, so a pad tilted by a few
  # degrees on soft wrist gains still touches over a patch rather than along one edge.
  contact_stiffness: 1000.0  # N/m per contact point
  contact_damping: 40.0      # N s/m per point: well damped for the 0.10 kg box

pad:
  lateral_friction: 1.0      # foam-faced pad on sponge (foam on foam: 0.8-1.2)

robot:
  # home pose: pad 0.4 m in front of the base, 0.75 m up, already facing +x
  home_q: [0.0, -0.625, 0.0, -2.35, 0.0, 3.296, 0.0]
  # reflex thresholds on |tau_ext| (N m): libfranka's example collision thresholds (issue 3).
  # A config key so results can be reported across thresholds.
  reflex_thresholds: [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0]
  torque_limits: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
  estimator_cutoff_hz: 10.0

camera:
  # Front RGB camera (paper: RealSense D435 at the front, 640x480, resized to 224x224 for the
  # model). Small presets can lower width/height. Placed front-right, above the workbench,
  # looking at the box so robot, box, palm and all four directions are in view.
  width: 640
  height: 480
  eye: [1.15, -0.80, 1.05]
  target: [0.50, 0.05, 0.60]
  up: [0.0, 0.0, 1.0]
  fov_deg: 50.0
  near: 0.05
  far: 5.0
  renderer: auto             # auto: EGL plugin when it loads, else the tiny renderer | egl | tiny

task:
  lift_height: 0.15          # m, the "specified height" of the joint lift
  success_distance: 0.20     # m (paper)
  success_distance_forward: 0.15   # m (paper: less room toward the robot)
  wrong_direction_lateral: 0.10    # m sideways of the instructed line (half the success distance)
  wrong_direction_opposite: 0.05   # m against the instructed direction
  drop_fraction: 0.5         # drop: box centre fell more than half the lift height below lifted
  transport_onset_distance: 0.03   # m along the direction: DETERMINATION -> TRANSPORT label
  schedule:                  # the fixed script both partners know (s from trial start)
    approach_end_s: 3.0      # robot pad pressing the box side
    squeeze_start_s: 3.0     # partner closes in and presses (plus its own delay)
    lift_start_s: 4.0
    lift_end_s: 5.5          # robot's lift; the partner lifts with its own delay / duration

gains: high                  # env default K, D profile (sim.task.STIFFNESS_PROFILES, Table I)

expert:
  # The scripted demonstrator (sim/expert.py); see the reasoning there.
  pre_contact_gap: 0.04      # m: pad stops this far from the face before closing in
  press_depth: 0.004         # m: target inside the sponge face, a light press of its own
  settle_s: 0.3              # s after the lift before watching (the lift's transient)
  reaction_time_s: 0.25      # detection must hold this long before the expert commits
  detect_force: 2.0          # N: change of the estimated pad force that counts as a lead
                             # (tremor is < 0.5 N; the partner's lead is 6-21 N)
  baseline_time_constant_s: 0.5  # s: slow average of the force while waiting (tremor, drift)
  follow_deadband: 0.5       # N
  follow_admittance: 0.06    # m/s per N: the expert yields 6 cm/s for every newton of lead
  max_speed: 0.35            # m/s
  max_travel: {forward: 0.22, backward: 0.30, left: 0.30, right: 0.30}   # m, workspace
  wrong_distance: 0.30       # m the `wrong` policy drives opposite to the partner
  wrong_duration_s: 2.0
  # IK rest pose (null-space pull): the lifted pose in the arm's plane, j6 0.97 rad from its limit
  rest_q: [0.0, -0.15, 0.0, -2.125, 0.0, 3.546, 0.0]
