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
_warm: set[str] = set()
_prepared: dict[tuple[int, int], tuple] = {}  # (planner, map) ids -> both, kept so an id is never reused meanwhile
PREPARED_MAX = 256


def prepare_for(planner, problem) -> None:
    """Off every run's clock: ``planner.prepare(grid)`` once per map content and planner object in this process, and
    the disc robot's inflated map (its move mask) once per map. A prepare that raises fails this run with its reason
    and is tried again on the next run."""
    grid = problem.map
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
    if problem.robot_radius > 0:
        grid.inflated(problem.robot_radius).move_mask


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


def warm_planner(task: Task) -> str | None:
    """Load the task's planner's compiled code (its ``warm_up``) outside any run's clock; the error text, if any."""
    from planbench.registry import registry

    key = repr((task.planner, sorted(task.params.items())))
    if key in _warm:
        return None
    _warm.add(key)
    try:
        _planner_of(task, registry()).warm_up()
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # a planner that cannot warm up will show its real error in the run itself
        return f"{type(exc).__name__}: {exc}"
    return None


def execute_task(task: Task, warm: bool = True) -> dict[str, Any]:
    """Run one task and return its record (plain data). Never raises for a planner's fault.

    ``warm``: warm the planner up first (in-process executors); a sandbox does it beforehand, outside the limit."""
    from planbench.registry import registry

    from planbench.harness.provenance import cpu_seconds

    t0, cpu0 = time.perf_counter(), cpu_seconds()
    reg = registry()
    record: dict[str, Any] = {"key": task.key, "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        problem = task.problem()
        planner = _planner_of(task, reg)
        if warm:  # JIT/cache loading must not count as planning time
            warm_planner(task)
        prepare_for(planner, problem)  # per-map set-up (move masks, distance fields, a plugin's own) before the clock
        smoother = None
        if task.smoother:
            smoother = _cached("smoother", task.smoother, task.smoother_params,
                               lambda: reg.smoother(task.smoother).configure(task.smoother_params))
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


def metric_value(v) -> float:
    """A metric's result as a float: a real number (inf and NaN allowed), never a string or an unbounded integer."""
    import numbers

    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        raise TypeError(f"returned {type(v).__name__} {str(v)[:40]!r}, not a number")
    try:
        return float(v)
    except OverflowError:
        raise OverflowError("returned an integer too large for a float") from None
