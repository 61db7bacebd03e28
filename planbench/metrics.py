"""Metrics, computed by the harness the same way for every planner, and their aggregates over runs.

Definitions (documented once, used everywhere; every path is refereed before it is measured):
- length: Euclidean length of the returned polyline, in cells.
- Kinematic claims: a path that claims headings and a minimum turning radius, which the referee
  verified (chords along the mean heading, heading change per length within 1.02 / radius), is a
  *verified curve*: its heading is the claimed one and each segment's curvature is |dtheta| / ds.
  Every other path is a *polyline*: its heading changes only at vertices, where the curvature is
  unbounded (a real car cannot turn on the spot).
- min turn radius: on a polyline 0 when any vertex turns by more than ``TURN_TOL`` rad; on a
  verified curve the smallest ds / |dtheta| over segments that turn by more than ``TURN_TOL``;
  ``None`` (stored as null) for a straight path. A path is drivable for radius r only when its min
  turn radius is at least r / ``DRIVABLE_SLACK`` (2 % sampling slack, the referee's), or it is straight.
- max curvature: the same rule: ``inf`` at a turning polyline vertex, the largest |dtheta| / ds on a
  verified curve, 0 on a straight path. (Menger curvature over long segments is not a car's curvature.)
- turns: turning stretches. A *turning sample* is a polyline vertex (or a segment of a verified
  curve) whose heading changes by more than ``TURN_TOL``; consecutive turning samples that turn the
  same way merge into one turn, so an arc sampled every 0.05 cell is one turn, not hundreds.
  On a polyline two turning vertices merge only when the segment between them is shorter than
  ``MERGE_STEP`` (0.25 cell): well above the 0.05-cell step of densely interpolated curves (OMPL,
  B-spline, hybrid A*, rs-shortcut) and well below the shortest grid move (1 cell). So on a grid
  polyline every turning vertex is still one turn, exactly the paper's "turn times" as before, and
  the paper-reproduction tables keep their meaning. A cusp (the car stops and reverses) does not
  change the heading and is not a turn.
- heading change: total absolute heading change along the path in radians (the sum of |turn| over
  turning samples); angle over length (AOL, Bench-MR): heading change / length, rad per cell.
- convergence generation: the first iteration (1-based) whose best-so-far equals the run's final
  best (within 1e-9), i.e. when the run stopped improving. Iterations mean different things for
  different planners (an ACO generation of 50 ants, one RRT* sample): compare convergence only
  between planners of one family; across families compare best length against seconds.
- min clearance: smallest distance from the polyline, sampled every 0.05 cell, to an obstacle square
  (or the map edge). Exact: the map's distance transform only skips samples that cannot be the minimum.
- std dev: sample standard deviation (ddof = 1) of the runs' best lengths.
- gap to optimum: a run's gap is 100 * (length / its own problem's exact A* optimum - 1). An entry's *mean gap* is
  problem-weighted: the mean over the problems it solved of each problem's mean run gap (for one problem:
  100 * (mean length - optimum) / optimum). Its *best gap* is the mean over the same problems of each problem's best
  run gap, so best gap <= mean gap by construction; its *gap std* the mean over them of each problem's run spread.
  One definition (gap_summary) for the metrics table, ``results``, ``results --suite``, figures and sentences.
- ties: two values within ``TIE_RTOL`` (relative, 1e-6) of each other are equal (``tied``): no winner is named by
  floating-point noise (two optimal paths summed in another order).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planbench.core.model import Path, Problem
from planbench.referee import CURVATURE_SLACK, wrap_angle

TURN_TOL = 1e-3
MERGE_STEP = 0.25  # cells: polyline turning vertices closer than this belong to one turn (see module doc)
DRIVABLE_SLACK = CURVATURE_SLACK
CONVERGENCE_TOL = 1e-9
CLEARANCE_STEP = 0.05
STD_DDOF = 1
TIE_RTOL = 1e-6


def _segments(path: Path) -> np.ndarray:
    seg = np.diff(path.points, axis=0)
    return seg[np.hypot(seg[:, 0], seg[:, 1]) > 1e-12]


def length(path: Path) -> float:
    return path.length


@dataclass(frozen=True)
class TurnProfile:
    """Where a path turns and how sharply: one entry per turning sample, in path order."""

    verified: bool  # a verified curve (headings + radius claimed) rather than a polyline
    angle: np.ndarray  # signed heading change of each turning sample (rad)
    radius: np.ndarray  # turning radius at each sample (0 at a polyline vertex)
    merge: np.ndarray  # bool per sample after the first: continues the previous sample's turn


def claims_curve(path: Path) -> bool:
    """Whether the path claims headings and a positive turning radius (the referee checks both)."""
    return (path.headings is not None and path.min_turn_radius is not None and path.min_turn_radius > 0
            and len(path.headings) == len(path.points))


def turn_profile(path: Path, tol: float = TURN_TOL) -> TurnProfile:
    """The turning samples of a path, by the module's rule (verified curve or polyline)."""
    if claims_curve(path):
        seg = np.diff(path.points, axis=0)
        ds = np.hypot(seg[:, 0], seg[:, 1])
        dth = wrap_angle(np.diff(path.headings))
        idx = np.flatnonzero(np.abs(dth) > tol)
        ang = dth[idx]
        rad = ds[idx] / np.abs(ang)
        merge = (np.diff(idx) == 1) & (np.sign(ang[1:]) == np.sign(ang[:-1]))
        return TurnProfile(True, ang, rad, merge)
    pts = path.points
    keep = np.ones(len(pts), dtype=bool)
    keep[1:] = np.hypot(*np.diff(pts, axis=0).T) > 1e-12
    pts = pts[keep]
    seg = np.diff(pts, axis=0)
    if len(seg) < 2:
        return TurnProfile(False, np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool))
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    turn = wrap_angle(np.diff(heading))  # at vertex v = 1 .. n-2 (index v - 1)
    idx = np.flatnonzero(np.abs(turn) > tol)
    ang = turn[idx]
    seglen = np.hypot(seg[:, 0], seg[:, 1])
    # Vertices idx[k] + 1 and idx[k + 1] + 1 are adjacent when idx differs by 1; the segment between them is seglen[idx + 1].
    adjacent = np.diff(idx) == 1
    short = seglen[idx[:-1] + 1] < MERGE_STEP if len(idx) > 1 else np.zeros(0, dtype=bool)
    merge = adjacent & short & (np.sign(ang[1:]) == np.sign(ang[:-1]))
    return TurnProfile(False, ang, np.zeros(len(ang)), merge)


