"""One planning run, refereed and measured the same way for every planner: used by the CLI and harness."""
from __future__ import annotations

import math
import time
import traceback
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planbench.core.interfaces import Planner, Smoother
from planbench.core.model import Path, PlanResult, Problem
from planbench.deadline import run_clock
from planbench.errors import PlanbenchError
from planbench.metrics import convergence_generation, path_metrics
from planbench.referee import check_path
from planbench.usage import Usage

MAX_PATH_POINTS = 250_000  # points a returned path (or smoothed path) may have; more is an invalid run (or smoothing)


@dataclass
class RunOutcome:
    """A finished run: status, the referee's verdict, metrics, and the paths (plain data, picklable)."""

    status: str
    valid: bool
    reason: str
    metrics: dict[str, float] = field(default_factory=dict)
    iterations: int = 0
    convergence_generation: float = math.nan
    time_s: float = 0.0
    path: list[list[float]] | None = None
    history: list[float] = field(default_factory=list)
    history_time: list[float] | None = None
    smoothed: dict[str, Any] | None = None
    info: dict[str, Any] = field(default_factory=dict)
    grid_path: bool = False
    headings: list[float] | None = None
    min_turn_radius: float | None = None
    cpu_s: float = math.nan  # CPU seconds of the planning process (all threads, finished children too)
    peak_rss_mb: float = math.nan  # the process's resident high-water mark during the run (planbench.usage)
    expanded: int | None = None  # the planner's work: its ``info["expanded"]`` (see PlanResult)

    def to_path(self) -> Path | None:
        """The returned path rebuilt from its plain form, claims included, for an independent re-check."""
        if self.path is None:
            return None
        if self.grid_path:
            return Path.from_cells(self.path)
        return Path(np.asarray(self.path, dtype=float) + 0.5, headings=self.headings, min_turn_radius=self.min_turn_radius)

    @property
    def length(self) -> float:
        return self.metrics.get("length", math.nan)

    def json_metrics(self) -> dict[str, Any]:
        """The path metrics plus the planner's own deadlock rate (ACO: lost ants / launched ants), failed runs included."""
        out = {k: _num(v) for k, v in self.metrics.items()}
        if "deadlock_rate" in self.info:
            out["deadlock_rate"] = _num(self.info["deadlock_rate"])
        return out

    def as_json(self) -> dict[str, Any]:
        out = {
            "status": self.status,
            "valid": self.valid,
            "reason": self.reason,
            "length": _num(self.metrics.get("length")),
            "turns": _num(self.metrics.get("turns")),
            "iterations": self.iterations,
            "convergence_generation": _num(self.convergence_generation),
            "time_s": self.time_s,
            "cpu_s": _num(self.cpu_s),
            "peak_rss_mb": _num(self.peak_rss_mb),
            "expanded": self.expanded,
            "metrics": self.json_metrics(),
            "path": self.path,
        }
        if self.smoothed is not None:
            out["smoothed"] = self.smoothed
        return out


def _num(v):
    if v is None:
        return None
    v = float(v)
    return v if math.isfinite(v) else None


def _measure(path: Path, problem: Problem, metrics) -> tuple[bool, str, dict[str, float]]:
    verdict = check_path(path, problem)
    return verdict.valid, verdict.reason, (path_metrics(path, problem, metrics) if verdict.valid else {})


def evaluate_result(result: PlanResult, problem: Problem, metrics, smoother: Smoother | None = None) -> RunOutcome:
    """Referee and measure a planner's result; a path that fails the referee is recorded as invalid."""
    status = result.status
    if result.path is None:
        valid, reason, values = False, str(result.info.get("reason", "no path returned")), {}
    else:
        valid, reason, values = _measure(result.path, problem, metrics)
        if status == "solved" and not valid:
            status = "invalid"
    out = RunOutcome(
        status=status,
        valid=valid,
        reason=reason,
        metrics=values,
        iterations=int(result.iterations),
        convergence_generation=convergence_generation(result.history) if valid else math.nan,
        time_s=float(result.time_s),
        path=result.path.as_cell_coords() if result.path is not None else None,
        history=[float(v) for v in result.history],
        history_time=None if result.history_time is None else [float(v) for v in result.history_time],
        info={k: v for k, v in result.info.items() if isinstance(v, (int, float, str, bool))},
        grid_path=result.path is not None and result.path.cells is not None,
        headings=None if result.path is None or result.path.headings is None else result.path.headings.tolist(),
        min_turn_radius=None if result.path is None else result.path.min_turn_radius,
        expanded=work_done(result.info),
    )
    if smoother is not None and valid:
        out.smoothed = smooth_and_measure(smoother, result.path, problem, metrics)
    return out


SMOOTHED_METRICS = ("length", "max_curvature", "min_clearance", "turns", "min_turn_radius", "heading_change")


