# Partner population "v2_quick" (issue 17's timing sweep): partner model v2 whose timing is drawn
# from the brisk half of each of v2's own timing ranges, so the ambiguity window is short: a short
# pause, a lead that builds fast and is large, a quick carry. Every range is a half of v2's (its
# sources are in conf/human/v2.yaml and sim/human_config.py), so the demonstrations covered it.
# Fixed before any condition was evaluated on it; not tuned to make any condition look good.
defaults:
  - v2
  - _self_

name: v2_quick

distributions:
  pause_s: [1.0, 2.0]                 # s (v2: 1-3)
  lead_distance: [0.025, 0.035]       # m (v2: 0.015-0.035)
  transport_duration_s: [2.0, 3.0]    # s (v2: 2-4)

distributions_v2:
  lead_ramp_s: [0.3, 0.9]             # s (v2: 0.3-1.5)
