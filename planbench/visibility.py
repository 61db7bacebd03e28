"""The continuous optimum: the Euclidean shortest path among a problem's obstacle squares, the reference of the gap.

Point robot: A* over the visibility graph of the obstacle corners (exact). Under ``cut`` a path may pass between two
diagonally touching squares (through their shared corner), under ``no-cut`` it may not; in both it may graze corners
and run along obstacle sides (the referee's free space is open under ``no-cut``, so its paths come arbitrarily close
to such a path but never below it), never along a grid line between two obstacle squares.

Disc robot of radius r: an exact *lower bound*, the shortest path among the squares grown by a polygon inscribed in
the disc of radius ``rho`` = sqrt((r - CLEARANCE_TOL)^2 - (CLEARANCE_STEP / 2)^2). The referee measures clearance only
at samples at most CLEARANCE_STEP apart; between two samples a path can come nearer a corner by the sagitta, never
nearer than ``rho`` (a chord of length <= CLEARANCE_STEP whose ends lie outside a disc of radius r - tol stays outside
the concentric disc of radius rho). So every path the referee accepts avoids the squares grown by the disc of radius
rho, hence by any polygon inside that disc, and is no shorter than the shortest path around those polygons.

Both bounds subtract the referee's endpoint slack, 2 sqrt(2) ENDPOINT_TOL: a path may start and end up to
ENDPOINT_TOL (per axis) away from the cell centres, which could make it that much shorter (triangle inequality).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from planbench.core.model import Problem
from planbench.core.raycast import blocked as _cell
from planbench.referee import CLEARANCE_TOL, ENDPOINT_TOL

CHAMFER_STEPS = 4  # polygon edges per quarter of the robot's disc (the bound's gap to the true disc path: < 0.8 %)
CLEARANCE_STEP = 0.05  # = metrics.CLEARANCE_STEP, the referee's sample spacing (a test keeps them equal)
ENDPOINT_SLACK = 2.0 * math.sqrt(2.0) * ENDPOINT_TOL
_EPS = 1e-9  # geometric slack, always in the direction that can only lower the bound


@dataclass(frozen=True)
class ContinuousOptimum:
    """The reference length, the exact shortest length it is derived from, and the path that realises that length."""

    length: float  # exact - ENDPOINT_SLACK (>= 0): no path the referee accepts is shorter; inf when cut off
    exact: float  # the shortest path's length among the (grown) obstacles
    points: np.ndarray  # [N, 2] map coordinates of that path (empty when cut off)
    radius: float  # the growth rho used (0 for a point robot)


def disc_growth(robot_radius: float) -> float:
    """The radius every refereed disc path keeps from every obstacle square (see the module doc); 0 for a point."""
    r = float(robot_radius) - CLEARANCE_TOL
    return math.sqrt(max(r * r - (CLEARANCE_STEP / 2) ** 2, 0.0)) if r > 0 else 0.0


def solve(problem: Problem, upper: float = math.inf) -> ContinuousOptimum:
    """The continuous optimum of a problem; ``upper`` (a known valid path length, e.g. the grid optimum) prunes
    vertices that cannot lie on a shorter path."""
    m = problem.map
    occ = np.ascontiguousarray(m.occupied)
    rho = disc_growth(problem.robot_radius)
    s, g = problem.start_point.astype(np.float64), problem.goal_point.astype(np.float64)
    closed = not m.cut
    if rho > 0 and not (_point_free(occ, rho, s) and _point_free(occ, rho, g)):
        return ContinuousOptimum(math.inf, math.inf, np.zeros((0, 2)), rho)
    verts, normals = _vertices(occ, rho, closed)
    bound = upper + 1e-6 if math.isfinite(upper) else math.inf
    if math.isfinite(bound):  # an ellipse around start and goal holds every vertex of a path shorter than `upper`
        keep = np.hypot(*(verts - s).T) + np.hypot(*(verts - g).T) <= bound
        verts, normals = verts[keep], normals[keep]
    pts = np.ascontiguousarray(np.vstack([verts, s, g]))
    nrm = np.ascontiguousarray(np.vstack([normals, np.zeros((2, 4))]))
    length, parent = _astar(occ, pts, nrm, rho, closed, bound, CHAMFER_STEPS, *_axes(rho, CHAMFER_STEPS))
    if not math.isfinite(length):
        return ContinuousOptimum(math.inf, math.inf, np.zeros((0, 2)), rho)
    chain = [len(pts) - 1]
    while chain[-1] != len(pts) - 2:
        chain.append(int(parent[chain[-1]]))
    path = pts[chain[::-1]]
    return ContinuousOptimum(max(length - ENDPOINT_SLACK, 0.0), float(length), path, rho)


def _quadrant_dirs(rho: float) -> np.ndarray:
    """Unit directions (cos, sin) of the inscribed polygon's vertices in the first quadrant, 0 to 90 degrees."""
    a = np.linspace(0.0, math.pi / 2, CHAMFER_STEPS + 1)
    return np.stack([np.cos(a), np.sin(a)], axis=1)