def smoothed_values(values: dict[str, float]) -> dict[str, Any]:
    """The measured keys of a smoothed-path record (None where unmeasured; an unbounded curvature stays inf)."""
    out = {k: _num(values.get(k)) for k in SMOOTHED_METRICS}
    if values.get("max_curvature") == math.inf:
        out["max_curvature"] = math.inf
    return out


def work_done(info: dict[str, Any]) -> int | None:
    """A planner's ``info["expanded"]`` as a whole number >= 0 (None when it gave none or nonsense)."""
    v = info.get("expanded") if isinstance(info, dict) else None
    if isinstance(v, bool) or not isinstance(v, (int, np.integer, float)):
        return None
    try:
        n = int(v)
    except (ValueError, OverflowError):
        return None
    return n if 0 <= n <= 2**63 - 1 and n == v else None


def smoothing_failed(name: str, what: str, **extra: Any) -> dict[str, Any]:
    """The smoothed-path record of a smoother that did not give a usable path: the reason names it and what it did."""
    return {"smoother": name, "valid": False, "reason": f"smoother {name!r} {what}", **smoothed_values({}), **extra}


def smooth_and_measure(smoother: Smoother, path: Path, problem: Problem, metrics) -> dict[str, Any]:
    """Run a smoother and referee its output; a smoother that raises, exits (under ``--serial``) or returns
    something that is not a path, or one of more than MAX_PATH_POINTS points, is a failed smoothing, never a failed run."""
    usage = Usage().start()
    t0 = time.perf_counter()
    try:
        sp = smoother.smooth(path, problem)
    except KeyboardInterrupt:
        raise
    except BaseException as exc:  # MemoryError and a plugin's os._exit under --serial (PluginExit) included
        usage.stop()
        return smoothing_failed(smoother.name, f"raised {type(exc).__name__}: {str(exc)[:500]}",
                                time_s=time.perf_counter() - t0, cpu_s=usage.cpu_s, peak_rss_mb=usage.peak_rss_mb)
    smoothing_s = time.perf_counter() - t0  # the smoother alone: refereeing and metrics are the harness's, not its cost
    usage.stop()
    spent = {"time_s": smoothing_s, "cpu_s": usage.cpu_s, "peak_rss_mb": usage.peak_rss_mb}
    if not isinstance(sp, Path):
        return smoothing_failed(smoother.name, f"returned {type(sp).__name__} {str(sp)[:40]!r}, not a planbench Path", **spent)
    if len(sp) > MAX_PATH_POINTS:
        return smoothing_failed(smoother.name, f"returned a path of {len(sp)} points, more than the {MAX_PATH_POINTS} a run "
                                "may return", **spent)
    valid, reason, values = _measure(sp, problem, metrics)
    return {
        "smoother": smoother.name,
        "valid": valid,
        "reason": reason,
        **smoothed_values(values),
        **spent,
        "path": sp.as_cell_coords(),
        # The smoother's claims, kept apart from the measured min_turn_radius so the harness can re-check them.
        "headings": None if sp.headings is None else [float(v) for v in sp.headings],
        "claimed_radius": sp.min_turn_radius,
    }


def run_once(
    planner: Planner,
    problem: Problem,
    metrics,
    *,
    seed: int = 0,
    budget: float | None = None,
    smoother: Smoother | None = None,
    budget_clock: str = "cpu",
) -> RunOutcome:
    """Plan, referee and measure; an exception in the planner becomes an ``error`` run with its reason.

    ``budget_clock``: what the budget counts in the planner's ``Deadline`` (CPU seconds of this process, or wall).
    The planning's CPU seconds and peak memory are measured here, around ``plan`` alone (planbench.usage)."""
    usage = Usage().start()
    t0 = time.perf_counter()
    try:
        with run_clock(budget_clock):
            result = planner.plan(problem, seed=seed, budget=budget)
        if not isinstance(result, PlanResult):
            raise TypeError(f"plan() returned {type(result).__name__}, not a PlanResult")
    except (PlanbenchError, MemoryError, KeyboardInterrupt):
        raise
    except BaseException as exc:  # SystemExit or a plugin's own BaseException is the run's error, not ours
        usage.stop()
        tb = traceback.extract_tb(exc.__traceback__)
        where = f" at {tb[-1].filename.rsplit('/', 1)[-1]}:{tb[-1].lineno}" if tb else ""
        return RunOutcome("error", False, f"planner {planner.name!r} raised {type(exc).__name__}: {exc}{where}",
                          time_s=time.perf_counter() - t0, cpu_s=usage.cpu_s, peak_rss_mb=usage.peak_rss_mb)
    usage.stop()
    if result.time_s <= 0:
        result.time_s = time.perf_counter() - t0
    out = evaluate_result(result, problem, metrics, smoother)
    out.cpu_s, out.peak_rss_mb = usage.cpu_s, usage.peak_rss_mb
    if out.smoothed is not None and math.isfinite(out.smoothed.get("peak_rss_mb", math.nan)):
        out.peak_rss_mb = max(out.peak_rss_mb, out.smoothed["peak_rss_mb"])
    return out
