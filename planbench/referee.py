"""The referee: re-checks every path against its problem; a planner's claims are never trusted."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planbench.plaintext import plain
from planbench.core.gridmap import MOVES
from planbench.core.model import Path, Problem

ENDPOINT_TOL = 1e-6
_DIRECTION = np.zeros((3, 3), dtype=np.int64)  # [dy + 1, dx + 1] -> the move's code in GridMap.move_mask
for _d, (_dx, _dy) in enumerate(MOVES):
    _DIRECTION[_dy + 1, _dx + 1] = _d
HEADING_TOL = 1e-3  # rad, for claimed start/goal headings
CURVATURE_SLACK = 1.02  # 2 % over 1/r covers sampling of a curve that is exactly at the limit
CLEARANCE_TOL = 1e-9  # cells, for a disc robot's clearance (rounding only: the robot must fit)


@dataclass(frozen=True)
class Verdict:
    """The referee's answer: valid or not, and why not."""

    valid: bool
    reason: str = ""

    def __bool__(self) -> bool:
        return self.valid


def wrap_angle(a: np.ndarray | float):
    """Angle(s) wrapped to [-pi, pi)."""
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


_wrap = wrap_angle


def mean_headings(headings: np.ndarray) -> np.ndarray:
    """Heading halfway along each segment (the chord of a circular arc runs along it), wrap-aware."""
    return headings[:-1] + _wrap(np.diff(headings)) / 2


def check_path(path: Path | None, problem: Problem) -> Verdict:
    """Validate endpoints, grid moves, exact collision freedom of every segment, and claimed kinematics."""
    if path is None:
        return Verdict(False, "no path")
    pts = path.points
    m = problem.map
    if len(pts) == 0:
        return Verdict(False, "empty path")
    if not np.all(np.isfinite(pts)):
        return Verdict(False, "path has non-finite coordinates")
    if np.abs(pts[0] - problem.start_point).max() > ENDPOINT_TOL:
        return Verdict(False, f"path starts at {plain(np.round(pts[0] - 0.5, 6))}, not at the start {plain(problem.start)}")
    if np.abs(pts[-1] - problem.goal_point).max() > ENDPOINT_TOL:
        return Verdict(False, f"path ends at {plain(np.round(pts[-1] - 0.5, 6))}, not at the goal {plain(problem.goal)}")
    if path.cells is not None:
        v = _check_cells(path, problem)
        if not v:
            return v
    hit = m.first_collision(pts)
    if hit >= 0:
        a, b = pts[hit] - 0.5, pts[hit + 1] - 0.5
        return Verdict(
            False,
            f"segment {hit} from ({a[0]:.3f},{a[1]:.3f}) to ({b[0]:.3f},{b[1]:.3f}) hits an obstacle or the map edge ({m.diagonal} rule)",
        )
    if problem.robot_radius > 0:
        v = _check_clearance(path, problem)
        if not v:
            return v
    if path.headings is not None:
        v = _check_headings(path, problem)
        if not v:
            return v
    return Verdict(True)


def fits(points, problem: Problem) -> bool:
    """The problem's robot can follow this polyline: no segment meets an obstacle or the map edge (corner rule
    included) and, for a disc robot, the clearance on the referee's own samples is at least its radius.

    What a smoother checks a piece of curve with, so what it keeps is what the referee accepts."""
    pts = np.asarray(points, dtype=np.float64)
    if problem.map.first_collision(pts) >= 0:
        return False
    return problem.robot_radius <= 0 or _keeps_radius(_samples(pts), problem)


def clear_segments(points, problem: Problem) -> np.ndarray:
    """Per segment of a polyline, whether the problem's robot keeps its radius along it: its smallest clearance on
    the referee's samples of it (both ends included) is at least the radius. All True for a point robot.

    One pass over the whole polyline: a stretch whose segments are all clear is one ``fits`` accepts (the same
    samples and values; ``fits`` itself measures only the samples that can hold the minimum)."""
    from planbench.metrics import CLEARANCE_STEP, sample_polyline  # metrics imports this module

    pts = np.asarray(points, dtype=np.float64)
    if problem.robot_radius <= 0 or len(pts) < 2:
        return np.ones(max(len(pts) - 1, 0), dtype=bool)
    samples, owner = sample_polyline(pts, CLEARANCE_STEP, with_segments=True)
    clear = problem.map.clearance(samples)
    starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])  # samples come segment by segment
    own = np.minimum.reduceat(clear, starts)  # each segment's samples (segment 0's include the first vertex)
    ends = np.r_[starts[1:] - 1, len(clear) - 1]  # each segment's last sample: its end vertex
    own[1:] = np.minimum(own[1:], clear[ends[:-1]])  # a segment starts where the previous one ends
    return own >= problem.robot_radius - CLEARANCE_TOL


