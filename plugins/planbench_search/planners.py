"""Exact graph-search planners: the oracle behind every "gap to optimum"."""
from __future__ import annotations

import math
import time

import numba
import numpy as np

from planbench.core.gridmap import GridMap
from planbench.core.interfaces import NoParams, Planner
from planbench.core.model import Path, PlanResult, Problem
from planbench_search import kernels
from planbench_search.kernels import COST, DX, DY, _grow, _pop, _push


def _result(problem: Problem, length: float, parent: np.ndarray, expanded: int, t0: float) -> PlanResult:
    """Wrap a kernel's answer; the path is traced only when the goal was reached."""
    m = problem.map
    elapsed = time.perf_counter() - t0
    if not np.isfinite(length):
        reason = "goal unreachable" + (f" for a robot of radius {problem.robot_radius:g}" if problem.robot_radius > 0 else "")
        return PlanResult(None, "failed", np.array([np.nan]), 1, elapsed,
                          {"expanded": int(expanded), "reason": reason, "stopped_by": "done"})
    (sx, sy), (gx, gy) = problem.start, problem.goal
    cells = kernels.trace(parent, m.width, sx, sy, gx, gy)
    return PlanResult(Path.from_cells(cells), "solved", np.array([length]), 1, elapsed,
                      {"expanded": int(expanded), "cost": float(length), "stopped_by": "done"})


def search_map(problem: Problem) -> GridMap | PlanResult:
    """The map a grid search runs on: the problem's, inflated by its robot radius; a failed result when the
    disc does not fit at the start or goal."""
    m = problem.map.inflated(problem.robot_radius)
    for what, (x, y) in (("start", problem.start), ("goal", problem.goal)):
        if m.occupied[y, x]:
            reason = f"the robot (radius {problem.robot_radius:g}) does not fit at the {what} ({x},{y})"
            return PlanResult(None, "failed", np.array([np.nan]), 0, 0.0, {"reason": reason, "stopped_by": "done"})
    return m


class _GridSearch(Planner):
    """What the exact searches share: their per-map preparation (move masks) through ``prepare``."""

    Params = NoParams

    def prepare(self, grid: GridMap) -> None:
        """Build the map's move mask once per map, outside every run's clock."""
        grid.move_mask


class AStar(_GridSearch):
    """A* on the 8-connected grid with the octile heuristic; exact under the map's corner rule (and robot radius)."""

    name = "astar"
    heuristic = kernels.H_OCTILE

    def plan(self, problem: Problem, *, seed: int = 0, budget: float | None = None) -> PlanResult:
        t0 = time.perf_counter()
        m = search_map(problem)
        if isinstance(m, PlanResult):
            return m
        (sx, sy), (gx, gy) = problem.start, problem.goal
        ws = kernels.Workspace.for_shape(m.height, m.width)
        length, expanded, ws.heap = kernels.astar(
            m.move_mask, m.width, sx, sy, gx, gy, self.heuristic, ws.g, ws.parent, ws.heap
        )
        return _result(problem, length, ws.parent, expanded, t0)


class Dijkstra(AStar):
    """Dijkstra on the 8-connected grid (A* with a zero heuristic); the reference for A*."""

    name = "dijkstra"
    heuristic = kernels.H_NONE


class ThetaStar(_GridSearch):
    """Theta* (Nash et al. 2007), any-angle: parents by line of sight; never longer than A*.

    For a disc robot the line of sight is the disc's: a shortcut is taken only when its whole segment keeps
    the robot radius from every obstacle square and the map edge."""

    name = "thetastar"

    def plan(self, problem: Problem, *, seed: int = 0, budget: float | None = None) -> PlanResult:
        t0 = time.perf_counter()
        m = search_map(problem)
        if isinstance(m, PlanResult):
            return m
        (sx, sy), (gx, gy) = problem.start, problem.goal
        ws = kernels.Workspace.for_shape(m.height, m.width)
        if problem.robot_radius > 0:
            length, expanded, ws.heap = thetastar_disc(problem.map.occupied, m.move_mask, float(problem.robot_radius),
                                                       sx, sy, gx, gy, ws.g, ws.parent, ws.heap)
        else:
            length, expanded, ws.heap = kernels.thetastar(m.occupied, m.cut, m.move_mask, sx, sy, gx, gy, ws.g, ws.parent,
                                                          ws.heap)
        res = _result(problem, length, ws.parent, expanded, t0)
        if res.path is not None:  # any-angle: a polyline through cell centres, not a grid path
            res.path = Path(points=res.path.points)
        return res


