"""The high-passed external torque: tau_ext minus a slow causal baseline (issue 15, cause 2).

A memoryless policy sees one tau_ext sample. The partner's lead changes the pad force by a few
newtons, less than the spread of the squeeze level across partners (7-11 N), so from one sample
the lead and a firmer squeeze look alike. The expert separates them with a slow force baseline
(sim.expert: Delta F = F - F_baseline). ``model.torque_change_token`` gives the policy the same
kind of cue in joint space, as an extra encoder token::

    b_{-1} = tau_0
    c_n    = tau_n - b_{n-1}                   (the torque change the policy sees at step n)
    b_n    = b_{n-1} + a (tau_n - b_{n-1}),    a = dt / (T + dt)

at the 30 Hz observation rate (dt = 1/30 s), the same first-order filter as the expert's
baseline. T = 1 s (``TIME_CONSTANT_S``), from the partner model rather than tuned: the lead
builds over 0.3-1.5 s (conf/human/v2.yaml, lead_ramp_s), and a ramp of duration T_r keeps a
fraction (T / T_r)(1 - exp(-T_r / T)) of its size through the filter: 0.86 for the quickest
ramp and 0.52 for the slowest; the shortest pause (1 s) lets the lift's transient decay to
exp(-1) before the lead. A longer T would keep more of a slow lead and more of the lift too.

The same function serves training (``torque_change``, over a recorded episode) and the loop
(``TorqueChangeFilter``, one step at a time), so the two cannot drift apart. Plain NumPy.
"""

from __future__ import annotations

import numpy as np

from pact.common import paper

TIME_CONSTANT_S = 1.0  # T of the baseline (module docstring)
STEP_S = 1.0 / paper.OBS_HZ  # the observation step the filter runs at


def smoothing_factor(time_constant_s: float = TIME_CONSTANT_S, step_s: float = STEP_S) -> float:
    """a = dt / (T + dt): the baseline's weight on each new sample."""
    if not (time_constant_s > 0 and step_s > 0):
        raise ValueError(f"time_constant_s={time_constant_s} and step_s={step_s} must be > 0")
    return step_s / (time_constant_s + step_s)


def torque_change(torques: np.ndarray, time_constant_s: float = TIME_CONSTANT_S,
                  step_s: float = STEP_S) -> np.ndarray:
    """(T, d) tau_ext of one episode, from its first step -> (T, d) c_n (module docstring)."""
    torques = np.asarray(torques, dtype=np.float64)
    if torques.ndim != 2 or len(torques) == 0:
        raise ValueError(f"torque_change: expected torques (T, d) with T >= 1, got "
                         f"{torques.shape}")
    filt = TorqueChangeFilter(time_constant_s, step_s)
    return np.stack([filt.update(tau) for tau in torques])


class TorqueChangeFilter:
    """The loop's side of ``torque_change``: ``update(tau (d,)) -> c_n (d,)``, one per step."""

    def __init__(self, time_constant_s: float = TIME_CONSTANT_S, step_s: float = STEP_S) -> None:
        self.a = smoothing_factor(time_constant_s, step_s)
        self.baseline: np.ndarray | None = None

    def reset(self) -> None:
        """A new trial: the next sample starts the baseline."""
        self.baseline = None

    def update(self, torque: np.ndarray) -> np.ndarray:
        """Take step n's finite tau_ext; return c_n = tau_n - b_{n-1} and advance b."""
        tau = np.asarray(torque, dtype=np.float64)
        if not np.all(np.isfinite(tau)):
            raise ValueError(f"TorqueChangeFilter.update: non-finite torque {tau}")
        if self.baseline is None:
            self.baseline = tau.copy()
        change = tau - self.baseline
        self.baseline = self.baseline + self.a * change
        return change
