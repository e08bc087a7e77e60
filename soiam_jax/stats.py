"""Intervals for reporting results over seeds: Wilson for rates, Student's t for means."""

from __future__ import annotations

import math

import numpy as np

Z95 = 1.959963984540054


def wilson(successes: int, trials: int, z: float = Z95) -> tuple[float, float, float]:
    """(rate, low, high): the Wilson score interval of a binomial rate, which stays inside
    [0, 1] and is sensible at 0 % and 100 % (unlike the normal interval)."""
    if trials <= 0:
        return math.nan, math.nan, math.nan
    p = successes / trials
    centre = (p + z * z / (2 * trials)) / (1 + z * z / trials)
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / (1 + z * z / trials)
    return p, max(0.0, centre - half), min(1.0, centre + half)


def mean_interval(values, level: float = 0.95, bounds: tuple[float, float] | None = None) -> tuple[float, float, float]:
    """(mean, low, high): the mean over seeds ± Student's t × its standard error (NaNs
    ignored). Over a few seeds the normal z understates the spread (2 seeds: t = 12.7
    against z = 1.96). `bounds` (lo, hi) clips the interval of a bounded measure (SPL, a
    precision: [0, 1]; a count: [0, inf))."""
    from scipy.stats import t as student

    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return math.nan, math.nan, math.nan
    mean = float(x.mean())
    half = float(student.ppf(0.5 + level / 2, x.size - 1)) * float(x.std(ddof=1)) / math.sqrt(x.size) if x.size > 1 else 0.0
    low, high = mean - half, mean + half
    if bounds is not None:
        low, high = max(low, bounds[0]), min(high, bounds[1])
    return mean, low, high
