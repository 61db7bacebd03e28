"""Paired statistics of a before/after comparison over problems: the Wilcoxon signed-rank test with the
Hodges-Lehmann shift and its confidence interval, and McNemar's mid-p test for success per problem.

The test itself is scipy's (through planbench.report.suite_stats.wilcoxon, which the reports use too); the shift is
the median of the Walsh averages (d_i + d_j) / 2, i <= j, and its interval the Walsh averages the signed-rank test
does not reject (Hollander & Wolfe, Nonparametric Statistical Methods, sec. 3.2): exact order statistics of the
signed-rank null distribution for n <= 50 (scipy's own limit for its exact test), the normal approximation above.
The interval's order statistics assume untied differences; with ties (a constant shift) it is the same Walsh
averages, which then collapse onto the tied value.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

EXACT_MAX_N = 50  # as scipy.stats.wilcoxon: an exact null distribution up to 50 differences, the normal one above


@dataclass(frozen=True)
class PairedShift:
    """One metric's paired differences (new - base) over problems: signed-rank sums, test, shift and its interval."""

    n: int  # paired problems
    nonzero: int  # differences the test ranks (zeros dropped, scipy's default)
    r_plus: float  # rank sum where new is higher
    r_minus: float  # rank sum where new is lower
    w: float  # scipy's statistic: min(R+, R-)
    p: float  # two-sided
    shift: float  # Hodges-Lehmann estimate
    ci_low: float
    ci_high: float
    ci_method: str  # "exact" or "normal"

    @property
    def direction(self) -> int:
        """+1 when new is higher, -1 lower, 0 neither: from the rank sums, never from win counts."""
        return int(np.sign(self.r_plus - self.r_minus))


def walsh_averages(d: np.ndarray) -> np.ndarray:
    """All (d_i + d_j) / 2 for i <= j, sorted."""
    return np.sort(_walsh(d))


def _walsh(d: np.ndarray) -> np.ndarray:
    """The Walsh averages unsorted, row by row: no n^2 index arrays (a 6,000-problem store has 18 million)."""
    d = np.asarray(d, dtype=float)
    return np.concatenate([(d[i] + d[i:]) / 2.0 for i in range(len(d))]) if len(d) else np.zeros(0)


