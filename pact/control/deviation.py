"""The action-deviation signal: how much M sampled action chunks disagree (paper Sec. III-D).

Pipeline, one function per equation: chunks (M, k+1, d_a) -> ``per_offset_sigma`` (k+1,) ->
``weighted_sigma`` (scalar sigma_W) -> ``ema_update`` (sigma_EMA) -> ``min_max_normalise``
(sigma_norm in [0, 1]). ``ActionDeviationSignal`` holds the EMA state between inference events
(its base, ``SmoothedSignal``, is what every signal behind alpha shares: ``pact.control.signals``);
``calibrate_thresholds`` turns offline sigma_EMA traces into (sigma_min, sigma_max).

Every chunk is in the *normalised* action space (z-scored per action dimension), as the paper says.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from pact.common import paper

DEFAULT_EPS = 1e-8


def _check_chunks(chunks: np.ndarray) -> np.ndarray:
    chunks = np.asarray(chunks, dtype=np.float64)
    if chunks.ndim != 3:
        raise ValueError(f"chunks must have shape (M, k+1, d_a), got shape {chunks.shape}")
    if chunks.shape[0] < 2:
        raise ValueError(
            f"chunks has M={chunks.shape[0]} sample(s): the sample variance needs M >= 2"
        )
    if chunks.shape[1] < 1 or chunks.shape[2] < 1:
        raise ValueError(f"chunks must have k+1 >= 1 offsets and d_a >= 1, got {chunks.shape}")
    return chunks


def per_offset_sigma(chunks: np.ndarray, eps: float = DEFAULT_EPS) -> np.ndarray:
    """Aggregate action-deviation magnitude per chunk offset.

    chunks (M, k+1, d_a) -> sigma (k+1,). Bessel-corrected: the sum over action dimensions of the
    unbiased per-dimension sample variances, then a square root with ``eps`` inside.
    """
    chunks = _check_chunks(chunks)
    num_samples = chunks.shape[0]
    deviation = chunks - chunks.mean(axis=0, keepdims=True)  # q^i - q_bar, (M, k+1, d_a)
    # sigma^2 = sum_i ||q^i - q_bar||^2 / (M - 1)
    variance = np.einsum("mkd,mkd->k", deviation, deviation) / (num_samples - 1)
    return np.sqrt(variance + eps)  # sigma = sqrt(sigma^2 + eps)


def offset_weights(num_offsets: int, w_start: float = paper.W_START,
                   w_end: float = paper.W_END) -> np.ndarray:
    """Linear weights over chunk offsets kappa = 0..k, (k+1,)."""
    if num_offsets < 1:
        raise ValueError(f"num_offsets must be >= 1, got {num_offsets}")
    if num_offsets == 1:
        return np.ones(1)  # k = 0: a single offset, whose weight cancels in the weighted mean
    kappa = np.arange(num_offsets, dtype=np.float64)
    k = num_offsets - 1
    return w_start + (w_end - w_start) * kappa / k  # w_kappa = w_s + (w_e - w_s) kappa / k


def weighted_sigma(
    chunks: np.ndarray, w_start: float = paper.W_START, w_end: float = paper.W_END,
    eps: float = DEFAULT_EPS,
) -> float:
    """Temporally weighted action-deviation signal sigma_W, chunks (M, k+1, d_a) -> scalar."""
    if min(w_start, w_end) < 0 or w_start + w_end <= 0:
        raise ValueError(f"w_start={w_start}, w_end={w_end}: must be >= 0 and not both 0")
    sigma = per_offset_sigma(chunks, eps)
    weights = offset_weights(sigma.shape[0], w_start, w_end)
    return float(weights @ sigma / weights.sum())  # sigma_W = sum_k w_k sigma_k / sum_k w_k


def ema_update(sigma_ema_prev: float, sigma_w: float, gamma: float) -> float:
    """Exponential moving average of the weighted signal, one inference event."""
    return (1.0 - gamma) * sigma_ema_prev + gamma * sigma_w  # s_EMA = (1-g) s_EMA' + g s_W


def min_max_normalise(sigma_ema: float, sigma_min: float, sigma_max: float) -> float:
    """Scale sigma_EMA to [0, 1] between the calibrated thresholds."""
    scaled = (sigma_ema - sigma_min) / (sigma_max - sigma_min)
    return min(max(scaled, 0.0), 1.0)  # sigma_norm = clip((s - s_min)/(s_max - s_min), 0, 1)


def check_thresholds(sigma_min: float, sigma_max: float) -> None:
    """Reject thresholds that would make ``min_max_normalise`` meaningless."""
    for name, value in (("sigma_min", sigma_min), ("sigma_max", sigma_max)):
        if not math.isfinite(value):
            raise ValueError(f"{name}={value}: must be finite")
    if sigma_max <= sigma_min:
        raise ValueError(f"sigma_max={sigma_max} must be greater than sigma_min={sigma_min}")


class SmoothedSignal:
    """A scalar signal behind alpha, EMA-smoothed across inference events and min-max scaled.

    Subclasses say what the raw value of one event is (``raw``): the spread of the sampled chunks
    (``ActionDeviationSignal``, the paper) or a cheaper one (``pact.control.signals``). The EMA
    starts from the first event's raw value (sigma_0,EMA = sigma_0,W, as the paper says).
    ``sigma_min`` / ``sigma_max`` may be None (no calibration yet, e.g. while calibrating):
    ``observe`` then still tracks ``sigma_ema`` but reports sigma_norm as NaN.
    """

    name = "signal"

    def __init__(self, sigma_min: float | None = None, sigma_max: float | None = None,
                 gamma: float = paper.GAMMA) -> None:
        if (sigma_min is None) != (sigma_max is None):
            raise ValueError(
                f"give both sigma_min and sigma_max or neither: sigma_min={sigma_min}, "
                f"sigma_max={sigma_max}"
            )
        if sigma_min is not None and sigma_max is not None:
            check_thresholds(float(sigma_min), float(sigma_max))
        if not (0.0 < gamma <= 1.0):
            raise ValueError(f"gamma={gamma}: the EMA smoothing factor must be in (0, 1]")
        self.sigma_min = None if sigma_min is None else float(sigma_min)
        self.sigma_max = None if sigma_max is None else float(sigma_max)
        self.gamma = float(gamma)
        self.sigma_ema = math.nan  # NaN until the first valid inference event
        self.sigma_w = math.nan  # the latest event's raw value

    def raw(self, chunks: np.ndarray, external_torque: np.ndarray | None) -> float:
        raise NotImplementedError

    def reset(self) -> None:
        """Forget the EMA (a new trial starts from its own first event)."""
        self.sigma_ema = math.nan
        self.sigma_w = math.nan

    def observe(self, chunks: np.ndarray, external_torque: np.ndarray | None = None) -> float:
        """One inference event: its chunks (M, k+1, d_a) and the torque (7,) it was inferred
        from, both finite -> sigma_norm (NaN if uncalibrated)."""
        value = self.raw(chunks, external_torque)
        self.sigma_w = value
        if math.isnan(self.sigma_ema):
            self.sigma_ema = value  # sigma_0,EMA = sigma_0,W
        else:
            self.sigma_ema = ema_update(self.sigma_ema, value, self.gamma)
        return self.sigma_norm

    @property
    def sigma_norm(self) -> float:
        """The current normalised signal in [0, 1]; NaN before any event or without thresholds."""
        if self.sigma_min is None or self.sigma_max is None or math.isnan(self.sigma_ema):
            return math.nan
        return min_max_normalise(self.sigma_ema, self.sigma_min, self.sigma_max)


class ActionDeviationSignal(SmoothedSignal):
    """The paper's signal: sigma_W of the M sampled chunks, EMA-smoothed (``SmoothedSignal``)."""

    name = "action_deviation"

    def __init__(
        self,
        sigma_min: float | None = None,
        sigma_max: float | None = None,
        gamma: float = paper.GAMMA,
        w_start: float = paper.W_START,
        w_end: float = paper.W_END,
        eps: float = DEFAULT_EPS,
    ) -> None:
        super().__init__(sigma_min, sigma_max, gamma)
        if not (math.isfinite(w_start) and math.isfinite(w_end)) or min(w_start, w_end) < 0:
            raise ValueError(f"w_start={w_start}, w_end={w_end}: must be finite and >= 0")
        if w_start + w_end <= 0:
            raise ValueError("w_start and w_end cannot both be 0")
        if not (eps > 0 and math.isfinite(eps)):
            raise ValueError(f"eps={eps}: must be a small positive number")
        self.w_start = float(w_start)
        self.w_end = float(w_end)
        self.eps = float(eps)

    def raw(self, chunks: np.ndarray, external_torque: np.ndarray | None = None) -> float:
        return weighted_sigma(chunks, self.w_start, self.w_end, self.eps)

    def update(self, chunks: np.ndarray) -> float:
        """One inference event, chunks (M, k+1, d_a) finite -> sigma_norm (NaN if uncalibrated)."""
        return self.observe(chunks)


