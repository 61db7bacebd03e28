"""Exact graph-search planners: the oracle behind every "gap to optimum"."""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from planbench.core.interfaces import NoParams, Planner
from planbench.core.model import Path, PlanResult, Problem
from planbench_search import kernels


def _result(problem: Problem, length: float, parent: np.ndarray, expanded: int, t0: float) -> PlanResult:
    """Wrap a kernel's answer; the path is traced only when the goal was reached."""
    m = problem.map
    elapsed = time.perf_counter() - t0
    if not np.isfinite(length):
        return PlanResult(None, "failed", np.array([np.nan]), 1, elapsed, {"expanded": int(expanded), "reason": "goal unreachable"})
    (sx, sy), (gx, gy) = problem.start, problem.goal
    cells = kernels.trace(parent, m.width, sx, sy, gx, gy)
    return PlanResult(Path.from_cells(cells), "solved", np.array([length]), 1, elapsed, {"expanded": int(expanded), "cost": float(length)})


class AStar(Planner):
    """A* on the 8-connected grid with the octile heuristic; exact under the map's corner rule."""

    name = "astar"
    Params = NoParams
    heuristic = kernels.H_OCTILE

    def plan(self, problem: Problem, *, seed: int = 0, budget: float | None = None) -> PlanResult:
        t0 = time.perf_counter()
        (sx, sy), (gx, gy) = problem.start, problem.goal
        ws = kernels.Workspace.for_shape(problem.map.height, problem.map.width)
        m = problem.map
        length, expanded, ws.heap = kernels.astar(
            m.move_mask, m.width, sx, sy, gx, gy, self.heuristic, ws.g, ws.parent, ws.heap
        )
        return _result(problem, length, ws.parent, expanded, t0)


class Dijkstra(AStar):
    """Dijkstra on the 8-connected grid (A* with a zero heuristic); the reference for A*."""

    name = "dijkstra"
    heuristic = kernels.H_NONE


class ThetaStar(Planner):
    """Theta* (Nash et al. 2007), any-angle: parents by line of sight; never longer than A*."""

    name = "thetastar"
    Params = NoParams

    def plan(self, problem: Problem, *, seed: int = 0, budget: float | None = None) -> PlanResult:
        t0 = time.perf_counter()
        (sx, sy), (gx, gy) = problem.start, problem.goal
        ws = kernels.Workspace.for_shape(problem.map.height, problem.map.width)
        m = problem.map
        length, expanded, ws.heap = kernels.thetastar(m.occupied, m.cut, m.move_mask, sx, sy, gx, gy, ws.g, ws.parent, ws.heap)
        res = _result(problem, length, ws.parent, expanded, t0)
        if res.path is not None:  # any-angle: a polyline through cell centres, not a grid path
            res.path = Path(points=res.path.points)
        return res


def distances_to(grid, goal: tuple[int, int]) -> np.ndarray:
    """Obstacle-aware distance [H, W] from every cell to ``goal`` (one reverse Dijkstra)."""
    return kernels.distance_field(grid.move_mask, grid.height, grid.width, int(goal[0]), int(goal[1]))