def walsh_order(d: np.ndarray, ks: list[int]) -> dict[int, float]:
    """The Walsh averages' order statistics at 0-based ranks ``ks``: over distinct values with multiplicities when
    differences repeat (paths of a deterministic planner: few distinct changes), else by in-place selection."""
    d = np.asarray(d, dtype=float)
    u, c = np.unique(d, return_counts=True)
    if 2 * len(u) <= len(d):
        i, j = np.triu_indices(len(u))
        w = (u[i] + u[j]) / 2.0
        weight = np.where(i == j, c[i] * (c[i] + 1) // 2, c[i] * c[j])
        order = np.argsort(w, kind="stable")
        ends = np.cumsum(weight[order])  # rank r (0-based) falls in the first value whose cumulative count > r
        return {k: float(w[order[np.searchsorted(ends, k, side="right")]]) for k in set(ks)}
    w = _walsh(d)
    w.partition(sorted(set(ks)))
    return {k: float(w[k]) for k in set(ks)}


def signed_rank_null(n: int) -> np.ndarray:
    """P(T+ = t), t = 0 .. n(n+1)/2, for n untied differences under random signs (subset-sum recurrence)."""
    counts = np.zeros(n * (n + 1) // 2 + 1)
    counts[0] = 1.0
    for r in range(1, n + 1):
        counts[r:] = counts[r:] + counts[: len(counts) - r]
        counts /= 2.0  # probabilities as we go: no overflow for any n
    return counts


def interval_depth(n: int, confidence: float) -> tuple[int, str]:
    """c such that [w_(c), w_(M+1-c)] (1-based order statistics of the M Walsh averages) is the signed-rank test's
    interval: exact for n <= EXACT_MAX_N (the largest c with P(T+ <= c - 1) <= alpha / 2), else the normal one
    (the smallest c above M/2 - z sd). 0 means no finite interval reaches that confidence."""
    alpha = 1.0 - confidence
    m = n * (n + 1) // 2
    if n <= EXACT_MAX_N:
        cdf = np.cumsum(signed_rank_null(n))
        return int(np.count_nonzero(cdf <= alpha / 2 + 1e-12)), "exact"
    from scipy.stats import norm

    sd = math.sqrt(n * (n + 1) * (2 * n + 1) / 24.0)
    return max(0, min(m // 2, int(math.floor(m / 2.0 - norm.ppf(1 - alpha / 2) * sd)) + 1)), "normal"


def hodges_lehmann(d, confidence: float = 0.95) -> tuple[float, float, float, str]:
    """(estimate, low, high, method): the median of the Walsh averages and the interval of interval_depth
    (infinite ends when n is too small for the confidence asked)."""
    d = np.asarray(d, dtype=float)
    if len(d) == 0:
        return (math.nan, math.nan, math.nan, "")
    m = len(d) * (len(d) + 1) // 2
    c, method = interval_depth(len(d), confidence)
    mid = [(m - 1) // 2, m // 2]  # the median: the middle one, or the mean of the middle two (as np.median)
    q = walsh_order(d, mid + ([c - 1, m - c] if c else []))
    est = (q[mid[0]] + q[mid[1]]) / 2.0
    if c == 0:
        return (est, -math.inf, math.inf, method)
    return (est, q[c - 1], q[m - c], method)


def paired_shift(d, confidence: float = 0.95) -> PairedShift:
    """The signed-rank test of new - base differences (scipy's, zeros dropped) with the Hodges-Lehmann shift."""
    from scipy.stats import rankdata

    from planbench.report.suite_stats import SignedRanks, wilcoxon

    d = np.asarray(d, dtype=float)
    d = d[np.isfinite(d)]
    est, lo, hi, method = hodges_lehmann(d, confidence)
    nz = d[d != 0]  # the reports' signed ranks, without their own O(n^2) shift estimate (we have ours)
    r = rankdata(np.abs(nz)) if len(nz) else np.zeros(0)
    signed = np.sort(np.sign(nz) * r)
    ranks = SignedRanks(len(nz), float(r[nz > 0].sum()), float(r[nz < 0].sum()), est, tuple(signed.tolist()))
    w, p = wilcoxon(d, ranks) if len(d) else (math.nan, math.nan)
    return PairedShift(len(d), ranks.n, ranks.r_plus, ranks.r_minus, float(w), float(p), est, lo, hi, method)


@dataclass(frozen=True)
class SuccessChange:
    """Success per problem: how many problems were solved more often (up) and less often (down), and McNemar's mid-p."""

    n: int  # paired problems
    up: int
    down: int
    p: float
    base_rate: float  # mean success rate over the paired problems
    new_rate: float

    @property
    def direction(self) -> int:
        return int(np.sign(self.up - self.down))


def mcnemar_midp(up: int, down: int) -> float:
    """Two-sided mid-p McNemar test on the discordant problems: 2 (P(X <= k) - P(X = k) / 2), X ~ Bin(up + down, 1/2),
    k = min(up, down), at most 1 (Fagerland, Lydersen & Laake 2013, BMC Med. Res. Methodol. 13:91: closer to the
    nominal level than the exact conditional test, which with 5 discordant problems can never reach 0.05)."""
    n = up + down
    if n == 0:
        return 1.0
    from scipy.stats import binom

    k = min(up, down)
    return float(min(1.0, 2.0 * (binom.cdf(k, n, 0.5) - 0.5 * binom.pmf(k, n, 0.5))))


def success_change(base_rate, new_rate) -> SuccessChange:
    """Success rates per problem (base, new, same order): a problem changed when its rate moved."""
    b = np.asarray(base_rate, dtype=float)
    a = np.asarray(new_rate, dtype=float)
    keep = np.isfinite(a) & np.isfinite(b)
    a, b = a[keep], b[keep]
    up, down = int(np.count_nonzero(a > b + 1e-12)), int(np.count_nonzero(a < b - 1e-12))
    return SuccessChange(len(a), up, down, mcnemar_midp(up, down), float(b.mean()) if len(b) else math.nan,
                         float(a.mean()) if len(a) else math.nan)

