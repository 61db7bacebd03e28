"""Exact segment-versus-grid collision test (compiled), shared by the referee and any-angle search.

Cell (x, y) is the square [x, x+1] x [y, y+1]; everything outside the map counts as occupied.
Two readings of "touching", one per corner rule:
- ``closed`` (the ``no-cut`` rule): a segment collides when it meets an occupied square at all,
  even at a single boundary point. A diagonal grid move past an obstacle corner, or a squeeze
  through the zero-width gap of two obstacles that meet at a corner, is therefore a collision.
- open (the ``cut`` rule): a segment collides only when it enters an occupied square's interior or runs
  along a grid line between two occupied squares (inside a wall), so grazing corners and running along an
  obstacle's side are allowed, as in paper-style ACO grids.
The test walks the columns the segment spans and, per column, the exact row interval; values within
1e-9 of a grid line are snapped onto it so that cell-centre arithmetic is exact.
"""
from __future__ import annotations

import math

import numba
import numpy as np

_SNAP = 1e-9


@numba.njit(cache=True, inline="always")
def _snap(v: float) -> float:
    r = math.floor(v + 0.5)
    if abs(v - r) < _SNAP:
        return r
    return v


@numba.njit(cache=True, inline="always")
def blocked(occ, cx: int, cy: int) -> bool:
    """Square (cx, cy) is occupied or outside the map (the outside counts as occupied)."""
    h, w = occ.shape
    if cx < 0 or cy < 0 or cx >= w or cy >= h:
        return True
    return occ[cy, cx]


@numba.njit(cache=True)
def _between_blocked(occ, line: int, lo: float, hi: float, vertical: bool) -> bool:
    """A stretch of the grid line ``line`` from lo to hi has an obstacle square on both sides somewhere."""
    for c in range(int(math.floor(lo)), int(math.ceil(hi))):
        if min(hi, c + 1.0) - max(lo, float(c)) <= 0.0:
            continue
        if vertical and blocked(occ, line - 1, c) and blocked(occ, line, c):
            return True
        if not vertical and blocked(occ, c, line - 1) and blocked(occ, c, line):
            return True
    return False


@numba.njit(cache=True)
def segment_collides(occ, x0: float, y0: float, x1: float, y1: float, closed: bool) -> bool:
    """True when the segment (x0,y0)-(x1,y1) meets an occupied cell under the given touching rule."""
    x0 = _snap(x0)
    y0 = _snap(y0)
    x1 = _snap(x1)
    y1 = _snap(y1)
    if x1 < x0:
        x0, x1 = x1, x0
        y0, y1 = y1, y0
    dx = x1 - x0
    dy = y1 - y0
    if closed:
        cx_lo = int(math.ceil(x0)) - 1
        cx_hi = int(math.floor(x1))
    elif dx > 0.0:
        cx_lo = int(math.floor(x0))
        cx_hi = int(math.ceil(x1)) - 1
    else:
        if x0 == math.floor(x0):
            # Vertical segment on a grid line touches no open cell; it may run along an obstacle's side, never
            # between two obstacle squares (inside a wall).
            return _between_blocked(occ, int(x0), min(y0, y1), max(y0, y1), True)
        cx_lo = int(math.floor(x0))
        cx_hi = cx_lo
    for cx in range(cx_lo, cx_hi + 1):
        if dx > 0.0:
            xa = max(x0, float(cx))
            xb = min(x1, float(cx + 1))
            ya = _snap(y0 + (xa - x0) * dy / dx)
            yb = _snap(y0 + (xb - x0) * dy / dx)
        else:
            ya = y0
            yb = y1
        if yb < ya:
            ya, yb = yb, ya
        if closed:
            cy_lo = int(math.ceil(ya)) - 1
            cy_hi = int(math.floor(yb))
        elif yb > ya:
            cy_lo = int(math.floor(ya))
            cy_hi = int(math.ceil(yb)) - 1
        else:
            if ya == math.floor(ya):
                if _between_blocked(occ, int(ya), xa, xb, False):
                    return True  # along a grid line between two obstacle squares
                continue
            cy_lo = int(math.floor(ya))
            cy_hi = cy_lo
        for cy in range(cy_lo, cy_hi + 1):
            if blocked(occ, cx, cy):
                return True
    return False


