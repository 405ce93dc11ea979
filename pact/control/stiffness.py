"""Gain controllers: adaptive stiffness from the action-deviation signal, and fixed gains.

Both share one interface, so the runtime loop does not care which condition it runs:

- ``observe(chunks) -> sigma_norm`` at each policy-inference event (7.5 Hz),
- ``tick() -> (K, D)`` at each low-level control step (500 Hz),
- ``fault()`` when an input or the policy output is unusable: the target drops to the low,
  compliant profile (a pHRI robot must become softer, never stiffer, when it is unsure),
- ``reset()`` before a new trial.

The gains are always a blend K = alpha K_H + (1 - alpha) K_L with alpha in [0, 1] moved by the
slew-rate limiter, so they stay between the two profiles and never jump, including on a fault
and on its recovery. ``AdaptiveStiffness`` sets the target alpha from sigma_norm (the paper);
``FixedGains`` keeps it at 1 (its fixed profile) except while a fault holds it at 0 (fail-safe).

Returned K, D arrays are read-only and recomputed only when alpha changes, so a caller may keep
them (e.g. in a trace) without copying, and a steady tick costs no allocation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from pact.common import paper
from pact.control.deviation import DEFAULT_EPS, SmoothedSignal
from pact.control.profiles import NUM_JOINTS
from pact.control.signals import ALPHA_MAPS, HysteresisBand, make_signal


def alpha_target_from_sigma(sigma_norm: float) -> float:
    """Blend target from the normalised signal: 1 = stiff (samples agree), 0 = compliant."""
    return 1.0 - sigma_norm  # alpha_hat = 1 - sigma_norm (controller.alpha_map=linear)


def slew_limit(alpha_prev: float, alpha_target: float, dalpha_max: float) -> float:
    """One low-level step of the slew-rate limiter toward ``alpha_target``."""
    # alpha_r = alpha_{r-1} + sgn(alpha_hat - alpha_{r-1}) min(|alpha_hat - alpha_{r-1}|, dalpha)
    delta = alpha_target - alpha_prev
    if abs(delta) <= dalpha_max:
        return alpha_target  # reached: return it exactly, so alpha settles instead of dithering
    return alpha_prev + math.copysign(dalpha_max, delta)


def stiffness_blend(alpha: float, high: np.ndarray, low: np.ndarray) -> np.ndarray:
    """Linear blend of two gain profiles (any shape, low <= high) -> a new array of that shape.

    Written as K_L + alpha (K_H - K_L): the same equation, but in floating point the result is
    never below K_L, and the minimum guards K_H against rounding, so "between the profiles"
    holds exactly for every alpha in [0, 1].
    """
    gains = low + alpha * (high - low)  # K_r = alpha_r K_H + (1 - alpha_r) K_L
    return np.minimum(gains, high, out=gains)


def _profile(value: Any, name: str) -> np.ndarray:
    array = np.array(value, dtype=np.float64)
    if array.shape != (NUM_JOINTS,):
        raise ValueError(f"{name}: expected {NUM_JOINTS} per-joint values, got shape {array.shape}")
    if not np.all(np.isfinite(array)) or np.any(array < 0):
        raise ValueError(f"{name}: gains must be finite and >= 0, got {array.tolist()}")
    return array


def _check_ordered(low: np.ndarray, high: np.ndarray, low_name: str, high_name: str) -> None:
    bad = np.flatnonzero(low > high)
    if bad.size:
        j = int(bad[0])
        raise ValueError(
            f"{low_name} must be <= {high_name} joint by joint; joint {j + 1}: "
            f"{low_name}={low[j]} > {high_name}={high[j]}"
        )


def _is_finite(chunks: np.ndarray, external_torque: np.ndarray | None = None) -> bool:
    return bool(np.all(np.isfinite(chunks))) and (
        external_torque is None or bool(np.all(np.isfinite(external_torque))))


class _SlewBlendedGains:
    """Gains K = alpha K_H + (1 - alpha) K_L with alpha slew-limited toward ``alpha_target``."""

    def __init__(
        self,
        k_low: np.ndarray,
        d_low: np.ndarray,
        k_high: np.ndarray,
        d_high: np.ndarray,
        dalpha_max: float,
        alpha0: float,
        names: tuple[str, str, str, str],
    ) -> None:
        self.k_low, self.d_low, self.k_high, self.d_high = (
            _profile(value, name) for value, name in zip((k_low, d_low, k_high, d_high), names)
        )
        _check_ordered(self.k_low, self.k_high, names[0], names[2])
        _check_ordered(self.d_low, self.d_high, names[1], names[3])
        if not (0.0 < dalpha_max <= 1.0):
            raise ValueError(f"dalpha_max={dalpha_max}: must be in (0, 1] per control step")
        if not (0.0 <= alpha0 <= 1.0):
            raise ValueError(f"alpha0={alpha0}: must be in [0, 1]")
        self.dalpha_max = float(dalpha_max)
        self.alpha0 = float(alpha0)
        self.alpha = self.alpha0
        self.alpha_target = self.alpha0
        # K and D stacked (2, 7), so one blend per alpha change serves both.
        self._low = np.stack([self.k_low, self.d_low])
        self._high = np.stack([self.k_high, self.d_high])
        self._gains_alpha = math.nan  # alpha the cached K, D were computed for
        self._stiffness, self._damping = self._blend()

    def reset(self) -> None:
        self.alpha = self.alpha0
        self.alpha_target = self.alpha0
        self._gains_alpha = math.nan

    def gains_at_reset(self) -> tuple[np.ndarray, np.ndarray]:
        """(K (7,), D (7,)) of the first tick after ``reset()``: alpha0's blend, the gains a
        robot's motion starts at so that the first tick is no step."""
        gains = stiffness_blend(self.alpha0, self._high, self._low)
        return gains[0].copy(), gains[1].copy()

    def fault(self) -> None:
        """Fail-safe: head for the low, compliant profile; the next valid observe recovers."""
        self.alpha_target = 0.0

    def tick(self) -> tuple[np.ndarray, np.ndarray]:
        """One 500 Hz control step -> (K (7,), D (7,)), read-only arrays."""
        self.alpha = slew_limit(self.alpha, self.alpha_target, self.dalpha_max)
        if self.alpha != self._gains_alpha:
            self._stiffness, self._damping = self._blend()
            self._gains_alpha = self.alpha
        return self._stiffness, self._damping

    def _blend(self) -> tuple[np.ndarray, np.ndarray]:
        gains = stiffness_blend(self.alpha, self._high, self._low)
        gains.setflags(write=False)  # a kept reference stays valid: the next blend is a new array
        return gains[0], gains[1]

    @property
    def gains(self) -> tuple[np.ndarray, np.ndarray]:
        """(K, D) for the current alpha without advancing the slew limiter."""
        if self.alpha != self._gains_alpha:
            return self._blend()
        return self._stiffness, self._damping


