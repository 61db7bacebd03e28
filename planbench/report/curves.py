"""The one rule for "best cost so far" curves over runs (report figures and the explorer's convergence curve).

A run without a solution yet is +inf, never a finite sentinel (1e300 made np.quantile interpolate 2.5e299 into
an axis) and never dropped (dropping unsolved runs made a median rise, 440 -> 505, as late solvers joined). Order
statistics are interpolated as numpy's default ("linear"), except that a quantile touching an inf is inf, and the
band and median are drawn only where finite; beside them, the share of runs that have a solution.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

QUANTILES = (0.25, 0.5, 0.75)


def quantiles_with_inf(values: np.ndarray, qs=QUANTILES) -> np.ndarray:
    """Quantiles over axis 0 of ``values`` [runs, points] in which inf (or NaN) means "no solution yet": an array
    [len(qs), points], linear interpolation between order statistics, inf where the quantile reaches an unsolved run."""
    v = np.asarray(values, dtype=float)
    if v.ndim == 1:
        v = v[:, None]
    v = np.where(np.isnan(v), np.inf, v)
    n = v.shape[0]
    out = np.full((len(qs), v.shape[1]), np.inf)
    if n == 0:
        return out
    s = np.sort(v, axis=0)
    for k, q in enumerate(qs):
        pos = q * (n - 1)
        lo, hi = int(np.floor(pos)), int(np.ceil(pos))
        w = pos - lo
        a, b = s[lo], s[hi]
        with np.errstate(invalid="ignore"):
            mid = np.where(np.isfinite(a) & np.isfinite(b), a + w * (b - a), np.inf)
        out[k] = np.where(w == 0, a, mid)
    return out


@dataclass(frozen=True)
class Band:
    """A curve's summary over runs on one x grid: quartiles (NaN where not finite, so nothing is drawn there), the
    share of runs solved at each x, and how many runs."""

    x: np.ndarray
    q25: np.ndarray
    median: np.ndarray
    q75: np.ndarray
    solved: np.ndarray
    runs: int

    def finite_range(self) -> tuple[float, float]:
        """The smallest and largest finite value drawn (band or median): what the y axis may span."""
        v = np.concatenate([self.q25, self.median, self.q75])
        v = v[np.isfinite(v)]
        return (float(v.min()), float(v.max())) if len(v) else (np.nan, np.nan)


def band(x: np.ndarray, values: np.ndarray) -> Band:
    """Band of ``values`` [runs, len(x)] (inf / NaN: no solution yet) by quantiles_with_inf."""
    v = np.asarray(values, dtype=float)
    if v.ndim == 1:
        v = v[None, :]
    q = quantiles_with_inf(v)
    q = np.where(np.isfinite(q), q, np.nan)
    solved = np.isfinite(v).mean(axis=0) if len(v) else np.zeros(len(x))
    return Band(np.asarray(x, dtype=float), q[0], q[1], q[2], solved, len(v))


def step_values(curves: list[tuple[np.ndarray, np.ndarray]], x: np.ndarray) -> np.ndarray:
    """Each run's best-so-far step function (t, best) read at the points ``x``: [runs, len(x)], inf before its first
    solution (and wherever its stored best is NaN)."""
    rows = []
    for t, h in curves:
        best = np.fmin.accumulate(np.where(np.isnan(h), np.inf, np.asarray(h, dtype=float)))
        idx = np.searchsorted(np.asarray(t, dtype=float), x, side="right") - 1
        rows.append(np.where(idx >= 0, best[np.clip(idx, 0, None)], np.inf))
    return np.vstack(rows) if rows else np.zeros((0, len(x)))


def padded(histories: list[np.ndarray]) -> np.ndarray:
    """Per-iteration histories of unequal length as [runs, longest]: a run that stopped keeps its last best, inf
    before its first solution (NaN entries)."""
    n = max((len(h) for h in histories), default=0)
    rows = []
    for h in histories:
        h = np.fmin.accumulate(np.where(np.isnan(h), np.inf, np.asarray(h, dtype=float)))
        rows.append(np.concatenate([h, np.full(n - len(h), h[-1] if len(h) else np.inf)]))
    return np.vstack(rows) if rows else np.zeros((0, n))