def calibrate_thresholds(
    traces: Sequence[Sequence[float] | np.ndarray],
    min_margin: float = 0.10,
    max_margin: float = 0.40,
) -> tuple[float, float]:
    """(sigma_min, sigma_max) from per-trial sigma_EMA traces of the offline validation runs.

    sigma_min = mean of per-trial minima x (1 - min_margin),
    sigma_max = mean of per-trial maxima x (1 - max_margin).
    """
    for name, margin in (("min_margin", min_margin), ("max_margin", max_margin)):
        if not (0.0 <= margin < 1.0):
            raise ValueError(f"{name}={margin}: must be in [0, 1)")
    if len(traces) == 0:
        raise ValueError("calibrate_thresholds: no traces given (need at least one trial)")
    minima, maxima = [], []
    for index, trace in enumerate(traces):
        values = np.asarray(trace, dtype=np.float64)
        if values.ndim != 1 or values.size == 0:
            raise ValueError(
                f"trace {index}: expected a non-empty 1-D sigma_EMA series, got shape "
                f"{values.shape}"
            )
        if not np.all(np.isfinite(values)):
            bad = int(np.flatnonzero(~np.isfinite(values))[0])
            raise ValueError(f"trace {index}: non-finite value {values[bad]} at position {bad}")
        minima.append(values.min())
        maxima.append(values.max())
    sigma_min = float(np.mean(minima)) * (1.0 - min_margin)
    sigma_max = float(np.mean(maxima)) * (1.0 - max_margin)
    if sigma_max <= sigma_min:
        raise ValueError(
            f"calibration gives sigma_max={sigma_max:.6g} <= sigma_min={sigma_min:.6g} "
            f"(mean minimum {np.mean(minima):.6g}, mean maximum {np.mean(maxima):.6g}, "
            f"margins {min_margin}/{max_margin}): the traces barely vary, so the signal "
            "cannot separate ambiguous from unambiguous moments"
        )
    return sigma_min, sigma_max
