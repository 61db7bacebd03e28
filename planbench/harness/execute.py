"""Execute one task in the current process: the same code path for every executor."""
from __future__ import annotations

import math
import os
import socket
import time
from typing import Any

from planbench.errors import PlanbenchError
from planbench.evaluate import run_once
from planbench.harness.tasks import Task

_planners: dict[tuple, Any] = {}
_warm: set[tuple] = set()
_prepared: dict[tuple[int, int], tuple] = {}  # (planner, map) ids -> both, kept so an id is never reused meanwhile
PREPARED_MAX = 256


def prepare_for(planner, problem) -> None:
    """Off every run's clock: ``planner.prepare(problem.free_map)`` (the map as the robot sees it, inflated once per
    map and radius, with its move mask) once per map content and planner object in this process. A prepare that
    raises fails this run with its reason and is tried again on the next run."""
    grid = problem.free_map
    grid.move_mask
    key = (id(planner), id(grid))
    if key not in _prepared:
        try:
            planner.prepare(grid)
        except (PlanbenchError, MemoryError, KeyboardInterrupt):
            raise
        except Exception as exc:
            raise PlanbenchError(f"planner {planner.name!r}: prepare(grid) raised {type(exc).__name__}: {exc}") from None
        if len(_prepared) >= PREPARED_MAX:
            _prepared.clear()
        _prepared[key] = (planner, grid)


def _cached(kind: str, name: str, params: dict, build):
    key = (kind, name, repr(sorted(params.items())))
    obj = _planners.get(key)
    if obj is None:
        if len(_planners) > 64:
            _planners.clear()
        obj = _planners[key] = build()
    return obj


def _planner_of(task: Task, reg):
    return _cached("planner", task.planner, task.params, lambda: reg.planner(task.planner).configure(task.params))


def _smoother_of(task: Task, reg):
    return _cached("smoother", task.smoother, task.smoother_params,
                   lambda: reg.smoother(task.smoother).configure(task.smoother_params))


def warm_key(task: Task, part: str = "all") -> tuple:
    """What a warm-up covers: the planner's (``part`` "planner") or smoother's ("smoother") configuration, or both
    ("all"), and the kind of problem they see."""
    kind = (task.diagonal, float(task.robot_radius), task.start_heading is None, task.goal_heading is None)
    planner = (task.planner, repr(sorted(task.params.items())))
    smoother = (task.smoother, repr(sorted(task.smoother_params.items())))
    return (part, *(planner if part != "smoother" else ()), *(smoother if part != "planner" else ()), kind)


def warm_task(task: Task, part: str = "all") -> str | None:
    """Warm the task's planner and/or smoother (``part``: "planner", "smoother" or "all") and the referee up on a tiny
    problem of the task's kind (their ``warm_up``s, planbench.warmup), outside any run's clock; the error text, if any
    (the runs will show it again)."""
    from planbench.registry import registry
    from planbench.warmup import call_warm_up, tiny_problem, warm_referee

    key = warm_key(task, part)
    if key in _warm:
        return None
    _warm.add(key)
    errors = []
    try:
        tiny = tiny_problem(task.problem())
        warm_referee(tiny)
    except KeyboardInterrupt:
        raise
    except BaseException as exc:
        return f"warm-up problem: {type(exc).__name__}: {exc}"
    reg = registry()
    parts = {"planner": _planner_of, "smoother": _smoother_of if task.smoother else None}
    for what, make in parts.items():
        if make is None or part not in ("all", what):
            continue
        try:
            call_warm_up(make(task, reg), tiny)  # not prepare: it has a request and a limit of its own
        except KeyboardInterrupt:
            raise
        except BaseException as exc:  # a plugin that cannot warm up will show its real error in the run itself
            errors.append(f"{what} warm-up: {type(exc).__name__}: {exc}")
    return "; ".join(errors) or None


def prepare_task(task: Task) -> dict[str, Any]:
    """The task's per-map preparation as a request of its own (the sandbox gives it its own time limit)."""
    from planbench.registry import registry

    try:
        prepare_for(_planner_of(task, registry()), task.problem())
    except KeyboardInterrupt:
        raise
    except PlanbenchError as exc:
        return {"error": str(exc)}
    except BaseException as exc:
        return {"error": f"planner {task.planner!r}: prepare(grid) raised {type(exc).__name__}: {exc}"}
    return {}


