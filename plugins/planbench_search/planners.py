"""Exact graph-search planners: the oracle behind every "gap to optimum"."""
from __future__ import annotations

import time

import numpy as np

from planbench.core.gridmap import GridMap
from planbench.core.interfaces import NoParams, Planner
from planbench.core.model import Path, PlanResult, Problem
from planbench_search import kernels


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
    """The map a grid search runs on: ``problem.free_map`` (the one ``prepare`` was given); a failed result when the
    disc does not fit at the start or goal."""
    m = problem.free_map
    for what, (x, y) in (("start", problem.start), ("goal", problem.goal)):
        if m.occupied[y, x]:
            reason = f"the robot (radius {problem.robot_radius:g}) does not fit at the {what} ({x},{y})"
            return PlanResult(None, "failed", np.array([np.nan]), 0, 0.0, {"reason": reason, "stopped_by": "done"})
    return m


class _GridSearch(Planner):
    """What the exact searches share: their per-map preparation (move masks) through ``prepare``."""

    Params = NoParams

    def prepare(self, grid: GridMap) -> None:
        """Build the move mask of the map as the robot sees it (the harness passes ``problem.free_map``) once per map,
        outside every run's clock."""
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
        # grid moves from the (inflated, for a disc) move mask; shortcuts judged against the map's own obstacles
        length, expanded, ws.heap = kernels.thetastar(problem.map.occupied, m.cut, m.move_mask, sx, sy, gx, gy, ws.g,
                                                      ws.parent, ws.heap, float(problem.robot_radius))
        res = _result(problem, length, ws.parent, expanded, t0)
        if res.path is not None:  # any-angle: a polyline through cell centres, not a grid path
            res.path = Path(points=res.path.points)
        return res


def distances_to(grid, goal: tuple[int, int]) -> np.ndarray:
    """Obstacle-aware distance [H, W] from every cell to ``goal`` (one reverse Dijkstra)."""
    return kernels.distance_field(grid.move_mask, grid.height, grid.width, int(goal[0]), int(goal[1]))