class _SignalGains(_SlewBlendedGains):
    """Slew-blended gains that also track a signal (``self.signal``, ``pact.control.signals``)."""

    signal: SmoothedSignal

    @property
    def sigma_ema(self) -> float:
        return self.signal.sigma_ema

    def reset(self) -> None:
        super().reset()
        self.signal.reset()


class AdaptiveStiffness(_SignalGains):
    """The paper's controller: stiff when the sampled chunks agree, compliant when they diverge.

    ``observe`` (one inference event, chunks (M, k+1, d_a) normalised, M >= 2, and the tau_ext
    (7,) it was inferred from): sigma_W -> EMA (initialised with the first sigma_W) ->
    sigma_norm -> alpha_target. Non-finite inputs set ``alpha_target`` to 0, return 1.0 and
    leave ``sigma_ema`` untouched. ``signal`` and ``alpha_map`` swap in another signal or map
    (``pact.control.signals``; the defaults are the paper's).
    """

    def __init__(
        self,
        k_low: np.ndarray,
        d_low: np.ndarray,
        k_high: np.ndarray,
        d_high: np.ndarray,
        sigma_min: float,
        sigma_max: float,
        gamma: float = paper.GAMMA,
        dalpha_max: float = paper.DALPHA_MAX,
        alpha0: float = paper.ALPHA0,
        w_start: float = paper.W_START,
        w_end: float = paper.W_END,
        eps: float = DEFAULT_EPS,
        signal: str = "action_deviation",
        alpha_map: str = "linear",
        hysteresis_low: float = 0.5,
    ) -> None:
        super().__init__(
            k_low, d_low, k_high, d_high, dalpha_max, alpha0,
            names=("k_low", "d_low", "k_high", "d_high"),
        )
        if sigma_min is None or sigma_max is None:
            raise ValueError("AdaptiveStiffness needs calibrated sigma_min and sigma_max")
        if alpha_map not in ALPHA_MAPS:
            raise ValueError(f"controller.alpha_map={alpha_map!r}: expected one of {ALPHA_MAPS}")
        self.signal = make_signal(signal, sigma_min, sigma_max, gamma, w_start, w_end, eps)
        self.alpha_map = alpha_map
        self._band = HysteresisBand(alpha0, hysteresis_low)

    def reset(self) -> None:
        super().reset()
        self._band.reset()

    def observe(self, chunks: np.ndarray, external_torque: np.ndarray | None = None) -> float:
        """One inference event -> sigma_norm in [0, 1] (1.0 for non-finite inputs)."""
        chunks = np.asarray(chunks, dtype=np.float64)
        if not _is_finite(chunks, external_torque):
            self.fault()
            return 1.0
        sigma_norm = self.signal.observe(chunks, external_torque)
        self.alpha_target = (alpha_target_from_sigma(sigma_norm) if self.alpha_map == "linear"
                             else self._band(sigma_norm))
        return sigma_norm


