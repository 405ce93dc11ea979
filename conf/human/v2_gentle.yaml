# Partner population "v2_gentle" (issue 17's population sweep): partner model v2 with the gentle
# population's force ranges (conf/human/gentle.yaml gives who they are and each range's source:
# relaxed arm, lighter press, weaker pushes, slow insisting). Patience keeps gentle's relation to
# its base (v1 0.5-1.0 s -> gentle 0.8-1.5 s, about 1.5x): v2's 1-2 s -> 1.5-3 s. Fixed before any
# condition was evaluated on it; not tuned to make any condition look good.
defaults:
  - v2
  - _self_

name: v2_gentle

distributions:
  arm_stiffness: [200.0, 400.0]       # N/m (v2: 300-600)
  squeeze: [6.0, 10.0]                # N (v2: 8-14)
  squeeze_max: [22.0, 35.0]           # N (v2: 30-45)
  push_cap: [40.0, 80.0]              # N (v2: 60-120)
  escalation_rate: [5.0, 15.0]        # N/s (v2: 10-30)
  escalation_delay_s: [1.5, 3.0]      # s (v2: 1-2)
