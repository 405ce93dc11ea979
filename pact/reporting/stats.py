"""Small statistics of the report: binomial confidence intervals and success counts."""

from __future__ import annotations

from pact.common.results import wilson_interval

__all__ = ["format_interval", "intervals_overlap", "wilson_interval"]


def intervals_overlap(a: tuple[float, float], b: tuple[float, float]) -> bool:
    return a[0] <= b[1] and b[0] <= a[1]


def format_interval(interval: tuple[float, float] | None, digits: int = 2) -> str:
    if interval is None:
        return "n/a"
    return f"[{interval[0]:.{digits}f}, {interval[1]:.{digits}f}]"