def _vertices(occ: np.ndarray, rho: float, closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """Candidate bend points and, per point, the outward normals (n1, n2) of its two obstacle sides (zeros: any
    direction). A shortest path bends only at convex vertices of the (grown) obstacles."""
    h, w = occ.shape
    pad = np.ones((h + 2, w + 2), dtype=bool)  # outside the map counts as occupied
    pad[1:-1, 1:-1] = occ
    # Cell in each quadrant of lattice point (X, Y), X in 0..w, Y in 0..h: (sx, sy) -> occupied?
    q = {(sx, sy): pad[(1 if sy > 0 else 0):(h + 2 if sy > 0 else h + 1), (1 if sx > 0 else 0):(w + 2 if sx > 0 else w + 1)]
         for sx in (-1, 1) for sy in (-1, 1)}
    count = sum(v.astype(np.int64) for v in q.values())
    out_p, out_n = [], []
    if rho <= 0:
        for (sx, sy), cell in q.items():
            ys, xs = np.nonzero(cell & (count == 1))
            p = np.stack([xs, ys], axis=1).astype(np.float64)
            n = np.tile([-sx, 0.0, 0.0, -sy], (len(p), 1)).astype(np.float64)
            out_p.append(p)
            out_n.append(n)
        if not closed:  # two squares meeting at a corner: a path may pass through it and bend there
            pinch = (count == 2) & ((q[(1, 1)] & q[(-1, -1)]) | (q[(1, -1)] & q[(-1, 1)]))
            ys, xs = np.nonzero(pinch)
            out_p.append(np.stack([xs, ys], axis=1).astype(np.float64))
            out_n.append(np.zeros((len(xs), 4)))
        return np.vstack(out_p), np.vstack(out_n)
    dirs = _quadrant_dirs(rho)
    half = (math.pi / 2) / CHAMFER_STEPS / 2
    for (sx, sy), cell in q.items():
        ys, xs = np.nonzero(cell & ~q[(-sx, -sy)])  # the cell diagonally outward is free (else it covers the corner)
        if len(xs) == 0:
            continue
        c = np.stack([xs, ys], axis=1).astype(np.float64)
        for j, (cx, cy) in enumerate(dirs):
            p = c + rho * np.array([-sx * cx, -sy * cy])
            a1 = max(0.0, j * 2 * half - half)
            a2 = min(math.pi / 2, j * 2 * half + half)
            n = [-sx * math.cos(a1), -sy * math.sin(a1), -sx * math.cos(a2), -sy * math.sin(a2)]
            out_p.append(p)
            out_n.append(np.tile(n, (len(p), 1)))
    if not out_p:
        return np.zeros((0, 2)), np.zeros((0, 4))
    p, n = np.vstack(out_p), np.vstack(out_n)
    inside = (p[:, 0] >= rho - _EPS) & (p[:, 0] <= w - rho + _EPS) & (p[:, 1] >= rho - _EPS) & (p[:, 1] <= h - rho + _EPS)
    p, n = p[inside], n[inside]
    ok = _points_free(occ, rho, np.ascontiguousarray(p))
    return p[ok], n[ok]


# ---- compiled geometry -------------------------------------------------------------------------------------------

@numba.njit(cache=True)
def _los_point(occ, x0: float, y0: float, x1: float, y1: float, closed: bool) -> bool:
    """The segment stays in the closure of the free space (enters no square's interior, runs along no grid line
    between two squares) and, under ``closed`` (no-cut), passes through no corner where two squares touch diagonally."""
    if x1 < x0 or (x1 == x0 and y1 < y0):
        x0, x1 = x1, x0
        y0, y1 = y1, y0
    dx = x1 - x0
    dy = y1 - y0
    if dx == 0.0:
        if x0 == math.floor(x0):  # on a vertical grid line: needs a free square beside each stretch
            X = int(x0)
            for cy in range(int(math.floor(y0)), int(math.ceil(y1))):
                if _cell(occ, X - 1, cy) and _cell(occ, X, cy):
                    return False
                if closed and cy > y0 and cy < y1 and _pinch(occ, X, cy):
                    return False
            return True
        cx = int(math.floor(x0))
        for cy in range(int(math.floor(y0)), int(math.ceil(y1))):
            if _cell(occ, cx, cy):
                return False
        return True
    if dy == 0.0 and y0 == math.floor(y0):  # on a horizontal grid line
        Y = int(y0)
        for cx in range(int(math.floor(x0)), int(math.ceil(x1))):
            if _cell(occ, cx, Y - 1) and _cell(occ, cx, Y):
                return False
            if closed and cx > x0 and cx < x1 and _pinch(occ, cx, Y):
                return False
        return True
    for cx in range(int(math.floor(x0)), int(math.ceil(x1))):
        xa = max(x0, float(cx))
        xb = min(x1, float(cx + 1))
        ya = y0 + (xa - x0) * dy / dx
        yb = y0 + (xb - x0) * dy / dx
        lo = min(ya, yb)
        hi = max(ya, yb)
        if hi - lo < 1e-12:  # horizontal (not on a grid line here)
            if _cell(occ, cx, int(math.floor(lo))):
                return False
            continue
        rlo = math.floor(lo + 1e-12)
        rhi = math.ceil(hi - 1e-12)
        for cy in range(int(rlo), int(rhi)):
            # the open interior of square (cx, cy) meets the piece iff the y-overlap has positive length
            if min(hi, cy + 1.0) - max(lo, float(cy)) > 1e-12 and _cell(occ, cx, cy):
                return False
        if closed and cx + 1 < x1:  # a lattice point crossed on the column boundary x = cx + 1
            yy = y0 + (cx + 1 - x0) * dy / dx
            r = math.floor(yy + 0.5)
            if abs(yy - r) < 1e-12 and _pinch(occ, cx + 1, int(r)):
                return False
    return True


@numba.njit(cache=True, inline="always")
def _pinch(occ, X: int, Y: int) -> bool:
    """Two squares meet only at the corner (X, Y), diagonally."""
    a = _cell(occ, X - 1, Y - 1)
    b = _cell(occ, X, Y - 1)
    c = _cell(occ, X - 1, Y)
    d = _cell(occ, X, Y)
    return (a and d and not b and not c) or (b and c and not a and not d)


@numba.njit(cache=True, inline="always")
def _poly_support(nx: float, ny: float, rho: float, steps: int) -> float:
    """Support of the grown square (a unit square plus the inscribed 4*steps-gon of radius rho) about its centre."""
    best = -1e300
    for j in range(4 * steps):
        a = j * (math.pi / 2) / steps
        v = nx * math.cos(a) + ny * math.sin(a)
        if v > best:
            best = v
    return 0.5 * (abs(nx) + abs(ny)) + rho * best


def _axes(rho: float, steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The grown square's face normals over half a turn (P's edge normals, then 0 and 90 degrees) and its support."""
    a = np.r_[(np.arange(2 * steps) + 0.5) * (math.pi / 2) / steps, 0.0, math.pi / 2]
    axx, axy = np.cos(a), np.sin(a)
    hax = np.array([_poly_support(x, y, rho, steps) for x, y in zip(axx, axy)])
    return axx, axy, hax


@numba.njit(cache=True)
def _los_disc(occ, x0: float, y0: float, x1: float, y1: float, rho: float, steps: int, axx, axy, hax) -> bool:
    """The segment enters no grown square's interior (separating axes) and stays rho from the map edge."""
    h, w = occ.shape
    for x, y in ((x0, y0), (x1, y1)):
        if x < rho - 1e-9 or y < rho - 1e-9 or x > w - rho + 1e-9 or y > h - rho + 1e-9:
            return False
    ln = math.hypot(x1 - x0, y1 - y0)
    mx, my = 0.0, 0.0
    hm = 0.0
    if ln > 0:
        mx, my = -(y1 - y0) / ln, (x1 - x0) / ln
        hm = _poly_support(mx, my, rho, steps)
    nax = axx.shape[0]
    reach = rho + 1.0
    xlo = min(x0, x1)
    xhi = max(x0, x1)
    for cx in range(int(math.floor(xlo - reach)), int(math.floor(xhi + reach)) + 1):
        if cx < 0 or cx >= w:
            continue
        a = max(xlo, cx - reach)
        b = min(xhi, cx + 1 + reach)
        if a > b:
            continue
        if x1 != x0:
            ya = y0 + (a - x0) * (y1 - y0) / (x1 - x0)
            yb = y0 + (b - x0) * (y1 - y0) / (x1 - x0)
        else:
            ya, yb = y0, y1
        lo = min(ya, yb) - reach
        hi = max(ya, yb) + reach
        for cy in range(max(int(math.floor(lo)), 0), min(int(math.floor(hi)) + 1, h)):
            if not occ[cy, cx]:
                continue
            ox = cx + 0.5
            oy = cy + 0.5
            sep = False
            if ln > 0:
                s = mx * (x0 - ox) + my * (y0 - oy)
                if s >= hm - 1e-9 or s <= -hm + 1e-9:
                    sep = True
            if not sep:
                for k in range(nax):
                    p = axx[k] * (x0 - ox) + axy[k] * (y0 - oy)
                    q = axx[k] * (x1 - ox) + axy[k] * (y1 - oy)
                    if min(p, q) >= hax[k] - 1e-9 or max(p, q) <= -hax[k] + 1e-9:
                        sep = True
                        break
            if not sep:
                return False
    return True


@numba.njit(cache=True)
def _points_free_kernel(occ, rho: float, steps: int, pts, axx, axy, hax) -> np.ndarray:
    out = np.empty(pts.shape[0], dtype=np.bool_)
    for i in range(pts.shape[0]):
        out[i] = _los_disc(occ, pts[i, 0], pts[i, 1], pts[i, 0], pts[i, 1], rho, steps, axx, axy, hax)
    return out


def _points_free(occ: np.ndarray, rho: float, pts: np.ndarray) -> np.ndarray:
    """Per point, whether it lies in no grown square's interior and rho from the map edge."""
    return _points_free_kernel(occ, rho, CHAMFER_STEPS, pts, *_axes(rho, CHAMFER_STEPS))


def _point_free(occ: np.ndarray, rho: float, p: np.ndarray) -> bool:
    return bool(_points_free(occ, rho, np.ascontiguousarray(p.reshape(1, 2)))[0])


@numba.njit(cache=True, inline="always")
def _tangent(nrm, i: int, dx: float, dy: float) -> bool:
    """The line through vertex i along (dx, dy) does not enter its obstacle's interior: (n1.d)(n2.d) <= 0."""
    a = nrm[i, 0] * dx + nrm[i, 1] * dy
    b = nrm[i, 2] * dx + nrm[i, 3] * dy
    return a * b <= 1e-12 * (dx * dx + dy * dy)


@numba.njit(cache=True)
def _astar(occ, pts, nrm, rho: float, closed: bool, bound: float, steps: int, axx, axy, hax):
    """A* over the visibility graph, edges found when their tail is expanded: only bitangent edges (tangent at both
    ends) within ``bound`` whose line of sight holds. The last two points are start and goal."""
    n = pts.shape[0]
    s = n - 2
    t = n - 1
    g = np.full(n, np.inf)
    f = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    done = np.zeros(n, dtype=np.bool_)
    hgoal = np.empty(n)
    for i in range(n):
        hgoal[i] = math.hypot(pts[i, 0] - pts[t, 0], pts[i, 1] - pts[t, 1])
    anyway = np.zeros(n, dtype=np.bool_)
    for i in range(n):
        anyway[i] = nrm[i, 0] == 0.0 and nrm[i, 1] == 0.0 and nrm[i, 2] == 0.0 and nrm[i, 3] == 0.0
    g[s] = 0.0
    f[s] = hgoal[s]
    while True:
        u = -1
        best = np.inf
        for i in range(n):
            if not done[i] and f[i] < best:
                best = f[i]
                u = i
        if u < 0:
            return np.inf, parent
        if u == t:
            return g[t], parent
        done[u] = True
        ux = pts[u, 0]
        uy = pts[u, 1]
        for v in range(n):
            if done[v]:
                continue
            dx = pts[v, 0] - ux
            dy = pts[v, 1] - uy
            d = math.hypot(dx, dy)
            ng = g[u] + d
            if ng >= g[v] or ng + hgoal[v] > bound:
                continue
            if not anyway[u] and not _tangent(nrm, u, dx, dy):
                continue
            if not anyway[v] and not _tangent(nrm, v, dx, dy):
                continue
            if rho > 0:
                ok = _los_disc(occ, ux, uy, pts[v, 0], pts[v, 1], rho, steps, axx, axy, hax)
            else:
                ok = _los_point(occ, ux, uy, pts[v, 0], pts[v, 1], closed)
            if ok:
                g[v] = ng
                f[v] = ng + hgoal[v]
                parent[v] = u


def continuous_optimum(problem: Problem, upper: float | None = None) -> float:
    """The reference for a problem's headline gap: no path the referee accepts is shorter (see ``solve``); inf when
    the goal is cut off. ``upper`` is a valid path's length (default: the oracle's grid optimum), used to prune."""
    if upper is None:
        from planbench.oracle import optimum

        upper = optimum(problem)
    return solve(problem, upper if math.isfinite(upper) else math.inf).length