def turns(path: Path, tol: float = TURN_TOL) -> int:
    """Turning stretches: turning samples, minus those that continue the previous sample's turn."""
    prof = turn_profile(path, tol)
    return int(len(prof.angle) - np.count_nonzero(prof.merge))


def min_turn_radius(path: Path) -> float | None:
    """0 at a turning polyline vertex, the smallest arc radius of a verified curve, None when straight."""
    prof = turn_profile(path)
    if len(prof.angle) == 0:
        return None
    return float(prof.radius.min())


def max_curvature(path: Path) -> float:
    """1 / min turn radius: inf at a turning polyline vertex, 0 on a straight path."""
    r = min_turn_radius(path)
    if r is None:
        return 0.0
    return math.inf if r <= 0 else 1.0 / r


def heading_change(path: Path) -> float:
    """Total absolute heading change in radians."""
    return float(np.abs(turn_profile(path).angle).sum())


def angle_over_length(path: Path) -> float:
    """Bench-MR's AOL: total absolute heading change per cell of length."""
    L = path.length
    return heading_change(path) / L if L > 0 else 0.0


def drivable(min_radius: float | None, turning_radius: float) -> bool:
    """A refereed path is drivable for ``turning_radius`` when straight or its min turn radius is at least it (2 % slack)."""
    if min_radius is None or (isinstance(min_radius, float) and math.isnan(min_radius)):
        return True
    return min_radius * DRIVABLE_SLACK >= turning_radius