def distances_to(grid, goal: tuple[int, int]) -> np.ndarray:
    """Obstacle-aware distance [H, W] from every cell to ``goal`` (one reverse Dijkstra)."""
    return kernels.distance_field(grid.move_mask, grid.height, grid.width, int(goal[0]), int(goal[1]))


@numba.njit(cache=True)
def _box_distance(px, py, qx, qy, bx, by) -> float:
    """Exact distance from segment p-q to the unit square [bx, bx+1] x [by, by+1] (0 when they meet)."""
    t0, t1 = 0.0, 1.0
    hit = True
    for axis in range(2):
        d = qx - px if axis == 0 else qy - py
        a = px if axis == 0 else py
        low = bx if axis == 0 else by
        if d == 0.0:
            if a < low or a > low + 1.0:
                hit = False
            continue
        ta = (low - a) / d
        tb = (low + 1.0 - a) / d
        if ta > tb:
            ta, tb = tb, ta
        t0 = max(t0, ta)
        t1 = min(t1, tb)
    if hit and t0 <= t1:
        return 0.0
    best = np.inf
    for k in range(2):  # segment ends to the square
        x = px if k == 0 else qx
        y = py if k == 0 else qy
        ex = max(bx - x, 0.0, x - bx - 1.0)
        ey = max(by - y, 0.0, y - by - 1.0)
        best = min(best, math.hypot(ex, ey))
    dx = qx - px
    dy = qy - py
    n = dx * dx + dy * dy
    for cx in range(2):  # square corners to the segment
        for cy in range(2):
            x = bx + cx
            y = by + cy
            t = 0.0 if n == 0.0 else min(1.0, max(0.0, ((x - px) * dx + (y - py) * dy) / n))
            best = min(best, math.hypot(x - px - t * dx, y - py - t * dy))
    return best


@numba.njit(cache=True)
def disc_sight(occ, x0, y0, x1, y1, r) -> bool:
    """Whether the segment between the centres of cells (x0, y0) and (x1, y1) keeps clearance ``r`` from every
    occupied square and the map edge: each column the widened segment crosses, only the rows it can reach."""
    h, w = occ.shape
    ax, ay, bx, by = x0 + 0.5, y0 + 0.5, x1 + 0.5, y1 + 0.5
    for cx in range(int(math.floor(min(ax, bx) - r)), int(math.floor(max(ax, bx) + r)) + 1):
        if ax == bx:
            ylo, yhi = min(ay, by), max(ay, by)
        else:
            ta = min(1.0, max(0.0, (cx - r - ax) / (bx - ax)))
            tb = min(1.0, max(0.0, (cx + 1.0 + r - ax) / (bx - ax)))
            ya, yb = ay + ta * (by - ay), ay + tb * (by - ay)
            ylo, yhi = min(ya, yb), max(ya, yb)
        for cy in range(int(math.floor(ylo - r)), int(math.floor(yhi + r)) + 1):
            if cx < 0 or cy < 0 or cx >= w or cy >= h or occ[cy, cx]:
                if _box_distance(ax, ay, bx, by, float(cx), float(cy)) < r:
                    return False
    return True


@numba.njit(cache=True)
def thetastar_disc(occ, mask, r, sx, sy, gx, gy, g, parent, heap):
    """Theta* with re-opening for a disc robot: grid moves from the inflated move mask, shortcuts by ``disc_sight``
    (the search of ``kernels.thetastar`` with the disc's line of sight)."""
    h, w = occ.shape
    g[:] = np.inf
    s = sy * w + sx
    goal = gy * w + gx
    g[s] = 0.0
    parent[s] = s
    n = _push(heap, 0, math.hypot(gx - sx, gy - sy), 0.0, s)
    expanded = 0
    while n > 0:
        f_min = heap[0, 0]
        u = int(heap[0, 2])
        gu = heap[0, 1]
        n = _pop(heap, n)
        if gu > g[u]:
            continue
        if f_min >= g[goal] - 1e-12:
            break
        expanded += 1
        ux = u % w
        uy = u // w
        p = parent[u]
        px = p % w
        py = p // w
        moves = mask[u]
        for d in range(8):
            if not (moves >> d) & 1:
                continue
            vx = ux + DX[d]
            vy = uy + DY[d]
            v = vy * w + vx
            cand = gu + COST[d]
            par = u
            if p != u:
                via = g[p] + math.hypot(vx - px, vy - py)
                if via < cand and via < g[v] - 1e-12 and disc_sight(occ, px, py, vx, vy, r):
                    cand = via
                    par = p
            if cand < g[v] - 1e-12:
                g[v] = cand
                parent[v] = par
                if n == heap.shape[0]:
                    heap = _grow(heap)
                n = _push(heap, n, cand + math.hypot(gx - vx, gy - vy), cand, v)
    return g[goal], expanded, heap
