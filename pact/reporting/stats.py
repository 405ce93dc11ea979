"""Small statistics of the report: binomial confidence intervals and success counts."""

from __future__ import annotations

import math


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a binomial rate (z = 1.96: 95 %).

    (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n), with p = successes / n.
    Unlike the normal approximation it stays inside [0, 1] and is not zero-width at 0/n or n/n,
    which matters at the 5-15 trials per direction of the paper's protocol.
    """
    if trials < 1:
        raise ValueError(f"wilson_interval: trials must be >= 1, got {trials}")
    if not 0 <= successes <= trials:
        raise ValueError(f"wilson_interval: successes={successes} outside 0..{trials}")
    n = float(trials)
    p = successes / n
    denominator = 1.0 + z * z / n
    centre = (p + z * z / (2.0 * n)) / denominator
    half_width = z * math.sqrt(p * (1.0 - p) / n + z * z / (4.0 * n * n)) / denominator
    # Clamp rounding noise at the ends (0/n and n/n give exactly 0 and 1 in exact arithmetic).
    return max(0.0, centre - half_width), min(1.0, centre + half_width)


def intervals_overlap(a: tuple[float, float], b: tuple[float, float]) -> bool:
    return a[0] <= b[1] and b[0] <= a[1]


def format_interval(interval: tuple[float, float] | None, digits: int = 2) -> str:
    if interval is None:
        return "n/a"
    return f"[{interval[0]:.{digits}f}, {interval[1]:.{digits}f}]"