def sample_polyline(points: np.ndarray, step: float, with_segments: bool = False):
    """Points along the polyline no farther apart than ``step``, vertices included (vectorised).

    With ``with_segments`` also the segment each sample lies on (the first vertex counts as segment 0's; every
    other vertex as the segment it ends)."""
    points = np.asarray(points, dtype=np.float64)
    if len(points) < 2:
        return (points.copy(), np.zeros(len(points), dtype=np.int64)) if with_segments else points.copy()
    seg = np.diff(points, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / step).astype(np.int64))
    which = np.repeat(np.arange(len(seg)), n)
    first = np.cumsum(n) - n
    t = (np.arange(n.sum()) - first[which] + 1) / n[which]
    samples = np.vstack([points[:1], points[which] + t[:, None] * seg[which]])
    return (samples, np.r_[0, which]) if with_segments else samples


def min_clearance(path: Path, problem: Problem) -> float:
    """Smallest exact clearance of the path sampled every CLEARANCE_STEP (the map's distance field prunes the samples)."""
    return problem.map.min_clearance(sample_polyline(path.points, CLEARANCE_STEP))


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
        gap_to_optimum=gap_pct(mean, optimum) if n else nan,
    )


def gap_pct(length, reference):
    """A gap in percent, 100 * (length / reference - 1): NaN when either is missing, non-finite or the reference is not
    positive (works on scalars and arrays alike)."""
    L = np.asarray(length, dtype=float)
    R = np.asarray(reference, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(np.isfinite(L) & np.isfinite(R) & (R > 0), 100.0 * (L / np.where(R > 0, R, 1.0) - 1.0), np.nan)
    return float(out) if out.ndim == 0 else out


def tied(a: float, b: float, rtol: float = TIE_RTOL) -> bool:
    """Whether two measurements are equal within the stated relative tolerance (both NaN: not a tie)."""
    return bool(np.isfinite(a) and np.isfinite(b) and abs(a - b) <= rtol * max(abs(a), abs(b), 1.0))


@dataclass(frozen=True)
class GapSummary:
    """An entry's gaps, problem-weighted (see the module doc): mean, best and spread over the problems it solved."""

    mean_gap: float
    best_gap: float
    std_gap: float
    median_gap: float
    problems_solved: int


def gap_summary(gaps, problems) -> GapSummary:
    """The one definition of mean / best gap: per problem the runs' mean, best and std (ddof 1), then the mean over
    the problems with at least one gap. ``gaps`` per run (NaN for a failed run), ``problems`` the run's problem id.
    (numpy grouping: a report calls this once per entry and planner.)"""
    g = np.asarray(gaps, dtype=float)
    pid = np.asarray(problems, dtype=object)
    keep = np.isfinite(g)
    g, pid = g[keep], pid[keep]
    if len(g) == 0:
        return GapSummary(math.nan, math.nan, math.nan, math.nan, 0)
    _, inverse = np.unique(pid.astype(str), return_inverse=True)
    n = np.bincount(inverse).astype(float)
    mean = np.bincount(inverse, weights=g) / n
    best = np.full(len(n), np.inf)
    np.minimum.at(best, inverse, g)
    sq = np.bincount(inverse, weights=(g - mean[inverse]) ** 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        spread = np.where(n > STD_DDOF, np.sqrt(sq / (n - STD_DDOF)), np.nan)
    return GapSummary(float(mean.mean()), float(best.mean()),
                      float(np.nanmean(spread)) if np.isfinite(spread).any() else math.nan,
                      float(np.median(mean)), int(len(n)))