class FixedGains(_SignalGains):
    """Fixed K, D (the Ablation and FACTR conditions) with the same interface.

    ``observe`` never moves the gains away from (K, D); it only tracks the action-deviation signal
    for logging (NaN when M < 2, e.g. a deterministic policy, or without thresholds). On a fault
    (``fault()`` or non-finite chunks) the gains slew to the fail-safe ``k_low``/``d_low`` and
    come back by the slew limiter at the next valid ``observe``. Without ``k_low``/``d_low`` the
    fail-safe is (K, D) itself, i.e. a fault changes nothing.
    """

    def __init__(
        self,
        K: np.ndarray,  # noqa: N803 (the paper's symbols)
        D: np.ndarray,  # noqa: N803
        k_low: np.ndarray | None = None,
        d_low: np.ndarray | None = None,
        sigma_min: float | None = None,
        sigma_max: float | None = None,
        gamma: float = paper.GAMMA,
        dalpha_max: float = paper.DALPHA_MAX,
        w_start: float = paper.W_START,
        w_end: float = paper.W_END,
        eps: float = DEFAULT_EPS,
        signal: str = "action_deviation",
    ) -> None:
        if (k_low is None) != (d_low is None):
            raise ValueError("FixedGains: give both k_low and d_low (the fail-safe) or neither")
        super().__init__(
            K if k_low is None else k_low,
            D if d_low is None else d_low,
            K, D, dalpha_max, alpha0=1.0,
            names=("k_low", "d_low", "K", "D"),
        )
        self.signal = make_signal(signal, sigma_min, sigma_max, gamma, w_start, w_end, eps)

    def observe(self, chunks: np.ndarray, external_torque: np.ndarray | None = None) -> float:
        """One inference event -> sigma_norm for logging (NaN if it cannot be computed)."""
        chunks = np.asarray(chunks, dtype=np.float64)
        if not _is_finite(chunks, external_torque):
            self.fault()
            return 1.0
        self.alpha_target = 1.0  # valid output: back to (K, D), by the slew limiter
        if self.signal.name == "external_torque":  # logged (and calibrated) from the force
            return math.nan if external_torque is None else self.signal.observe(chunks,
                                                                                external_torque)
        if chunks.ndim == 3 and chunks.shape[0] >= 2:  # a spread needs M >= 2
            return self.signal.observe(chunks)
        return math.nan


