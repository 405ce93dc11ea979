# Partner population "v3_impatient" (issue 29's claim): partner v3 drawn from the impatient end of
# its patience axis (conf/human/v3.yaml gives the range's basis): it insists 0.3-0.8 s after the
# box stops following, about its own haptic reaction time. Fixed before any condition was
# evaluated on it; not tuned to make any condition look good.
defaults:
  - v3
  - _self_

name: v3_impatient

distributions:
  escalation_delay_s: [0.3, 0.8]      # s (v3: 0.3-2.0)
