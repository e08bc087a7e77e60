"""Reporting intervals against textbook values: Student's t for means over a few seeds
(t quantiles from printed tables), clipped to a measure's range, and Wilson for rates."""

import math

import numpy as np
import pytest

from soiam_jax import stats

T975 = {1: 12.7062, 3: 3.1824, 29: 2.0452}  # two-sided 95 % quantiles of Student's t, by degrees of freedom


@pytest.mark.parametrize("n", sorted(k + 1 for k in T975))
def test_mean_interval_is_students_t_over_the_seeds(n):
    x = np.linspace(0.2, 0.8, n) ** 2
    mean, low, high = stats.mean_interval(x.tolist())
    half = T975[n - 1] * x.std(ddof=1) / math.sqrt(n)
    assert mean == pytest.approx(x.mean()) and (low, high) == pytest.approx((x.mean() - half, x.mean() + half), rel=1e-4)


def test_two_seeds_give_the_wide_interval_that_two_seeds_deserve_and_bounds_clip_it():
    """SPL 0.722 and 0.733 over 2 seeds: the normal interval would be [0.722, 0.733]; t gives
    ± 0.07. A precision near 1 is clipped at 1, a count at 0, and NaNs are left out."""
    mean, low, high = stats.mean_interval([0.722, 0.733])
    assert high - low == pytest.approx(2 * 12.7062 * 0.0055, rel=1e-3)
    assert stats.mean_interval([0.99, 1.0, 1.0, float("nan")], bounds=(0.0, 1.0))[2] == 1.0
    assert stats.mean_interval([0.0, 0.0, 3.0], bounds=(0.0, math.inf))[1] == 0.0
    assert stats.mean_interval([0.5]) == (0.5, 0.5, 0.5)
    assert all(math.isnan(v) for v in stats.mean_interval([float("nan")]))


def test_wilson_matches_the_textbook_interval():
    rate, low, high = stats.wilson(5, 10)
    assert rate == 0.5 and (low, high) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert stats.wilson(0, 10)[1] == 0.0 and stats.wilson(10, 10)[2] == pytest.approx(1.0)