def _samples(points) -> np.ndarray:
    """The points the referee measures a polyline's clearance at (the report's `min clearance` uses the same)."""
    from planbench.metrics import CLEARANCE_STEP, sample_polyline  # metrics imports this module

    return sample_polyline(points, CLEARANCE_STEP)


def _keeps_radius(samples: np.ndarray, problem: Problem) -> bool:
    return problem.map.min_clearance(samples) >= problem.robot_radius - CLEARANCE_TOL


def _check_clearance(path: Path, problem: Problem) -> Verdict:
    """A disc robot fits along the path: the clearance the report measures (the same samples) is at least its radius."""
    pts = _samples(path.points)
    r = problem.robot_radius
    if _keeps_radius(pts, problem):
        return Verdict(True)
    clear = problem.map.clearance(pts)  # only for a refused path: where it comes too close
    i = int(np.argmin(clear))
    x, y = pts[i] - 0.5
    return Verdict(False, f"the robot (radius {r:g}) does not fit: the path passes {clear[i]:.3f} cells from an obstacle "
                          f"or the map edge at ({x:.2f},{y:.2f})")


def _check_cells(path: Path, problem: Problem) -> Verdict:
    """Every cell free and every step a legal move under the map's corner rule (vectorised: runs per path)."""
    cells = path.cells
    m = problem.map
    if len(cells) != len(path.points) or np.abs(cells + 0.5 - path.points).max() > ENDPOINT_TOL:
        return Verdict(False, "grid path cells do not match its waypoints")
    x, y = cells[:, 0], cells[:, 1]
    inside = (x >= 0) & (y >= 0) & (x < m.width) & (y < m.height)
    free = inside.copy()
    free[inside] = ~m.occupied[y[inside], x[inside]]
    if not free.all():
        i = int(np.flatnonzero(~free)[0])
        return Verdict(False, f"cell {i} ({x[i]},{y[i]}) is an obstacle or outside the map")
    steps = np.diff(cells, axis=0)
    if len(steps) == 0:
        return Verdict(True)
    dx, dy = steps[:, 0], steps[:, 1]
    unit = np.maximum(np.abs(dx), np.abs(dy)) == 1
    if not unit.all():
        i = int(np.flatnonzero(~unit)[0])
        return Verdict(False, f"step {i} from ({x[i]},{y[i]}) to ({x[i] + dx[i]},{y[i] + dy[i]}) is not a move to a neighbouring cell")
    direction = _DIRECTION[dy + 1, dx + 1]
    legal = (m.move_mask[y[:-1] * m.width + x[:-1]] >> direction) & 1 == 1
    if not legal.all():
        i = int(np.flatnonzero(~legal)[0])
        return Verdict(False, f"step {i} from ({x[i]},{y[i]}) to ({x[i] + dx[i]},{y[i] + dy[i]}) cuts an obstacle corner ({m.diagonal} rule)")
    return Verdict(True)


def _check_headings(path: Path, problem: Problem) -> Verdict:
    h = path.headings
    pts = path.points
    if len(h) != len(pts):
        return Verdict(False, f"path claims {len(h)} headings for {len(pts)} waypoints")
    if problem.start_heading is not None and abs(_wrap(h[0] - problem.start_heading)) > HEADING_TOL:
        return Verdict(False, f"path starts with heading {h[0]:.4f}, the problem asks {problem.start_heading:.4f}")
    if problem.goal_heading is not None and abs(_wrap(h[-1] - problem.goal_heading)) > HEADING_TOL:
        return Verdict(False, f"path ends with heading {h[-1]:.4f}, the problem asks {problem.goal_heading:.4f}")
    seg = np.diff(pts, axis=0)
    ds = np.hypot(seg[:, 0], seg[:, 1])
    dth = np.abs(_wrap(np.diff(h)))
    moving = ds > 1e-9
    if np.any(dth[~moving] > HEADING_TOL):
        i = int(np.flatnonzero(~moving & (dth > HEADING_TOL))[0])
        return Verdict(False, f"heading turns in place at waypoint {i}")
    # Each chord must run along the mean heading, forward or in reverse, within half the turn made.
    mid = mean_headings(h)
    chord = np.arctan2(seg[:, 1], seg[:, 0])
    off = np.abs(_wrap(chord - mid))
    off = np.minimum(off, np.pi - off)
    bad = moving & (off > dth / 2 + 0.05)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        return Verdict(False, f"segment {i} moves sideways to its heading (off by {off[i]:.3f} rad)")
    if path.min_turn_radius is not None and path.min_turn_radius > 0:
        kappa = np.where(moving, dth / np.maximum(ds, 1e-12), 0.0)
        limit = CURVATURE_SLACK / path.min_turn_radius
        if np.any(kappa > limit):
            i = int(np.argmax(kappa))
            return Verdict(False, f"turn at segment {i} has radius {1 / kappa[i]:.3f} < claimed minimum {path.min_turn_radius:.3f}")
    return Verdict(True)
