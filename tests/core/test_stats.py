"""vertex_env.stats against textbook values and scipy's own tests."""
import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from vertex_env import stats


def test_student_t_quantiles_are_the_table_values():
    # two-sided 95% points of Student's t (any statistics table)
    for df, t in ((1, 12.7062), (3, 3.1824), (5, 2.5706), (30, 2.0423), (1000, 1.9623)):
        assert stats.student_t_quantile(0.975, df) == pytest.approx(t, abs=1e-4)
    assert math.isnan(stats.student_t_quantile(0.975, 0))


def test_mean_ci_is_the_student_t_interval():
    iv = stats.mean_ci([1.0, 2.0, 4.0, 7.0, float("nan"), None])
    half = 3.182446 * math.sqrt(7.0) / 2.0  # t_{0.975, 3} s / sqrt(n), s^2 = 21 / 3
    assert iv.n == 4 and iv.estimate == 3.5
    assert iv.half_width == pytest.approx(half, rel=1e-6)
    assert iv.low == pytest.approx(3.5 - half) and iv.high == pytest.approx(3.5 + half)
    assert iv.contains(3.5) and not iv.contains(3.5 + 1.01 * half)
    ninety = stats.mean_ci([1.0, 2.0, 4.0, 7.0], confidence=0.9)
    assert ninety.half_width == pytest.approx(2.353363 * math.sqrt(7.0) / 2.0, rel=1e-6)
    one = stats.mean_ci([2.0])
    assert one.estimate == 2.0 and math.isnan(one.low) and one.n == 1
    none = stats.mean_ci([])
    assert math.isnan(none.estimate) and none.n == 0
    with pytest.raises(ValueError, match="confidence"):
        stats.mean_ci([1.0, 2.0], confidence=95)


def test_welch_matches_scipy_ttest():
    rng = np.random.default_rng(1)
    a, b = rng.normal(1.0, 1.0, 7), rng.normal(0.2, 3.0, 11)
    iv = stats.welch_difference_ci(a, b)
    ref = scipy_stats.ttest_ind(a, b, equal_var=False).confidence_interval(0.95)
    assert iv.estimate == pytest.approx(a.mean() - b.mean(), rel=1e-12)
    assert (iv.low, iv.high) == pytest.approx((ref.low, ref.high), rel=1e-9)
    assert iv.n == 18
    same = stats.welch_difference_ci([1.0, 1.0], [1.0, 1.0])
    assert same.estimate == 0.0 and same.half_width == 0.0
    assert math.isnan(stats.welch_difference_ci([1.0], [1.0, 2.0]).low)


def test_paired_difference_uses_the_pairs():
    a = [1.0, 2.0, 3.0, 4.0, float("nan")]
    b = [0.5, 1.9, 2.5, 4.2, 1.0]
    iv = stats.paired_difference_ci(a, b)
    ref = scipy_stats.ttest_rel(a[:4], b[:4]).confidence_interval(0.95)
    assert iv.n == 4 and iv.estimate == pytest.approx(0.225)
    assert (iv.low, iv.high) == pytest.approx((ref.low, ref.high), rel=1e-9)
    # pairing removes the spread between seeds: narrower than the unpaired interval
    assert iv.half_width < stats.welch_difference_ci(a[:4], b[:4]).half_width
    with pytest.raises(ValueError, match="equal lengths"):
        stats.paired_difference_ci([1.0], [1.0, 2.0])


def test_wilson_interval_textbook_values():
    iv = stats.wilson_interval(8, 10)
    assert iv.estimate == 0.8 and iv.n == 10
    assert (iv.low, iv.high) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    zero = stats.wilson_interval(0, 10)
    assert zero.low == 0.0 and zero.high == pytest.approx(0.2775, abs=1e-4)
    full = stats.wilson_interval(10, 10)
    assert full.high == 1.0 and full.low == pytest.approx(0.7225, abs=1e-4)
    assert math.isnan(stats.wilson_interval(0, 0).estimate)
    for bad in ((11, 10), (-1, 10), (1.5, 3), (True, 2)):
        with pytest.raises(ValueError):
            stats.wilson_interval(*bad)


def test_bootstrap_agrees_with_t_on_a_normal_sample():
    x = np.random.default_rng(2).normal(0.0, 1.0, 200)
    boot = stats.bootstrap_mean_ci(x, n_resamples=2000, seed=5)
    t = stats.mean_ci(x)
    assert boot.estimate == t.estimate and boot.low < boot.estimate < boot.high
    assert boot.half_width == pytest.approx(t.half_width, rel=0.15)
    assert stats.bootstrap_mean_ci(x, n_resamples=2000, seed=5) == boot  # seeded
    flat = stats.bootstrap_mean_ci([3.0, 3.0, 3.0])
    assert (flat.low, flat.high) == (3.0, 3.0)
