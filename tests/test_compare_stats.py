"""The comparison's statistics against scipy and independent computations on constructed data: the signed-rank sums
and W, the two-sided p, the Hodges-Lehmann estimate and its (exact / normal) interval, McNemar's mid-p, and Holm."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from planbench.compare.stats import (EXACT_MAX_N, hodges_lehmann, interval_depth, mcnemar_midp, paired_shift,
                                     signed_rank_null, success_change)


def _brute_sign_flip_p(d: np.ndarray) -> float:
    """Two-sided p of R+ over all 2^n sign patterns of the non-zero |d| (average ranks): 2 x the smaller tail."""
    nz = d[d != 0]
    ranks = stats.rankdata(np.abs(nz))
    observed = ranks[nz > 0].sum()
    sums = np.array([sum(r for r, s in zip(ranks, signs) if s) for signs in itertools.product((0, 1), repeat=len(nz))])
    tail = min(np.mean(sums <= observed + 1e-9), np.mean(sums >= observed - 1e-9))
    return min(1.0, 2 * tail)


def _brute_hl(d: np.ndarray) -> float:
    return float(np.median([(d[i] + d[j]) / 2 for i in range(len(d)) for j in range(i, len(d))]))


@pytest.mark.parametrize("n, seed", [(9, 0), (12, 1), (30, 2)])
def test_rank_sums_w_and_p_match_scipy_and_sign_flips(n, seed):
    d = np.round(np.random.default_rng(seed).normal(0.4, 1.0, n), 6)
    r = paired_shift(d)
    ranks = stats.rankdata(np.abs(d))
    assert (r.r_plus, r.r_minus) == (pytest.approx(ranks[d > 0].sum()), pytest.approx(ranks[d < 0].sum()))
    assert r.r_plus + r.r_minus == n * (n + 1) / 2
    ref = stats.wilcoxon(d)
    assert r.w == pytest.approx(ref.statistic) and r.p == pytest.approx(ref.pvalue, rel=1e-9)
    if n <= 12:
        assert r.p == pytest.approx(_brute_sign_flip_p(d), rel=1e-9)  # exact: every sign pattern counted


def test_ties_and_zeros_give_the_sign_flip_p():
    d = np.array([2.0, 2.0, -1.0, 3.0, 0.0, 2.0, -2.0, 4.0, 0.0, 1.0])  # ties and zeros: scipy's exact permutation rule
    r = paired_shift(d)
    assert r.nonzero == 8 and r.p == pytest.approx(_brute_sign_flip_p(d), rel=1e-9)
    assert r.p == pytest.approx(stats.wilcoxon(d).pvalue, rel=1e-9)


def test_normal_approximation_above_fifty_matches_scipy():
    d = np.random.default_rng(7).normal(0.3, 1.0, 80)
    r = paired_shift(d)
    ref = stats.wilcoxon(d, method="approx")
    assert r.w == pytest.approx(ref.statistic) and r.p == pytest.approx(ref.pvalue, rel=1e-9)
    assert r.ci_method == "normal"


@pytest.mark.parametrize("n, seed", [(7, 3), (15, 4), (40, 5), (EXACT_MAX_N, 6), (75, 8)])
def test_hodges_lehmann_estimate_and_interval_invert_the_test(n, seed):
    """The estimate is the median of the Walsh averages; the interval is exactly the shifts the test keeps: just
    inside an end scipy's p is above alpha, just outside at most alpha (exact test up to 50, normal above)."""
    d = np.random.default_rng(seed).normal(1.0, 2.0, n)
    est, lo, hi, method = hodges_lehmann(d, 0.95)
    assert est == pytest.approx(_brute_hl(d), abs=1e-12)
    assert lo <= est <= hi
    assert method == ("exact" if n <= EXACT_MAX_N else "normal")
    kw = {"method": "exact"} if method == "exact" else {"method": "approx", "correction": False}
    eps = 1e-7
    for end in (lo, hi):
        inside = end + eps if end == lo else end - eps
        outside = end - eps if end == lo else end + eps
        assert stats.wilcoxon(d - inside, **kw).pvalue > 0.05
        assert stats.wilcoxon(d - outside, **kw).pvalue <= 0.05


def test_exact_interval_depth_from_the_null_distribution():
    # n = 10: P(T+ <= 8) = 25/1024 <= 0.025 < P(T+ <= 9) = 31/1024, so the interval is [w_(9), w_(47)] of 55 averages
    null = signed_rank_null(10)
    assert null.sum() == pytest.approx(1.0) and null[:9].sum() * 1024 == pytest.approx(25)
    assert interval_depth(10, 0.95) == (9, "exact")
    assert interval_depth(5, 0.95) == (0, "exact")  # 5 problems cannot give a 95 % interval: 2/32 > 0.05
    est, lo, hi, _ = hodges_lehmann(np.arange(1.0, 6.0), 0.95)
    assert est == 3 and (lo, hi) == (-math.inf, math.inf)
    # brute force: the distribution of T+ over all 2^10 sign patterns
    sums = [sum(r for r, s in zip(range(1, 11), signs) if s) for signs in itertools.product((0, 1), repeat=10)]
    assert np.allclose(null, np.bincount(sums, minlength=56) / 1024)


