"""Metrics, computed by the harness the same way for every planner, and their aggregates over runs.

Definitions (documented once, used everywhere):
- length: Euclidean length of the returned polyline, in cells.
- turns: interior waypoints where the heading changes by more than ``TURN_TOL`` rad; collinear
  waypoints and zero-length segments do not count. On a grid path this is the paper's "turn times".
- convergence generation: the first iteration (1-based) whose best-so-far equals the run's final
  best (within 1e-9), i.e. when the run stopped improving.
- max curvature: largest Menger curvature (1 / circumradius) over consecutive waypoint triples; where a path
  claims headings, triples at a cusp (the motion reverses along the heading) are skipped.
- min clearance: smallest distance from the polyline, sampled every 0.05 cell, to an obstacle square.
- std dev: sample standard deviation (ddof = 1) of the runs' best lengths.
- gap to optimum: 100 * (mean length - optimum) / optimum, in percent of the exact A* optimum.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planbench.core.model import Path, Problem
from planbench.referee import mean_headings

TURN_TOL = 1e-3
CONVERGENCE_TOL = 1e-9
CLEARANCE_STEP = 0.05
STD_DDOF = 1


def _segments(path: Path) -> np.ndarray:
    seg = np.diff(path.points, axis=0)
    return seg[np.hypot(seg[:, 0], seg[:, 1]) > 1e-12]


def length(path: Path) -> float:
    return path.length


def turns(path: Path, tol: float = TURN_TOL) -> int:
    seg = _segments(path)
    if len(seg) < 2:
        return 0
    ang = np.arctan2(seg[:, 1], seg[:, 0])
    d = np.abs((np.diff(ang) + np.pi) % (2 * np.pi) - np.pi)
    return int((d > tol).sum())


def max_curvature(path: Path) -> float:
    """Largest Menger curvature; on a path with headings, the cusps where it reverses are not curves."""
    p = path.points
    keep = np.ones(len(p), dtype=bool)
    keep[1:] = np.hypot(*np.diff(p, axis=0).T) > 1e-12
    p = p[keep]
    if len(p) < 3:
        return 0.0
    a = p[1:-1] - p[:-2]
    b = p[2:] - p[1:-1]
    c = p[2:] - p[:-2]
    cross = np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])
    den = np.hypot(*a.T) * np.hypot(*b.T) * np.hypot(*c.T)
    k = np.where(den > 1e-15, 2.0 * cross / np.maximum(den, 1e-300), np.inf)
    if path.headings is not None and len(path.headings) == len(keep):
        h = path.headings[keep]
        seg = np.diff(p, axis=0)
        mid = mean_headings(h)
        forward = seg[:, 0] * np.cos(mid) + seg[:, 1] * np.sin(mid) >= 0
        k = np.where(forward[:-1] != forward[1:], 0.0, k)  # a cusp: the car stops and reverses
    return float(k.max())


def sample_polyline(points: np.ndarray, step: float) -> np.ndarray:
    """Points along the polyline no farther apart than ``step``, vertices included (vectorised)."""
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 2:
        return points.copy()
    seg = np.diff(points, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / step).astype(np.int64))
    which = np.repeat(np.arange(len(seg)), n)
    first = np.cumsum(n) - n
    t = (np.arange(n.sum()) - first[which] + 1) / n[which]
    return np.vstack([points[:1], points[which] + t[:, None] * seg[which]])


def min_clearance(path: Path, problem: Problem) -> float:
    return float(problem.map.clearance(sample_polyline(path.points, CLEARANCE_STEP)).min())


def convergence_generation(history) -> float:
    """First 1-based iteration at which the best-so-far reaches its final value; NaN without a solution."""
    h = np.asarray(history, dtype=np.float64)
    finite = np.isfinite(h)
    if not finite.any():
        return math.nan
    best = np.fmin.accumulate(np.where(finite, h, np.inf))
    final = best[-1]
    return float(np.flatnonzero(best <= final + CONVERGENCE_TOL)[0] + 1)


def path_metrics(path: Path, problem: Problem, metrics) -> dict[str, float]:
    """Every registered per-path metric (a ``{name: Metric}`` table) on one refereed path."""
    return {name: float(m.fn(path, problem)) for name, m in metrics.items()}


@dataclass(frozen=True)
class Aggregate:
    """The paper's five metrics over runs, plus success rate and gap to the exact optimum."""

    runs: int
    successes: int
    best_length: float
    mean_length: float
    mean_turns: float
    mean_convergence_generation: float
    std_length: float
    success_rate: float
    gap_to_optimum: float

    def as_dict(self) -> dict[str, float]:
        return dict(self.__dict__)


def aggregate(lengths, turn_counts, convergence, runs: int, optimum: float | None = None) -> Aggregate:
    """Aggregate the successful runs' values; ``runs`` counts failures too, for the success rate."""
    L = np.asarray(lengths, dtype=np.float64)
    n = len(L)
    nan = math.nan
    mean = float(L.mean()) if n else nan
    return Aggregate(
        runs=int(runs),
        successes=n,
        best_length=float(L.min()) if n else nan,
        mean_length=mean,
        mean_turns=float(np.mean(turn_counts)) if n else nan,
        mean_convergence_generation=float(np.nanmean(convergence)) if n and np.isfinite(convergence).any() else nan,
        std_length=float(L.std(ddof=STD_DDOF)) if n > STD_DDOF else (0.0 if n else nan),
        success_rate=n / runs if runs else nan,
        gap_to_optimum=100.0 * (mean - optimum) / optimum if (n and optimum and math.isfinite(optimum)) else nan,
    )
