"""Report statistics against scipy on fixed data, and A12 and Holm against hand-computed values."""
from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from planbench.report.stats import a12, compare, holm, magnitude, median_ci

X = np.array([58.67, 58.67, 59.25, 59.84, 60.43, 58.67, 59.25, 61.01])
Y = np.array([60.43, 61.01, 62.18, 59.84, 63.35, 64.53, 61.60, 60.43])


def test_a12_hand_computed():
    # pairs (x > y): 1 of 6, ties: 1 of 6 -> (1 + 0.5) / 6
    assert a12([1, 2, 3], [2, 4]) == pytest.approx(0.25)
    assert a12([5, 6], [1, 2]) == 1.0 and a12([1, 1], [1, 1]) == 0.5


def test_a12_equals_scipy_u_over_mn():
    u = stats.mannwhitneyu(X, Y, alternative="two-sided").statistic
    assert a12(X, Y) == pytest.approx(u / (len(X) * len(Y)))


def test_holm_hand_computed():
    # sorted 0.01, 0.03, 0.04 -> 3*0.01 = 0.03, 2*0.03 = 0.06, max(0.06, 1*0.04) = 0.06
    assert holm([0.01, 0.04, 0.03]).tolist() == pytest.approx([0.03, 0.06, 0.06])
    assert holm([0.5, 0.9]).tolist() == pytest.approx([1.0, 1.0])
    out = holm([0.01, float("nan"), 0.04])  # an untested pair is not part of the family
    assert np.isnan(out[1]) and out[[0, 2]].tolist() == pytest.approx([0.02, 0.04])


def test_compare_matches_scipy_and_verdict():
    z = Y + 5.0
    rows = compare(X, {"Y": Y, "Z": z}, "length")
    for r, other in zip(rows, (Y, z)):
        ref = stats.mannwhitneyu(X, other, alternative="two-sided")
        assert r.u == pytest.approx(ref.statistic) and r.p == pytest.approx(ref.pvalue)
    p = np.array([r.p for r in rows])
    assert [r.p_holm for r in rows] == pytest.approx(holm(p).tolist())
    assert rows[1].verdict == "shorter, significant, large effect"
    assert magnitude(0.6) == "small" and magnitude(0.36) == "medium" and magnitude(0.52) == "negligible"


def test_bootstrap_median_ci_matches_scipy():
    m, lo, hi = median_ci(Y)
    ref = stats.bootstrap((Y,), np.median, confidence_level=0.95, n_resamples=2000, method="percentile",
                          random_state=np.random.default_rng(12345), vectorized=True)
    assert m == np.median(Y)
    assert (lo, hi) == pytest.approx((ref.confidence_interval.low, ref.confidence_interval.high))
    assert lo <= m <= hi
    assert median_ci([3.0, 3.0, 3.0]) == (3.0, 3.0, 3.0)
