"""One 500 Hz control tick: ``AdaptiveStiffness.tick()`` plus the joint impedance law.

The timing loop is ``pact.control.microbench``'s (``python -m pact.control.microbench``); this
module repeats it to give a median and p90 over runs. Each run is ``ticks`` ticks; the figure is
microseconds per tick, in the worst case (alpha slewing: K, D re-blended every tick) and the
usual one (alpha settled: cached K, D). Goal: <= 20 us, 1 % of the 2 ms period.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from pact.benchmarks.timing import summarise, time_calls
from pact.common import paper
from pact.control import microbench
from pact.control.stiffness import AdaptiveStiffness, gain_controller_from_config


def adaptive_controller(controller_cfg: dict[str, Any] | None) -> AdaptiveStiffness:
    """The run's adaptive controller, or the paper's Table I one when the run uses fixed gains."""
    if controller_cfg is not None and controller_cfg.get("kind") == "adaptive":
        controller = gain_controller_from_config(controller_cfg)
        assert isinstance(controller, AdaptiveStiffness)
        return controller
    from pact.control.profiles import HIGH_D, HIGH_K, LOW_D, LOW_K

    return AdaptiveStiffness(LOW_K, LOW_D, HIGH_K, HIGH_D, paper.SIGMA_MIN, paper.SIGMA_MAX)


def bench_control(controller_cfg: dict[str, Any] | None, repeats: int, warmup: int,
                  ticks: int = 2000, num_samples: int = paper.NUM_SAMPLES,
                  chunk_size: int = paper.CHUNK_SIZE) -> dict[str, Any]:
    """us per tick for (slewing | settled) x (plain | preallocated) impedance law, and the cost
    of one ``observe`` (the per-inference update from M chunks (M, K+1, 7))."""
    controller = adaptive_controller(controller_cfg)
    dalpha_max = controller.dalpha_max
    cases: dict[str, Any] = {}
    for slewing in (True, False):
        for law in ("plain", "preallocated"):
            runs = [microbench._time_ticks(controller, ticks, slewing, law)
                    for _ in range(max(0, warmup) + repeats)][max(0, warmup):]
            name = f"{'slewing' if slewing else 'settled'}_{law}"
            cases[name] = summarise(runs, scale=1.0, unit="us")  # runs are already us per tick
    controller.dalpha_max = dalpha_max
    controller.reset()
    chunks = np.random.default_rng(0).normal(size=(num_samples, chunk_size, 7))
    observe = summarise(time_calls(lambda: controller.observe(chunks), repeats, warmup),
                        scale=1e6, unit="us")
    worst = max(c["median"] for c in cases.values())
    return {"ticks_per_run": ticks, "cases": cases, "worst_median_us": worst,
            "observe_per_inference": observe}
