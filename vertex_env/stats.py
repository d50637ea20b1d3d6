"""Confidence intervals: means (Student t or bootstrap), differences of means (paired or
Welch), success rates (Wilson). The one statistics module of the package.

Every function drops values that are None or not finite (a failed run, an empty measure) and
returns an ``Interval``: the estimate, the two bounds and the number of values used. With too
few values for an interval (fewer than 2; no trial for a rate) the bounds are NaN; with none at
all the estimate is NaN too. Quantiles come from ``scipy.stats``.
"""
from __future__ import annotations

import math
from collections import namedtuple

import numpy as np
from scipy import stats as _scipy_stats


class Interval(namedtuple("Interval", ["estimate", "low", "high", "n"])):
    """An estimate with its two-sided confidence interval ``[low, high]`` over ``n`` values."""

    __slots__ = ()

    @property
    def half_width(self) -> float:
        """Half the interval's width (the ``+-`` of a symmetric interval)."""
        return 0.5 * (self.high - self.low)

    def contains(self, value: float) -> bool:
        return bool(self.low <= value <= self.high)


def _finite(values) -> np.ndarray:
    return np.asarray([float(v) for v in values if v is not None and math.isfinite(float(v))],
                      dtype=np.float64)


def _check_confidence(confidence):
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must be in (0, 1), got {confidence}")


def student_t_quantile(p: float, df: float) -> float:
    """The ``p`` quantile of Student's t with ``df`` (possibly fractional) degrees of freedom."""
    if not df > 0:
        return float("nan")
    return float(_scipy_stats.t.ppf(p, df))


def _symmetric(estimate, half, n):
    return Interval(float(estimate), float(estimate - half), float(estimate + half), int(n))


def mean_ci(values, confidence: float = 0.95) -> Interval:
    """The mean with its Student-t confidence interval."""
    _check_confidence(confidence)
    x = _finite(values)
    n = len(x)
    if n == 0:
        return Interval(float("nan"), float("nan"), float("nan"), 0)
    if n == 1:
        return Interval(float(x[0]), float("nan"), float("nan"), 1)
    half = student_t_quantile(0.5 + 0.5 * confidence, n - 1) * x.std(ddof=1) / math.sqrt(n)
    return _symmetric(x.mean(), half, n)


def bootstrap_mean_ci(values, confidence: float = 0.95, n_resamples: int = 9999,
                      seed: int = 0, method: str = "BCa") -> Interval:
    """The mean with a bootstrap confidence interval (``scipy.stats.bootstrap``, seeded): for
    skewed measures where the t interval's symmetry is wrong. Equal values give a zero-width
    interval."""
    _check_confidence(confidence)
    x = _finite(values)
    n = len(x)
    if n < 2:
        return mean_ci(x, confidence)
    m = float(x.mean())
    if np.all(x == x[0]):
        return Interval(m, m, m, n)
    res = _scipy_stats.bootstrap((x,), np.mean, confidence_level=confidence,
                                 n_resamples=n_resamples, method=method,
                                 rng=np.random.default_rng(seed))
    ci = res.confidence_interval
    return Interval(m, float(ci.low), float(ci.high), n)


def paired_difference_ci(a, b, confidence: float = 0.95) -> Interval:
    """Mean of ``a_i - b_i`` over the pairs where both are finite (the same seeds under two
    settings), with its Student-t interval."""
    if len(a) != len(b):
        raise ValueError(f"paired samples need equal lengths, got {len(a)} and {len(b)}")
    d = [x - y for x, y in zip(a, b)
         if x is not None and y is not None and math.isfinite(x) and math.isfinite(y)]
    return mean_ci(d, confidence)


def welch_difference_ci(a, b, confidence: float = 0.95) -> Interval:
    """``mean(a) - mean(b)`` of two independent samples with Welch's interval (unequal
    variances, Welch-Satterthwaite degrees of freedom); ``n`` counts both samples. NaN bounds
    unless each sample has at least 2 values."""
    _check_confidence(confidence)
    x, y = _finite(a), _finite(b)
    if len(x) < 2 or len(y) < 2:
        diff = float(x.mean() - y.mean()) if len(x) and len(y) else float("nan")
        return Interval(diff, float("nan"), float("nan"), len(x) + len(y))
    vx, vy = x.var(ddof=1) / len(x), y.var(ddof=1) / len(y)
    diff = x.mean() - y.mean()
    se2 = vx + vy
    if se2 == 0:
        return _symmetric(diff, 0.0, len(x) + len(y))
    df = se2 ** 2 / (vx ** 2 / (len(x) - 1) + vy ** 2 / (len(y) - 1))
    half = student_t_quantile(0.5 + 0.5 * confidence, df) * math.sqrt(se2)
    return _symmetric(diff, half, len(x) + len(y))


def wilson_interval(successes: int, trials: int, confidence: float = 0.95) -> Interval:
    """A success rate ``successes / trials`` with its Wilson score interval (stays inside
    [0, 1] and is not degenerate at 0 or all successes, unlike the normal approximation)."""
    _check_confidence(confidence)
    if isinstance(successes, bool) or isinstance(trials, bool):
        raise ValueError("successes and trials must be counts, not booleans")
    k, n = int(successes), int(trials)
    if k != successes or n != trials or n < 0 or not 0 <= k <= n:
        raise ValueError(f"need whole counts 0 <= successes <= trials, got {successes}, {trials}")
    if n == 0:
        return Interval(float("nan"), float("nan"), float("nan"), 0)
    z = float(_scipy_stats.norm.ppf(0.5 + 0.5 * confidence))
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    # at k = 0 (k = n) the lower (upper) bound is exactly 0 (1); rounding would miss it
    low = 0.0 if k == 0 else max(0.0, centre - half)
    high = 1.0 if k == n else min(1.0, centre + half)
    return Interval(p, low, high, n)