class ScheduledGains(_SlewBlendedGains):
    """Gains blended between two profiles toward an alpha target that the caller sets.

    The blend, the slew limit and the fail-safe are the adaptive controller's; only the source of
    alpha_target differs: a schedule or an oracle (the mechanism gate's phase oracle sets 0 while
    the partner's direction is being determined and 1 otherwise) instead of the sampled spread.
    """

    def __init__(self, k_low: np.ndarray, d_low: np.ndarray, k_high: np.ndarray,
                 d_high: np.ndarray, dalpha_max: float = paper.DALPHA_MAX,
                 alpha0: float = paper.ALPHA0) -> None:
        super().__init__(k_low, d_low, k_high, d_high, dalpha_max, alpha0,
                         names=("k_low", "d_low", "k_high", "d_high"))

    def set_alpha_target(self, alpha_target: float) -> None:
        if not 0.0 <= alpha_target <= 1.0:
            raise ValueError(f"alpha_target={alpha_target}: must be in [0, 1]")
        self.alpha_target = float(alpha_target)


GainController = AdaptiveStiffness | FixedGains

_COMMON_KEYS = ("gamma", "dalpha_max", "w_start", "w_end", "eps")


def _section(cfg: Mapping[str, Any], key: str) -> tuple[np.ndarray, np.ndarray]:
    if key not in cfg or not isinstance(cfg[key], Mapping):
        raise ValueError(f"controller.{key}: missing, expected a profile with keys k and d")
    profile = cfg[key]
    for sub in ("k", "d"):
        if sub not in profile:
            raise ValueError(f"controller.{key}.{sub}: missing")
    return _profile(profile["k"], f"controller.{key}.k"), _profile(
        profile["d"], f"controller.{key}.d"
    )


def _number(cfg: Mapping[str, Any], key: str) -> float:
    if key not in cfg:
        raise ValueError(f"controller.{key}: missing")
    try:
        return float(cfg[key])
    except (TypeError, ValueError):
        raise ValueError(f"controller.{key}={cfg[key]!r}: expected a number") from None


def gain_controller_from_config(
    cfg: Mapping[str, Any],
    sigma_min: float | None = None,
    sigma_max: float | None = None,
) -> AdaptiveStiffness | FixedGains:
    """Build the controller a ``conf/controller/*.yaml`` describes (a plain, resolved mapping).

    ``sigma_min`` / ``sigma_max`` (from calibration.json) override the YAML defaults.
    """
    kind = cfg.get("kind")
    common = {key: _number(cfg, key) for key in _COMMON_KEYS}
    common["signal"] = str(cfg.get("signal", "action_deviation"))
    s_min = sigma_min if sigma_min is not None else cfg.get("sigma_min")
    s_max = sigma_max if sigma_max is not None else cfg.get("sigma_max")
    if kind == "adaptive":
        k_low, d_low = _section(cfg, "low")
        k_high, d_high = _section(cfg, "high")
        if s_min is None or s_max is None:
            raise ValueError("controller.sigma_min / sigma_max: missing (adaptive needs both)")
        return AdaptiveStiffness(
            k_low, d_low, k_high, d_high, float(s_min), float(s_max),
            alpha0=_number(cfg, "alpha0"), alpha_map=str(cfg.get("alpha_map", "linear")),
            hysteresis_low=float(cfg.get("hysteresis_low", 0.5)), **common,
        )
    if kind == "fixed":
        k_fixed, d_fixed = _section(cfg, "gains")
        k_low, d_low = _section(cfg, "fail_safe") if cfg.get("fail_safe") is not None else (
            None, None)
        return FixedGains(
            k_fixed, d_fixed, k_low, d_low,
            None if s_min is None else float(s_min), None if s_max is None else float(s_max),
            **common,
        )
    raise ValueError(f"controller.kind={kind!r}: expected 'adaptive' or 'fixed'")