def smooth_task(task: Task, outcome) -> dict[str, Any]:
    """Smooth a planner's refereed path as a request of its own: the smoothed-path record (never raises)."""
    from planbench.evaluate import smooth_and_measure, smoothing_failed
    from planbench.registry import registry

    try:
        smoother = _smoother_of(task, registry())
        path = outcome.to_path()
        return smooth_and_measure(smoother, path, task.problem(), {})
    except KeyboardInterrupt:
        raise
    except BaseException as exc:
        return smoothing_failed(task.smoother, f"could not be run: {type(exc).__name__}: {exc}")


def execute_task(task: Task, warm: bool = True, smooth: bool = True) -> dict[str, Any]:
    """Run one task and return its record (plain data). Never raises for a planner's fault.

    ``warm``: warm the planner up first (in-process executors); a sandbox does it beforehand, outside the limit.
    ``smooth``: apply the task's smoother here (in-process); a sandbox smooths in a request of its own."""
    from planbench.registry import registry

    from planbench.harness.provenance import cpu_seconds

    t0, cpu0 = time.perf_counter(), cpu_seconds()
    reg = registry()
    record: dict[str, Any] = {"key": task.key, "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        problem = task.problem()
        planner = _planner_of(task, reg)
        if warm:  # JIT/cache loading must not count as planning time
            warm_task(task)
        prepare_for(planner, problem)  # per-map set-up (move masks, distance fields, a plugin's own) before the clock
        smoother = _smoother_of(task, reg) if task.smoother and smooth else None
        # No metrics here: the parent measures every returned path itself (see campaign.referee_again),
        # so a run's time limit covers planning and refereeing only.
        out = run_once(planner, problem, {}, seed=task.seed, budget=task.budget, smoother=smoother,
                       budget_clock=task.budget_clock)
        record["outcome"] = out
    except MemoryError as exc:
        record["status"] = "memory"
        record["error"] = f"out of memory: the run exceeded its memory_limit ({exc or 'allocation failed'})"
    except PlanbenchError as exc:
        record["error"] = str(exc)
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # the harness must survive anything a plugin does
        record["error"] = f"{type(exc).__name__}: {exc}"
    record["wall_s"] = time.perf_counter() - t0
    record["task_cpu_s"] = cpu_seconds() - cpu0  # beside wall_s: a run that waited for a core has less (session load)
    return record


def failure_record(task: Task, status: str, reason: str, wall_s: float = math.nan) -> dict[str, Any]:
    """The record of a run that did not finish normally (timeout, crash, error)."""
    return {"key": task.key, "status": status, "reason": reason, "wall_s": wall_s}


def plugin_metric(name: str, task: Task, path) -> dict[str, Any]:
    """One plugin metric on a refereed path, in a sandbox: {"value": float} or {"error": why} (never raises)."""
    from planbench.registry import registry

    try:
        metric = registry().metrics[name]
        return {"value": metric_value(metric.fn(path, task.problem()))}
    except KeyboardInterrupt:
        raise
    except BaseException as exc:
        return {"error": f"{type(exc).__name__}: {str(exc)[:200]}"}


def warm_metric_task(name: str, task: Task) -> dict[str, Any]:
    """A plugin metric warmed up on a tiny problem of the task's kind, in a sandbox: {} or {"error": why}."""
    from planbench.registry import registry
    from planbench.warmup import tiny_problem, warm_metric

    try:
        warm_metric(registry().metrics[name], tiny_problem(task.problem()))
    except KeyboardInterrupt:
        raise
    except BaseException as exc:
        return {"error": f"{type(exc).__name__}: {str(exc)[:200]}"}
    return {}


def metric_value(v) -> float:
    """A metric's result as a float: a real number (inf and NaN allowed), never a string or an unbounded integer."""
    import numbers

    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise TypeError(f"returned {type(v).__name__} {str(v)[:40]!r}, not a number")
    try:
        return float(v)
    except OverflowError:
        raise OverflowError("returned an integer too large for a float") from None
