# @package _global_
# The paper's whole inference period as the loop's latency (issue 41): M = 10 at paper size ran
# once every 133 ms (7.5 Hz), so an answer could be that old when it was used.
# ceil((0.133 + 0.033) s x 30 Hz) = 5 steps. `+latency=inference_period`.
eval:
  inference_latency_s: 0.133
