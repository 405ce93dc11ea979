# Human partner model v3 (harness v3, issue 29): partner v2 who holds the box at its target, whose
# grip answers an unexpected load with a human latency, and whose patience is a population axis
# taken from the human side, not from the robot's loop. Only what differs from v2 is here; each
# value's source is beside its field in sim/human_config.py. Fixed before any learned policy was
# evaluated on v3; not tuned to make any condition look good.
defaults:
  - v2
  - _self_

name: v3

hand:
  # Insists on where it means the box to be, read from where the box is now, in any direction a
  # palm can push: during its plan (lagging, or drifting off the line) and after it (the box
  # more than hand.hold_tolerance = 3 cm from the plan's end point). v2 stopped insisting once the
  # box had reached the success distance, so a robot pulling the box away met only the spring.
  escalation_limits: hold_target
  # The grip follows the palm's tangential load 75 ms late (responses to unexpected load
  # changes start after 60-90 ms: Johansson & Westling 1988; Cole & Abbs 1988). v2: at once.
  grip_latency_s: 0.075

distributions:
  # s of patience before the partner pushes harder on a box that does not follow. v2's 1-2 s was
  # set from the learned loop's own latency (a partner shaped around the robot). v3 takes the
  # range from the partner's side: from its own haptic reaction time (0.3 s: 0.15-0.3 s to feel
  # that the box does not move and respond; the least patient partner insists at once) to 2 s, a
  # partner who gives a follower a moment, v2's upper end. An estimate: we know of no measurement
  # of how long a human leader waits before insisting. Populations along this axis:
  # conf/human/v3_impatient.yaml, v3_patient.yaml.
  escalation_delay_s: [0.3, 2.0]
