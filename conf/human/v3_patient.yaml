# Partner population "v3_patient" (issue 29's claim): partner v3 drawn from the patient end of its
# patience axis and a little past it (conf/human/v3.yaml gives the range's basis): it waits
# 1.5-3 s before insisting (v2_gentle's patience). Fixed before any condition was evaluated on it;
# not tuned to make any condition look good.
defaults:
  - v3
  - _self_

name: v3_patient

distributions:
  escalation_delay_s: [1.5, 3.0]      # s (v3: 0.3-2.0)
