"""A curvature-continuous smoother: a clamped cubic B-spline over the (pruned) path, collision-safe.

The paper's Eq. 15 joins Bezier pieces at shared end points without matching tangents, so every
junction is a kink and the smoothed path's curvature is unbounded there. A cubic B-spline whose
control points are the path's waypoints is C2 everywhere, starts and ends exactly at the path's
ends, and near a corner of legs L and turning angle theta its curvature is about
2 sin(theta/2) / (L cos^2(theta/2)): long legs (line-of-sight pruning first) give gentle curves.
The curve cuts corners, so every span is sampled and checked exactly (for a disc robot, its radius
too, on the referee's samples); where a span collides, the control legs it rests on are halved
(midpoints inserted), which pulls the curve towards the collision-free control polygon with still
bounded curvature. Legs shorter than MIN_LEG end the
refinement and the pruned polyline itself is returned, so the result is always collision-free.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from planbench import clear_segments
from planbench.core.interfaces import Smoother
from planbench.core.model import Path, Problem
from planbench_smooth.shortcut import line_of_sight

DEGREE = 3
MIN_LEG = 0.02  # control legs are halved near a collision down to this length (cells), then the polyline is used


@dataclass(frozen=True)
class BsplineParams:
    prune: bool = field(default=True, metadata={"doc": "line-of-sight pruning first (longer legs: gentler curves)"})
    clearance: float = field(default=0.3, metadata={
        "doc": "pruned legs keep this distance (cells) from obstacles where the path allows, leaving the curve room "
               "to round corners (the next waypoint is always accepted, so pruning never gets stuck)"})
    samples: int = field(default=24, metadata={"doc": "points sampled on each span between two knots"})

    def __post_init__(self) -> None:
        if self.samples < 2:
            raise ValueError("samples must be >= 2")
        if not 0.0 <= self.clearance < 0.5:
            raise ValueError("clearance must lie in [0, 0.5)")


def clamped_bspline(ctrl: np.ndarray, samples: int, with_headings: bool = False):
    """Points of the clamped uniform B-spline over ``ctrl`` and, per point, the span it lies on (and, when
    asked, the tangent heading at each point)."""
    from scipy.interpolate import BSpline  # here: listing the plugins need not load scipy

    n = len(ctrl)
    k = min(DEGREE, n - 1)
    spans = n - k
    knots = np.concatenate([np.zeros(k), np.arange(spans + 1, dtype=float), np.full(k, float(spans))])
    curve = BSpline(knots, ctrl, k, extrapolate=False)
    t = np.linspace(0.0, float(spans), spans * (samples - 1) + 1)
    span = np.minimum(t.astype(np.int64), spans - 1)
    pts = curve(t)
    pts[0], pts[-1] = ctrl[0], ctrl[-1]  # exact ends (the clamped curve meets them up to rounding)
    if not with_headings:
        return pts, span
    d = curve.derivative()(np.clip(t, 0.0, float(spans)))
    return pts, span, np.arctan2(d[:, 1], d[:, 0])


def curve_path(pts: np.ndarray, headings: np.ndarray) -> Path:
    """The sampled spline as a curve that claims its tangent headings and the smallest radius its samples turn
    with (the referee verifies both), so drivability is judged on the curve, not on 0-radius polyline vertices."""
    seg = np.diff(pts, axis=0)
    ds = np.hypot(seg[:, 0], seg[:, 1])
    dth = np.abs((np.diff(headings) + np.pi) % (2 * np.pi) - np.pi)
    turning = (dth > 1e-12) & (ds > 1e-12)
    if not np.all(np.isfinite(headings)) or not turning.any():
        return Path(pts)
    return Path(pts, headings=headings, min_turn_radius=float((ds[turning] / dth[turning]).min()))


class BsplineSmoother(Smoother):
    """Clamped cubic B-spline over the pruned path: C2, curvature bounded by the legs; collision-safe."""

    name = "bspline"
    version = "2"  # 2: keeps a disc robot's radius (1 checked its curves for a point only)
    Params = BsplineParams

    def smooth(self, path: Path, problem: Problem) -> Path:
        pruned = line_of_sight(path.points, problem, self.params.clearance) if self.params.prune else path.points.copy()
        if len(pruned) < 3:
            return Path(pruned.copy())
        ctrl = pruned
        while True:
            pts, span, heads = clamped_bspline(ctrl, self.params.samples, with_headings=True)
            bad = self._colliding_spans(pts, span, problem)
            if not bad:
                return curve_path(pts, heads)
            k = min(DEGREE, len(ctrl) - 1)
            legs = sorted({i for s in bad for i in range(s, s + k)})  # span s rests on control points s .. s + k
            lengths = np.hypot(*(ctrl[np.array(legs) + 1] - ctrl[np.array(legs)]).T)
            legs = [i for i, L in zip(legs, lengths) if L > MIN_LEG]
            if not legs:
                # The pruned polyline itself, which the refined control polygon only subdivides: returned as it is,
                # so the referee samples exactly the legs that were checked (midpoints would move its samples).
                return Path(pruned)
            mids = (ctrl[np.array(legs)] + ctrl[np.array(legs) + 1]) / 2
            ctrl = np.insert(ctrl, np.array(legs) + 1, mids, axis=0)

    @staticmethod
    def _colliding_spans(pts: np.ndarray, span: np.ndarray, problem: Problem) -> list[int]:
        """Spans whose sampled polyline (with the chord from the previous sample) the problem's robot cannot follow:
        it meets an obstacle or, for a disc robot, comes closer than the radius (what ``fits`` says of each span,
        with the whole curve's clearance measured in one pass: segment i, from sample i to i + 1, is span[i + 1]'s)."""
        starts = np.flatnonzero(np.r_[True, span[1:] != span[:-1]])  # samples come span by span
        ends = np.r_[starts[1:], len(span)]
        grid = problem.map
        bad = {int(span[a]) for a, b in zip(starts, ends) if grid.first_collision(pts[max(a - 1, 0) : b]) >= 0}
        if problem.robot_radius > 0 and len(pts) > 1:
            bad.update(int(s) for s in np.unique(span[1:][~clear_segments(pts, problem)]))
        return sorted(bad)
