"""The signal behind alpha, pluggable (issue 17): what the gain controller listens to.

Every signal is a ``pact.control.deviation.SmoothedSignal``: one raw value per inference event
(7.5 Hz), the paper's EMA (gamma), min-max scaling between calibrated thresholds, and the same
slew-limited blend of the low / high profiles downstream (``pact.control.stiffness``). Only the
raw value differs:

- ``action_deviation`` (the paper): sigma_W of the M chunks the policy sampled, or of the N
  chunks of an ensemble's members (``pact.model.ensemble``), which is how ensemble disagreement
  plugs in without a signal of its own;
- ``external_torque`` (the classic pHRI heuristic): ||tau_ext||_2 (N m) of the observation the
  inference ran on; a large interaction force means the partner pushes, so the robot yields.

and how alpha follows the normalised signal (``controller.alpha_map``):

- ``linear`` (the paper): alpha_target = 1 - sigma_norm
  (``pact.control.stiffness.alpha_target_from_sigma``);
- ``hysteresis``: compliant (0) once sigma_EMA reaches sigma_max, stiff (1) once sigma_norm falls
  to ``controller.hysteresis_low`` (0.5), unchanged in between, so a force hovering near one
  threshold does not chatter.

Plain NumPy; the thresholds come from ``pact.calibrate`` (the same closed-loop procedure and
seeds for every signal).
"""

from __future__ import annotations

import math

import numpy as np

from pact.common import paper
from pact.control.deviation import DEFAULT_EPS, ActionDeviationSignal, SmoothedSignal
from pact.control.profiles import NUM_JOINTS

SIGNAL_KINDS = ("action_deviation", "external_torque")
ALPHA_MAPS = ("linear", "hysteresis")


class ExternalTorqueSignal(SmoothedSignal):
    """||tau_ext||_2 (N m) at each inference event, EMA-smoothed and min-max scaled."""

    name = "external_torque"

    def raw(self, chunks: np.ndarray, external_torque: np.ndarray | None) -> float:
        if external_torque is None:
            raise ValueError("the external_torque signal needs the inference's tau_ext (7,)")
        torque = np.asarray(external_torque, dtype=np.float64)
        if torque.shape != (NUM_JOINTS,):
            raise ValueError(f"external_torque: expected ({NUM_JOINTS},), got {torque.shape}")
        return float(np.linalg.norm(torque))


def make_signal(kind: str, sigma_min: float | None, sigma_max: float | None,
                gamma: float = paper.GAMMA, w_start: float = paper.W_START,
                w_end: float = paper.W_END, eps: float = DEFAULT_EPS) -> SmoothedSignal:
    """The signal ``controller.signal`` names, with its thresholds and the paper's EMA."""
    if kind == "action_deviation":
        return ActionDeviationSignal(sigma_min, sigma_max, gamma, w_start, w_end, eps)
    if kind == "external_torque":
        return ExternalTorqueSignal(sigma_min, sigma_max, gamma)
    raise ValueError(f"controller.signal={kind!r}: expected one of {SIGNAL_KINDS}")


class HysteresisBand:
    """alpha_target 0 once sigma_norm reaches 1 (sigma_EMA at sigma_max), 1 once it falls to
    ``low`` (in sigma_norm units), the last target in between.

    The lower edge is not sigma_min itself: for a zeroed tau_ext the paper's rule puts sigma_min
    at the first event's value (about 0, before any contact), which the force never returns to
    while the box is held, so a band from sigma_min to sigma_max would never turn stiff again.
    """

    def __init__(self, alpha0: float = 1.0, low: float = 0.5) -> None:
        if not 0.0 <= low < 1.0:
            raise ValueError(f"controller.hysteresis_low={low}: must be in [0, 1)")
        self.alpha0 = float(alpha0)
        self.low = float(low)
        self.state = self.alpha0

    def reset(self) -> None:
        self.state = self.alpha0

    def __call__(self, sigma_norm: float) -> float:
        if math.isnan(sigma_norm):
            return self.state
        if sigma_norm >= 1.0:
            self.state = 0.0
        elif sigma_norm <= self.low:
            self.state = 1.0
        return self.state
