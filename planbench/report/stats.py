"""Statistics the paper lacks: medians with bootstrap CIs, Mann-Whitney U with Holm correction, A12.

Holm's step-down correction and the Vargha-Delaney A12 are a few lines each and absent from scipy;
everything else is scipy's.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 12345
ALPHA = 0.05


def median_ci(x, confidence: float = 0.95) -> tuple[float, float, float]:
    """Median and its percentile-bootstrap CI (fixed seed, so a report is reproducible)."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    if len(x) == 0:
        return (np.nan, np.nan, np.nan)
    med = float(np.median(x))
    if len(x) < 2 or np.all(x == x[0]):
        return (med, med, med)
    res = stats.bootstrap((x,), np.median, confidence_level=confidence, n_resamples=BOOTSTRAP_RESAMPLES,
                          method="percentile", random_state=np.random.default_rng(BOOTSTRAP_SEED), vectorized=True)
    return (med, float(res.confidence_interval.low), float(res.confidence_interval.high))


def cluster_median_ci(x, clusters, confidence: float = 0.95) -> tuple[float, float, float]:
    """Median of ``x`` and its percentile-bootstrap CI resampling whole clusters (problems) with replacement: runs of
    one problem are not independent draws, so pooling them as if they were makes the interval too narrow. One
    cluster: the plain run bootstrap (median_ci)."""
    x = np.asarray(x, dtype=float)
    c = np.asarray(clusters, dtype=object)
    keep = np.isfinite(x)
    x, c = x[keep], c[keep]
    if len(x) == 0:
        return (np.nan, np.nan, np.nan)
    ids, inverse = np.unique(c.astype(str), return_inverse=True)
    if len(ids) < 2:
        return median_ci(x, confidence)
    med = float(np.median(x))
    groups = [x[inverse == k] for k in range(len(ids))]
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    picks = rng.integers(0, len(groups), size=(BOOTSTRAP_RESAMPLES, len(groups)))
    meds = np.array([np.median(np.concatenate([groups[k] for k in row])) for row in picks])
    tail = (1 - confidence) / 2
    return (med, float(np.quantile(meds, tail)), float(np.quantile(meds, 1 - tail)))


def a12(x, y) -> float:
    """Vargha-Delaney A12: probability that a value from x exceeds one from y (ties count half)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if len(x) == 0 or len(y) == 0:
        return np.nan
    gt = (x[:, None] > y[None, :]).sum()
    eq = (x[:, None] == y[None, :]).sum()
    return float((gt + 0.5 * eq) / (len(x) * len(y)))


def holm(pvalues) -> np.ndarray:
    """Holm-Bonferroni adjusted p-values (step-down, monotone, capped at 1). A NaN (a pair that could not be tested)
    stays NaN and is not counted in the family, so every caller corrects over the tests it actually ran."""
    p = np.asarray(pvalues, dtype=float)
    adj = np.full(len(p), np.nan)
    tested = np.flatnonzero(np.isfinite(p))
    m = len(tested)
    running = 0.0
    for rank, i in enumerate(tested[np.argsort(p[tested])]):
        running = max(running, (m - rank) * p[i])
        adj[i] = min(1.0, running)
    return adj


def magnitude(a: float) -> str:
    """Vargha & Delaney's (2000) thresholds on |A12 - 0.5|: 0.06 small, 0.14 medium, 0.21 large."""
    d = abs(a - 0.5)
    if d >= 0.21:
        return "large"
    if d >= 0.14:
        return "medium"
    if d >= 0.06:
        return "small"
    return "negligible"


@dataclass(frozen=True)
class Comparison:
    """NMS-EACO (x) against one other algorithm (y) on one metric where lower is better."""

    other: str
    metric: str
    n_x: int
    n_y: int
    u: float
    p: float
    p_holm: float
    a12: float

    @property
    def verdict(self) -> str:
        if not np.isfinite(self.p_holm):
            return "not comparable (too few successful runs)"
        words = {"length": ("shorter", "longer"), "gap_pct": ("shorter", "longer"), "turns": ("fewer turns", "more turns"),
                 "convergence_generation": ("converges earlier", "converges later"),
                 "heading_change": ("turns less in total", "turns more in total")}
        better, worse = words.get(self.metric, ("lower", "higher"))
        if self.a12 == 0.5:
            direction = "no difference"
        else:
            direction = better if self.a12 < 0.5 else worse
        sig = "significant" if self.p_holm < ALPHA else "not significant"
        return f"{direction}, {sig}, {magnitude(self.a12)} effect"


def compare(x, others: dict[str, np.ndarray], metric: str) -> list[Comparison]:
    """Two-sided Mann-Whitney U of x against each sample in ``others``, Holm-corrected over the family."""
    x = np.asarray(x, dtype=float)
    rows = []
    for name, y in others.items():
        y = np.asarray(y, dtype=float)
        if len(x) < 2 or len(y) < 2 or (np.all(x == x[0]) and np.all(y == x[0])):
            u, p = (np.nan, 1.0) if len(x) >= 2 and len(y) >= 2 else (np.nan, np.nan)
        else:
            r = stats.mannwhitneyu(x, y, alternative="two-sided")
            u, p = float(r.statistic), float(r.pvalue)
        rows.append([name, u, p, a12(x, y), len(y)])
    adj = holm([r[2] for r in rows])
    return [Comparison(name, metric, len(x), n, u, p, q, a) for (name, u, p, a, n), q in zip(rows, adj)]
