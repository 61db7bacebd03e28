"""Exact optima from the registered graph-search oracle (the ``astar`` planner)."""
from __future__ import annotations

import math

from planbench.core.model import Problem
from planbench.errors import ProblemError
from planbench.registry import registry

ORACLE = "astar"


def optimum(problem: Problem) -> float:
    """The exact 8-connected optimum under the problem's corner rule, or inf when the goal is cut off.

    For a disc robot (``problem.robot_radius`` > 0) it is the optimum on the map inflated by the radius
    (``GridMap.inflated``): the shortest grid path whose every move keeps that clearance."""
    res = registry().planner(ORACLE)().plan(problem)
    return float(res.path.length) if res.path is not None else math.inf


def require_reachable(problem: Problem) -> float:
    """The optimum, or a ProblemError saying the goal cannot be reached under this corner rule (and robot)."""
    best = optimum(problem)
    if not math.isfinite(best):
        other = "cut" if problem.map.diagonal == "no-cut" else "no-cut"
        if problem.robot_radius > 0:
            raise ProblemError(
                f"goal {problem.goal} is unreachable from start {problem.start} on map {problem.map.name!r} for a robot "
                f"of radius {problem.robot_radius:g} under the {problem.map.diagonal} corner rule (a smaller robot_radius "
                "or other cells)"
            )
        raise ProblemError(
            f"goal {problem.goal} is unreachable from start {problem.start} on map {problem.map.name!r} "
            f"under the {problem.map.diagonal} corner rule (try --corner {other} or other cells)"
        )
    return best
