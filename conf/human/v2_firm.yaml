# Partner population "v2_firm" (issue 17's population sweep): partner model v2 with the firm
# population's force ranges (conf/human/firm.yaml gives who they are and each range's source:
# braced arm, firm grip, strong pushes, fast insisting). Patience is the least v2 allows (its
# floor is the loop's own latency, conf/human/v2.yaml): 1.0-1.3 s, the impatient end of v2's 1-2 s.
# Fixed before any condition was evaluated on it; not tuned to make any condition look good.
defaults:
  - v2
  - _self_

name: v2_firm

distributions:
  arm_stiffness: [500.0, 800.0]       # N/m (v2: 300-600)
  squeeze: [12.0, 20.0]               # N (v2: 8-14)
  squeeze_max: [38.0, 55.0]           # N (v2: 30-45)
  push_cap: [90.0, 160.0]             # N (v2: 60-120)
  escalation_rate: [20.0, 50.0]       # N/s (v2: 10-30)
  escalation_delay_s: [1.0, 1.3]      # s (v2: 1-2)
