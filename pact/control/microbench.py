"""Cost of one 500 Hz control tick: ``AdaptiveStiffness.tick()`` plus the joint impedance law.

    python -m pact.control.microbench [--ticks 20000]

Reports microseconds per tick while alpha is slewing (K, D recomputed every tick, the worst case)
and while it is settled (cached K, D), each with the impedance law
tau = K (q_d - q) - D qdot written plainly and with preallocated buffers. The budget is 2 ms
a tick; the goal for this part is <= 20 us.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from pact.common import paper
from pact.control.profiles import HIGH_D, HIGH_K, LOW_D, LOW_K
from pact.control.stiffness import AdaptiveStiffness


def impedance_torque(K, D, q_target, q, qdot):  # noqa: N803 (the paper's symbols)
    """Joint impedance law, (7,) each -> (7,)."""
    return K * (q_target - q) - D * qdot  # tau = K (q_d - q) - D qdot


def impedance_torque_into(K, D, q_target, q, qdot, out, scratch):  # noqa: N803
    """The same law without allocating: writes into ``out`` (7,), uses ``scratch`` (7,)."""
    np.subtract(q_target, q, out=out)
    np.multiply(K, out, out=out)
    np.multiply(D, qdot, out=scratch)
    np.subtract(out, scratch, out=out)
    return out


def _time_ticks(controller, ticks, slewing, law):
    rng = np.random.default_rng(0)
    q_target, q, qdot = rng.normal(size=(3, 7))
    out, scratch = np.empty(7), np.empty(7)
    controller.reset()
    controller.dalpha_max = 1e-7 if slewing else 0.5  # slewing: alpha moves on every tick
    controller.alpha_target = 0.0 if slewing else 1.0
    start = time.perf_counter()
    for _ in range(ticks):
        K, D = controller.tick()
        if law == "plain":
            impedance_torque(K, D, q_target, q, qdot)
        else:
            impedance_torque_into(K, D, q_target, q, qdot, out, scratch)
    return (time.perf_counter() - start) / ticks * 1e6


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=20000)
    args = parser.parse_args(argv)
    controller = AdaptiveStiffness(LOW_K, LOW_D, HIGH_K, HIGH_D, paper.SIGMA_MIN, paper.SIGMA_MAX)
    for slewing in (True, False):
        for law in ("plain", "preallocated"):
            _time_ticks(controller, 1000, slewing, law)  # warm-up
            best = min(_time_ticks(controller, args.ticks, slewing, law) for _ in range(3))
            state = "alpha slewing" if slewing else "alpha settled"
            print(f"{state:14s} impedance law {law:12s}: {best:6.2f} us per tick")


if __name__ == "__main__":
    main()