def test_constant_shift_and_symmetric_changes():
    r = paired_shift(np.full(40, 2.0))
    assert (r.shift, r.ci_low, r.ci_high) == (2.0, 2.0, 2.0) and r.r_plus == 820 and r.r_minus == 0 and r.p < 1e-9
    r = paired_shift(np.r_[np.full(20, 2.0), np.full(20, -2.0)])
    assert r.r_plus == r.r_minus == 410 and r.p == 1.0 and r.shift == 0.0 and r.direction == 0
    r = paired_shift(np.zeros(12))
    assert r.nonzero == 0 and r.p == 1.0 and r.shift == 0.0


def test_mcnemar_mid_p_against_the_binomial():
    for up, down in [(0, 5), (1, 7), (3, 3), (2, 10), (0, 0)]:
        n, k = up + down, min(up, down)
        exact = sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n if n else 1.0
        mid = 2 * (exact - (math.comb(n, k) / 2 ** n if n else 0) / 2) if n else 1.0
        assert mcnemar_midp(up, down) == pytest.approx(min(1.0, mid))
        if n:
            assert mcnemar_midp(up, down) <= stats.binomtest(k, n, 0.5).pvalue  # never above the exact conditional
    assert mcnemar_midp(0, 5) == pytest.approx(1 / 32)
    s = success_change([1, 1, 1, 0.5, 1, 0], [1, 0, 1, 1, 0, 0])
    assert (s.up, s.down, s.n) == (1, 2, 6) and s.new_rate - s.base_rate == pytest.approx((3 - 4.5) / 6)


def _pair(values_b: dict, values_n: dict, n: int):
    from planbench.compare.matching import Pair

    probs = pd.DataFrame({"identity": [f"p{i}" for i in range(n)], "problem": [f"m#{i}" for i in range(n)],
                          "corner": "no-cut", "start_x": 0, "start_y": 0, "goal_x": 1, "goal_y": 1})
    for m, v in values_b.items():
        probs[f"base_{m}"] = v
    for m, v in values_n.items():
        probs[f"new_{m}"] = v
    return Pair("e", "P", "P", "1", "2", probs)


def test_holm_counts_only_tests_that_can_reject_within_each_family():
    """Length unchanged everywhere (no informative problem) does not dilute success; CPU time is its own family."""
    from planbench.compare.matching import Matching
    from planbench.compare.verdicts import compare_matching

    n = 40
    success_b, success_n = np.ones(n), np.r_[np.zeros(5), np.ones(n - 5)]
    length = np.linspace(10, 20, n)
    noise = np.random.default_rng(0).normal(0, 0.1, n)
    pair = _pair({"final_length": length, "success": success_b, "cpu_time": 5 + noise},
                 {"final_length": length, "success": success_n, "cpu_time": 5 + noise[::-1] + 0.5}, n)
    res = {r.metric: r for r in compare_matching(Matching([pair], []), ["final_length", "success", "cpu_time"], 0.05)}
    assert res["final_length"].informative == 0 and res["final_length"].p_holm == 1.0
    assert res["success"].p_holm == pytest.approx(1 / 32) and res["success"].verdict == "regressed"
    assert res["cpu_time"].verdict == "regressed" and res["cpu_time"].p_holm == res["cpu_time"].p  # alone in its family
    assert [w for w, _ in res["success"].worse] == [f"m#{i} [no-cut start=0,0 goal=1,1]" for i in range(5)]
    # two planners' success tests in one family: Holm doubles the smaller p
    res = compare_matching(Matching([pair, pair], []), ["success"], 0.05)
    assert [r.p_holm for r in res] == [pytest.approx(2 / 32)] * 2 and {r.verdict for r in res} == {"no significant change"}


def test_too_few_changed_problems_are_said_to_be_too_few():
    """4 problems all longer: the exact test's smallest p is 2 / 16 > 0.05, so no verdict is possible, and it is said."""
    from planbench.compare.matching import Matching
    from planbench.compare.verdicts import compare_matching

    pair = _pair({"final_length": np.arange(4.0)}, {"final_length": np.arange(4.0) + 1}, 4)
    (r,) = compare_matching(Matching([pair], []), ["final_length"], 0.05)
    assert r.p == pytest.approx(0.125) and r.verdict == "no significant change" and r.underpowered
    pair = _pair({"final_length": np.arange(8.0)}, {"final_length": np.arange(8.0) + 1}, 8)
    (r,) = compare_matching(Matching([pair], []), ["final_length"], 0.05)
    assert r.verdict == "regressed" and not r.underpowered


def test_terminal_names_the_tests_that_could_not_decide(tmp_path):
    from planbench.compare.matching import Matching, Side
    from planbench.compare.output import terminal
    from planbench.compare.verdicts import compare_matching

    pair = _pair({"final_length": np.arange(4.0)}, {"final_length": np.arange(4.0) + 1}, 4)
    m = Matching([pair], [])
    side = Side(tmp_path / "s.sqlite", None, [])
    text = terminal(compare_matching(m, ["final_length"], 0.05), m, side, side)
    assert "too few changed problems for a verdict (no test of them could reach alpha after Holm): P final_length" in text