@numba.njit(cache=True)
def polyline_collides(occ, pts, closed: bool) -> int:
    """Index of the first colliding segment of an [N, 2] polyline, or -1 when it is free."""
    for i in range(pts.shape[0] - 1):
        if segment_collides(occ, pts[i, 0], pts[i, 1], pts[i + 1, 0], pts[i + 1, 1], closed):
            return i
    return -1


def as_points(pts) -> np.ndarray:
    """Waypoints as a C-contiguous float64 [N, 2] array, the layout the kernels expect."""
    return np.ascontiguousarray(np.asarray(pts, dtype=np.float64).reshape(-1, 2))


@numba.njit(cache=True, inline="always")
def _clearance_point(occ, px: float, py: float) -> float:
    """Exact distance from (px, py) to the nearest occupied square or the map edge.

    Searches rings of cells around the point's cell, stopping once a ring cannot hold anything
    closer than the best found (a square k rings away is at least k - 1 away).
    """
    h, w = occ.shape
    best = min(min(px, w - px), min(py, h - py))  # the outside of the map is a wall
    if best <= 0.0:
        return 0.0
    cx = int(math.floor(px))
    cy = int(math.floor(py))
    r = 0
    while r - 1 < best and r <= max(h, w):
        for y in range(cy - r, cy + r + 1):
            if y < 0 or y >= h:
                continue
            step = 1 if (y == cy - r or y == cy + r) else 2 * r
            x = cx - r
            while x <= cx + r:
                if 0 <= x < w and occ[y, x]:
                    gx = max(x - px, 0.0, px - (x + 1))
                    gy = max(y - py, 0.0, py - (y + 1))
                    d = math.sqrt(gx * gx + gy * gy)
                    if d < best:
                        best = d
                x += step if step > 0 else 1
        r += 1
    return best


@numba.njit(cache=True)
def clearance_at(occ, pts):
    """Exact distance from each point to the nearest occupied square or the map edge."""
    out = np.empty(pts.shape[0])
    for i in range(pts.shape[0]):
        out[i] = _clearance_point(occ, pts[i, 0], pts[i, 1])
    return out


_HALF_DIAGONAL = math.sqrt(0.5)
_BOUND_SLACK = 1e-9  # far above the rounding of the bounds, far below any clearance that matters


@numba.njit(cache=True, inline="always")
def _clearance_bounds(dist, px: float, py: float) -> tuple[float, float]:
    """Lower and upper bounds on the exact clearance of (px, py), from the centre distance of its cell.

    With D the distance from the cell's centre c to the nearest occupied centre and e = |p - c|,
    every occupied square is at least D - e - sqrt(1/2) away (a square's points lie within sqrt(1/2)
    of its centre) and that nearest one at most D + e - 1/2 (it holds the disc of radius 1/2).
    """
    h, w = dist.shape
    edge = min(min(px, w - px), min(py, h - py))
    if edge <= 0.0:
        return 0.0, 0.0
    cx = min(max(int(math.floor(px)), 0), w - 1)
    cy = min(max(int(math.floor(py)), 0), h - 1)
    d = dist[cy, cx]
    e = math.hypot(px - (cx + 0.5), py - (cy + 0.5))
    lo = min(edge, max(d - e - _HALF_DIAGONAL, 0.0))
    hi = min(edge, max(d + e - 0.5, 0.0))
    return lo, hi


@numba.njit(cache=True)
def min_clearance_at(occ, dist, pts) -> float:
    """The smallest ``clearance_at`` over the points, computed exactly only where the minimum can be.

    ``dist`` is the map's centre-distance field (GridMap.centre_distance). A first pass takes the
    smallest upper bound; a point whose lower bound exceeds it (or the best exact value so far) cannot
    hold the minimum and is skipped, so the result is exactly the minimum of the exact values.
    """
    n = pts.shape[0]
    if n == 0:
        return np.inf
    low = np.empty(n)
    cut = np.inf
    for i in range(n):
        lo, hi = _clearance_bounds(dist, pts[i, 0], pts[i, 1])
        low[i] = lo
        cut = min(cut, hi)
    cut += _BOUND_SLACK
    best = np.inf
    for i in range(n):
        if low[i] - _BOUND_SLACK > min(cut, best):
            continue
        d = _clearance_point(occ, pts[i, 0], pts[i, 1])
        if d < best:
            best = d
            if best <= 0.0:
                break  # nothing is closer than touching
    return best
