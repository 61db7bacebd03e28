"""Compilation off the clock: tiny problems of a run's own kind, and the ``warm_up`` calls made with them.

numba compiles a kernel (or loads it from its cache) on first call, which can take a minute; a run that pays for
it records a minute of "planning". So before a sandbox's first timed run of a configuration the harness warms
its planner, smoother, the referee and the metrics on a tiny problem of the same kind: the run's corner rule,
robot radius (the map grows so the disc fits) and headings, so the same Python branches reach the same kernels.
``python -m planbench.warmup`` (``make warm``) does it for every built-in plugin, filling numba's on-disk cache.
"""
from __future__ import annotations

import inspect
import math
import sys

import numpy as np

from planbench.core.gridmap import GridMap
from planbench.core.model import Path, Problem

BUILTIN_PACKAGES = frozenset({"planbench", "planbench_search", "planbench_aco", "planbench_smooth", "planbench_kinematic",
                              "planbench_ompl", "planbench_metrics"})  # what `make warm` warms (the plugins/ folder)
WARM_BUDGET = 0.2  # s: the budget a default warm-up plans with (anytime planners need one; the compiled code is the same)


def tiny_problem(like: Problem | None = None, size: int = 4) -> Problem:
    """An open ``size`` x ``size`` map (grown by the robot's radius so the disc fits at start and goal), corner to
    corner, with ``like``'s corner rule, robot radius and (facing the goal) headings where ``like`` has them."""
    if like is None:
        return tiny(size)
    return tiny(size, like.map.diagonal, float(like.robot_radius), like.start_heading is not None,
                like.goal_heading is not None)


def tiny(size: int = 4, diagonal: str = "no-cut", radius: float = 0.0, start_heading: bool = False,
         goal_heading: bool = False) -> Problem:
    """The tiny problem of one kind: corner rule, robot radius, and whether it fixes start and goal headings."""
    margin = max(0, math.ceil(radius - 0.5 - 1e-9)) + (1 if radius > 0 else 0)
    n = max(2, int(size)) + 2 * margin
    grid = GridMap(np.zeros((n, n), bool), name="warm-up", diagonal=diagonal)
    start, goal = (margin, margin), (n - 1 - margin, n - 1 - margin)
    toward = math.atan2(goal[1] - start[1], goal[0] - start[0])
    return Problem(grid, start, goal, toward if start_heading else None, toward if goal_heading else None,
                   name="warm-up", robot_radius=radius)


def tiny_path(problem: Problem) -> Path:
    """A grid path with one turn from start to goal of a ``tiny_problem``: along the start's row, then up the goal's column."""
    (sx, sy), (gx, gy) = problem.start, problem.goal
    step = 1 if gx >= sx else -1
    cells = [(x, sy) for x in range(sx, gx + step, step)]
    step = 1 if gy >= sy else -1
    cells += [(gx, y) for y in range(sy + step, gy + step, step)]
    return Path.from_cells(cells)


def takes_problem(method) -> bool:
    """Whether a (bound) ``warm_up`` accepts the tiny problem (plugins written before it was passed take none)."""
    try:
        params = inspect.signature(method).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD, p.VAR_POSITIONAL) for p in params)


def call_warm_up(obj, problem: Problem) -> None:
    """``obj.warm_up(problem)``, or ``obj.warm_up()`` for a plugin whose override takes no problem."""
    fn = getattr(obj, "warm_up", None)
    if fn is None:
        return
    fn(problem) if takes_problem(fn) else fn()


def warm_metric(metric, problem: Problem) -> None:
    """A metric's own ``warm_up`` when it has one, else the metric computed once on the tiny problem's path."""
    fn = getattr(metric, "warm_up", None)
    if callable(fn):
        fn()
    else:
        metric.fn(tiny_path(problem), problem)


def warm_referee(problem: Problem) -> None:
    """The referee's checks for this kind of problem (a disc robot's clearance test is a kernel of its own)."""
    from planbench.referee import check_path

    path = tiny_path(problem)
    check_path(path, problem)
    check_path(Path(path.points), problem)


def _builtin(obj) -> bool:
    mod = getattr(type(obj) if not isinstance(obj, type) else obj, "__module__", "") or ""
    return mod.split(".")[0] in BUILTIN_PACKAGES


def warm_builtins(stream=None) -> list[str]:
    """Warm every built-in planner, smoother and metric for a point and a disc robot, with and without headings
    (``make warm``): numba's cache then holds every kernel they use. Returns one line per warm-up that failed."""
    from planbench.registry import registry

    reg = registry()
    out = stream or sys.stderr
    kinds = [tiny(4), tiny(4, "cut", 0.0, True), tiny(4, "no-cut", 0.3, True), tiny(4, "cut", 0.3)]
    failed: list[str] = []
    for kind, table, make in (("planner", reg.planners, reg.planner), ("smoother", reg.smoothers, reg.smoother)):
        for name in sorted(table):
            try:
                cls = make(name)
                if not _builtin(cls):
                    continue
                obj = cls.configure({})
            except Exception as exc:
                failed.append(f"{kind} {name}: {type(exc).__name__}: {exc}")
                continue
            print(f"  warming {kind} {name}", file=out, flush=True)
            for problem in kinds:
                try:
                    if kind == "planner":
                        obj.prepare(problem.map)
                    call_warm_up(obj, problem)
                except Exception as exc:  # e.g. a planner that needs headings on a problem without: not a failure of ours
                    failed.append(f"{kind} {name} ({problem.robot_radius:g}): {type(exc).__name__}: {str(exc)[:120]}")
    for problem in kinds:
        warm_referee(problem)
        for name, metric in reg.metrics.items():
            try:
                warm_metric(metric, problem)
            except Exception as exc:
                failed.append(f"metric {name}: {type(exc).__name__}: {exc}")
    return failed


def main() -> int:
    """``python -m planbench.warmup``: compile and cache every built-in kernel (``make warm``)."""
    failed = warm_builtins()
    for line in failed:
        print(f"  (warm-up skipped) {line}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
